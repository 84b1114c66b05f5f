"""The command line: ``cranectl <command> ...``, a thin adapter over the public API.

Each command is one ``_add_<command>`` function that declares its arguments and sets its handler;
``build_parser`` registers them all. A handler returns the exit code. User errors (bad problem or
profile file, infeasible profile, no static state, bad options) end as one line
``cranectl: error: <message>`` on stderr with exit code 2; a simulation that does not reach its end
(diverged, too many steps) exits with 3 and writes no files.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from cranectl import __version__
from cranectl.baselines import baseline_drives
from cranectl.collocation import DRIVES
from cranectl.crane import Crane, build_crane, manoeuvre_drives
from cranectl.drives import Cycloidal, Hold, InfeasibleProfileError, ProfileError
from cranectl.metrics import compute_metrics
from cranectl.optimize import (
    OBJECTIVES,
    DriveTarget,
    OptimizationError,
    OptimizationResult,
    optimize_slew,
    problem_ipopt,
    problem_targets,
)
from cranectl.plotting import insensitivity_figure, plot_figures, save_png
from cranectl.problem import Problem, ProblemError, default_problem_path, load_problem
from cranectl.problem_schema import OPTIMIZATION_MODELS
from cranectl.profile_csv import read_profile_csv, write_profile_csv
from cranectl.results import atomic_output_dir, write_json, write_trajectory_csv
from cranectl.robust import InsensitivityCurve, insensitivity, robust_scenarios
from cranectl.simulate import METHODS, DriveSet, SimulationOptions, simulate
from cranectl.statics import StaticsError
from cranectl.trajectory import MODE_NAMES, SimulationResult

__all__ = ["EXIT_FAILED_RUN", "EXIT_USAGE", "build_parser", "main"]

EXIT_USAGE = 2
EXIT_FAILED_RUN = 3

# Errors caused by the user's input; anything else is a bug and keeps its traceback.
_USER_ERRORS: tuple[type[BaseException], ...] = (
    ProblemError,
    ProfileError,
    InfeasibleProfileError,
    StaticsError,
    ValueError,
)
# Tolerance (rad) on the start of a slewing profile; the same as `simulate` demands.
_START_TOL = 1e-9
_BAR_WIDTH = 30


class _UserError(Exception):
    """An input error found by the CLI itself (reported like the library's errors)."""


def _build_crane(problem: Problem) -> Crane:
    """`build_crane`, with a crane that cannot stand (tips over, no equilibrium) reported against its file."""
    try:
        return build_crane(problem)
    except StaticsError as exc:
        raise _UserError(f"{problem.source}: {exc}") from exc


class _FailedRun(Exception):
    """A simulation that did not reach its end."""


# --------------------------------------------------------------------------------------------
# Parser
# --------------------------------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    """The parser of all commands; each sub-parser sets ``handler(args) -> int``."""
    parser = argparse.ArgumentParser(
        prog="cranectl",
        description="Mobile telescopic crane: elastic multibody model, simulation of slewing "
        "manoeuvres and their drive profiles.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    _add_simulate(commands)
    _add_optimize(commands)
    _add_verify(commands)
    from cranectl.sweep_cli import add_sweep  # function-local: sweep_cli imports this module

    add_sweep(commands)
    return parser


def _problem_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "problem",
        nargs="?",
        type=Path,
        metavar="PROBLEM",
        help=f"problem file (TOML); default: {default_problem_path().name} of the package",
    )


def _add_simulate(commands: Any) -> None:
    p = commands.add_parser(
        "simulate",
        help="simulate a slewing manoeuvre; write trajectory.csv, metrics.json and figures",
        description="Simulate the crane from its static state under the manoeuvre of a problem "
        "file and write DIR/trajectory.csv, DIR/metrics.json and the paper's figures (PNG).",
    )
    _problem_argument(p)
    p.add_argument(
        "--profile",
        type=Path,
        metavar="CSV",
        help="slewing profile table with columns t (s) and phi_w (absolute angle, rad), "
        "optionally phi_w_dot (rad/s); default: the problem's manoeuvre",
    )
    p.add_argument(
        "--method",
        choices=METHODS,
        help="integrator: rk4 (fixed step) or cvodes (adaptive); default: [simulation].method",
    )
    p.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help="output directory, replaced as a whole; default: out/<problem name>",
    )
    p.add_argument(
        "--t-end",
        type=float,
        metavar="S",
        help="end of the simulated time, s; default: [manoeuvre].t_end",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar (the summary is still printed)")
    p.set_defaults(handler=_run_simulate)


# --------------------------------------------------------------------------------------------
# simulate
# --------------------------------------------------------------------------------------------


def _progress_bar(t_end: float, stream: TextIO) -> Callable[[float], None]:
    def report(fraction: float) -> None:
        done = min(max(fraction, 0.0), 1.0)
        filled = round(done * _BAR_WIDTH)
        bar = "#" * filled + " " * (_BAR_WIDTH - filled)
        stream.write(f"\r[{bar}] {done * 100:3.0f}% t = {done * t_end:.1f} s")
        if done >= 1.0:
            stream.write("\n")
        stream.flush()

    return report


def _drives(problem: Problem, profile_csv: Path | None) -> tuple[DriveSet, str]:
    """The drive functions and the profile's name (the CSV path when given)."""
    if profile_csv is None:
        drives = manoeuvre_drives(problem)
        name = problem.manoeuvre.profile
        origin = f"the {name} profile of the problem"
        if name == "csv" and problem.manoeuvre.csv is not None:
            origin = f"{problem.manoeuvre.csv}"
    else:
        drives = manoeuvre_drives(problem, read_profile_csv(profile_csv))
        name = str(profile_csv)
        origin = str(profile_csv)
    phi_w0 = float(np.asarray(drives.slew.evaluate(np.array([0.0]))[0]).ravel()[0])
    phi0 = problem.initial.slewing_angle
    if not abs(phi_w0 - phi0) <= _START_TOL:
        raise _UserError(
            f"{origin}: the slewing profile starts at phi_w = {phi_w0:.9g} rad but the problem's "
            f"initial slewing angle (initial.slewing_angle) is {phi0:.9g} rad; phi_w in the CSV is "
            "the absolute angle in rad and must start there"
        )
    return drives, name


def _options(problem: Problem, method: str | None) -> SimulationOptions:
    s = problem.simulation
    return SimulationOptions(
        method=method or s.method,
        step=s.step,
        rtol=s.rtol,
        atol=s.atol,
        output_step=s.output_step,
    )


def _static_summary(result: SimulationResult, l0: float, l_u0: float, force: float) -> dict:
    # The first sample is the static state, so its outputs are the static values.
    out = result.outputs

    def first(name: str) -> Any:
        value = np.asarray(out[name])[0]
        return value.tolist() if value.ndim else float(value)

    return {
        "l0": l0,
        "l_u0": l_u0,
        "cylinder_force": force,
        "rope_force": first("rope_force"),
        "rope_stretch": first("rope_stretch"),
        "rope_length": first("rope_length"),
        "psi": first("psi"),
        "phi": first("phi"),
        "tip_position": first("tip"),
        "load_position": first("load"),
        "chassis_position": first("chassis_position"),
        "support_forces": first("support_forces"),
    }


def _summary(problem: Problem, profile: str, result: SimulationResult, metrics: dict, out: Path) -> str:
    def fmt(value: float | None, scale: float = 1.0, spec: str = ".4g") -> str:
        return "n/a" if value is None or not math.isfinite(value) else format(value * scale, spec)

    m = metrics
    period = fmt(m["sway_period_s"], 1.0, ".3f")
    period = "n/a (fewer than 2 sway cycles after T)" if period == "n/a" else f"{period} s"
    lines = [
        f"cranectl simulate: {problem.name}, profile {profile}, {result.method}, t = 0 .. {result.t[-1]:g} s",
        f"  residual sway    {fmt(m['residual_sway_m'], 1e3, '.1f')} mm "
        f"(max horizontal |load - tip| for t >= {m['t_from']:g} s)",
        f"  residual tip     {fmt(m['residual_tip_m'], 1e3, '.2f')} mm",
        f"  eta              {fmt(m['eta_min'])} .. {fmt(m['eta_max'])}",
        f"  eta_s            {fmt(m['eta_s_min'])} .. {fmt(m['eta_s_max'])}",
        f"  sway period      {period}",
        f"  wall time        {result.wall_s:.2f} s integration, {result.build_s:.2f} s build, {result.n_steps} steps",
    ]
    lines += [f"  contact          {event.describe()}" for event in result.events]
    lines.append(f"wrote {out}/: trajectory.csv, metrics.json, fig*.png")
    return "\n".join(lines)


def _run_simulate(args: argparse.Namespace) -> int:
    problem = load_problem(args.problem if args.problem is not None else default_problem_path())
    options = _options(problem, args.method)
    drives, profile = _drives(problem, args.profile)
    t_end = problem.manoeuvre.t_end if args.t_end is None else args.t_end
    if not (math.isfinite(t_end) and t_end >= drives.end):
        raise _UserError(
            f"--t-end must be at least the end of the slewing motion T = {drives.end:g} s "
            f"(the residual motion is measured after it), got {t_end:g}"
        )
    out = args.out if args.out is not None else Path("out") / problem.name

    t_build = time.perf_counter()
    crane = _build_crane(problem)
    crane_build_s = time.perf_counter() - t_build
    progress = None if args.quiet else _progress_bar(t_end, sys.stderr)
    result = simulate(crane.model, crane.static, drives, t_end, options, progress=progress)
    if progress is not None and not result.success:
        sys.stderr.write("\n")
    if not result.success:
        raise _FailedRun(f"simulation failed ({result.status}): {result.message}; no files written to {out}")

    metrics = compute_metrics(result).to_dict()
    static = crane.static
    record = {
        **metrics,
        "problem": problem.name,
        "problem_file": problem.source,
        "profile": profile,
        "method": result.method,
        "t_end": t_end,
        "success": result.success,
        "status": result.status,
        "wall_s": result.wall_s,
        "build_s": result.build_s,
        "crane_build_s": crane_build_s,
        "n_steps": result.n_steps,
        "n_samples": int(result.t.size),
        "options": {
            "step": options.step,
            "rtol": options.rtol,
            "atol": options.atol,
            "output_step": float(result.meta.get("output_step", options.output_step)),
        },
        "events": [{"t": e.t, "before": MODE_NAMES[e.before], "after": MODE_NAMES[e.after]} for e in result.events],
        "static": _static_summary(result, static.l0, static.l_u0, static.cylinder_force),
    }
    with atomic_output_dir(out) as tmp:
        write_trajectory_csv(tmp / "trajectory.csv", result)
        write_json(tmp / "metrics.json", record)
        plot_figures({Path(profile).stem if args.profile else profile: result}, tmp)
    print(_summary(problem, profile, result, metrics, out))
    return 0


# --------------------------------------------------------------------------------------------
# optimize
# --------------------------------------------------------------------------------------------


def _add_optimize(commands: Any) -> None:
    p = commands.add_parser(
        "optimize",
        help="optimise the slewing drive profile for minimal residual sway; verify it by simulation",
        description="Optimise the spline drive function phi_w(t) of a problem's slewing manoeuvre (direct "
        "collocation, Ipopt), verify it with the full model (CVODES) over the whole simulated time, simulate "
        "the baselines (cycloidal, trapezoid, ZV, ZVD) and write DIR/profile.csv, DIR/spline.json, "
        "DIR/metrics.json and the figures with the baselines overlaid. --objective time finds the shortest "
        "slew whose residual sway stays under --max-sway; --robust-rope/--robust-mass make one profile for a "
        "range of rope lengths / load masses and add its insensitivity curve against the nominal optimum and the "
        "shapers (DIR/insensitivity_<parameter>.csv and .png).",
    )
    _problem_argument(p)
    p.add_argument("--out", type=Path, metavar="DIR", help="output directory; default: out/<name>-optimized")
    p.add_argument(
        "--model",
        choices=OPTIMIZATION_MODELS,
        help="model inside the NLP: full or reduced (rigid jib); default: [optimization].model",
    )
    p.add_argument(
        "--objective",
        choices=OBJECTIVES,
        default="energy",
        help="energy: least residual oscillation energy in the problem's T (default); time: shortest T with a "
        "residual sway under --max-sway ([manoeuvre].duration is the initial guess)",
    )
    p.add_argument("--max-sway", type=float, metavar="M", help="residual-sway bound of --objective time, m")
    p.add_argument(
        "--robust-rope",
        type=float,
        metavar="PCT",
        help="robust profile for rope lengths within +-PCT %% of the nominal one (scenarios at both ends)",
    )
    p.add_argument(
        "--robust-mass",
        type=float,
        metavar="PCT",
        help="robust profile for load masses within +-PCT %% of the nominal one (scenarios at both ends)",
    )
    p.add_argument(
        "--drives",
        default="slew",
        metavar="LIST",
        help="the optimised drives, comma-separated out of slew, hoist, luff (default: slew); the hoist and the "
        "luffing cylinder do the total change of their [[hoisting]]/[[luffing]] segments within [limits], planned "
        "over [0, T] together with the slew",
    )
    p.add_argument("--verbose", action="store_true", help="show Ipopt's progress")
    p.add_argument(
        "--compiled",
        action="store_true",
        help="evaluate the NLP's derivatives as compiled C: about twice as fast per solve; the first use of a "
        "crane structure runs gcc for about a minute (cached on disk)",
    )
    p.set_defaults(handler=_run_optimize)


def _robust_ranges(args: argparse.Namespace) -> dict[str, tuple[float, float]]:
    ranges = {}
    for name, pct in (("rope", args.robust_rope), ("mass", args.robust_mass)):
        if pct is None:
            continue
        if not (math.isfinite(pct) and 0 < pct < 100):
            raise _UserError(f"--robust-{name} must be a percentage between 0 and 100, got {pct:g}")
        ranges[name] = (-pct / 100, pct / 100)
    return ranges


def _check_optimize_args(args: argparse.Namespace) -> None:
    if args.objective == "time" and args.max_sway is None:
        raise _UserError("--objective time needs --max-sway M (the residual-sway bound, m)")
    if args.max_sway is not None:
        if args.objective != "time":
            raise _UserError("--max-sway applies to --objective time only")
        if not (math.isfinite(args.max_sway) and args.max_sway > 0):
            raise _UserError(f"--max-sway must be a positive length in m, got {args.max_sway:g}")


def _drive_names(text: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    unknown = [n for n in names if n not in DRIVES]
    if unknown or not names or len(set(names)) != len(names):
        raise _UserError(f"--drives takes distinct names out of {', '.join(DRIVES)}, got {text!r}")
    return names


def _run_optimize(args: argparse.Namespace) -> int:
    _check_optimize_args(args)
    ranges = _robust_ranges(args)
    names = _drive_names(args.drives)
    problem = load_problem(args.problem if args.problem is not None else default_problem_path())
    out = args.out if args.out is not None else Path("out") / f"{problem.name}-optimized"
    targets = problem_targets(problem, names)
    if ranges and set(targets) != {"slew"}:
        raise _UserError("--robust-rope/--robust-mass make robust slewing profiles: use them with --drives slew")
    crane = _build_crane(problem)
    scenarios = robust_scenarios(problem, crane, **ranges) if ranges else ()
    ipopt = problem_ipopt(problem, verbose=args.verbose)
    what = ("time-optimal " if args.objective == "time" else "") + " + ".join(targets)
    extra = f", {1 + len(scenarios)} scenarios sharing one profile" if scenarios else ""
    print(
        f"optimising the {what} motion of {problem.name}: NLP with the "
        f"{args.model or problem.optimization.model} model{extra} ..."
    )
    options = dict(model_choice=args.model, ipopt=ipopt, compiled=args.compiled)
    result = _optimized(
        problem,
        out,
        crane=crane,
        objective=args.objective,
        max_sway=args.max_sway,
        scenarios=[s for _, s in scenarios],
        targets=targets,
        **options,
    )
    nlp = result.nlp
    baseline_profiles = _baselines(problem, crane, targets, nlp.duration)
    runs, baselines = {"optimised": result.verified}, {}
    sim_options = _options(problem, "cvodes")
    for name, drives in baseline_profiles.items():
        print(f"simulating the {name} baseline ...")
        run = simulate(crane.model, crane.static, drives, problem.manoeuvre.t_end, sim_options)
        if not run.success:
            raise _FailedRun(f"the {name} baseline failed ({run.status}): {run.message}; no files written")
        runs[name] = run
        baselines[name] = {**compute_metrics(run).to_dict(), "duration_s": run.slew_end}
    record = {
        "problem": problem.name,
        "problem_file": problem.source,
        "nlp_model": result.nlp_model,
        "objective": args.objective,
        "drives": list(targets),
        "ipopt_status": nlp.status,
        "iterations": nlp.iterations,
        "build_s": result.build_s,
        "solve_s": nlp.solve_s,
        "duration_s": nlp.duration,
        "objective_value": nlp.objective,
        "predicted_residual_energy_J": nlp.residual_energy,
        "predicted_residual_sway_m": nlp.predicted_sway_m,
        "verified": {**result.metrics.to_dict(), "method": result.verified.method, "wall_s": result.verified.wall_s},
        "baselines": baselines,
    }
    if args.objective == "time":
        record["max_sway_m"] = args.max_sway
        record["bang_bang_bound_s"] = max(t.minimum_duration for t in targets.values())
    curves = {}
    if scenarios:
        record["scenarios"] = [
            {"label": label, "predicted_residual_sway_m": pred, "verified": metrics.to_dict()}
            for (label, _), pred, metrics in zip(
                scenarios, nlp.scenario_sways[1:], result.scenario_metrics, strict=True
            )
        ]
        print("optimising the nominal profile for the insensitivity curves ...")
        nominal = _optimized(problem, out, crane=crane, **options) if args.objective == "energy" else None
        profiles = {"robust": nlp.drive, **({"nominal optimum": nominal.drive} if nominal else {})}
        profiles |= {k: baseline_profiles[k].slew for k in ("zv", "zvd")}
        for name, span in ranges.items():
            print(f"simulating the insensitivity curve over the {name} ...")
            deltas = np.linspace(1.5 * span[0], 1.5 * span[1], 7)
            curves[name] = (insensitivity(problem, crane, profiles, deltas, name), span)
    splines = {k: d.as_dict() for k, d in nlp.drives.items()}
    with atomic_output_dir(out) as tmp:
        t = np.linspace(0.0, nlp.duration, max(round(nlp.duration / 0.01), 1) + 1)
        write_profile_csv(tmp / "profile.csv", nlp.drive, t)
        for name in set(nlp.drives) - {"slew"}:
            write_profile_csv(tmp / f"profile_{name}.csv", nlp.drives[name], t, column=_PROFILE_COLUMNS[name])
        # the slew's spline at the top level (as before), every optimised drive's under "drives"
        write_json(tmp / "spline.json", {**splines.get("slew", nlp.drive.as_dict()), "drives": splines})
        write_json(tmp / "metrics.json", record)
        plot_figures(runs, tmp)
        for curve, span in curves.values():
            _write_insensitivity(tmp, curve, span)
    print(_optimize_summary(problem, result, record, out, curves))
    return 0


_PROFILE_COLUMNS = {"hoist": "alpha_w", "luff": "delta_l"}


def _baselines(
    problem: Problem, crane: Crane, targets: Mapping[str, DriveTarget], duration: float
) -> dict[str, DriveSet]:
    """The baselines: for a slew alone the four of `baseline_drives`; else every optimised drive cycloidal in T."""
    if set(targets) == {"slew"}:
        return {k: manoeuvre_drives(problem, d) for k, d in baseline_drives(problem, crane).items()}
    s = crane.static
    starts = {"slew": s.u[0], "hoist": s.u[2], "luff": 0.0}
    drives = {
        k: Cycloidal(amplitude=targets[k].change, duration=duration, start=starts[k])
        if k in targets
        else Hold(starts[k])
        for k in DRIVES
    }
    return {"cycloidal": DriveSet(slew=drives["slew"], hoist=drives["hoist"], luff=drives["luff"], slew_end=duration)}


def _optimized(problem: Problem, out: Path, **kwargs: Any) -> OptimizationResult:
    """`optimize_slew`, with a failure reported as a failed run that writes nothing."""
    try:
        result = optimize_slew(problem, **kwargs)
    except OptimizationError as exc:
        raise _FailedRun(f"optimisation failed: {exc}; no profile written to {out}") from exc
    if not result.success or result.verified is None or result.metrics is None:
        raise _FailedRun(f"optimisation failed ({result.status}); no profile written to {out}")
    return result


_PARAMETER_NAMES = {"rope": "rope length l_GL", "mass": "load mass m_L"}


def _write_insensitivity(folder: Path, curve: InsensitivityCurve, span: tuple[float, float]) -> None:
    labels = list(curve.sway)
    columns = [curve.changes, *(curve.sway[k] for k in labels)]
    header = f"relative_change_{curve.parameter}," + ",".join(f"{k.replace(' ', '_')}_sway_m" for k in labels)
    with open(folder / f"insensitivity_{curve.parameter}.csv", "w", encoding="utf-8") as fh:
        fh.write(header + "\n")
        for row in np.column_stack(columns):
            fh.write(",".join(f"{v:.9g}" for v in row) + "\n")
    fig = insensitivity_figure(curve.changes, curve.sway, _PARAMETER_NAMES[curve.parameter], span)
    save_png(fig, folder / f"insensitivity_{curve.parameter}.png")


def _optimize_summary(
    problem: Problem, result: OptimizationResult, record: dict, out: Path, curves: Mapping[str, Any]
) -> str:
    nlp, sway = result.nlp, result.metrics.residual_sway_m
    t_slew = problem.manoeuvre.duration * (1 + 1e-6)
    lines = [f"Ipopt: {nlp.status} in {nlp.iterations} iterations ({nlp.solve_s:.1f} s; build {result.build_s:.1f} s)"]
    if result.max_sway is not None:
        verdict = "within" if sway <= result.max_sway else "ABOVE"
        lines.append(
            f"shortest slew: T = {nlp.duration:.3f} s (bang-bang bound of the drive limits "
            f"{record['bang_bang_bound_s']:.3f} s); verified residual sway {1000 * sway:.3g} mm, {verdict} the bound "
            f"{1000 * result.max_sway:.3g} mm"
        )
    lines.append(
        f"residual sway: optimised {1000 * sway:.3g} mm (NLP predicted {1000 * nlp.predicted_sway_m:.2g} mm); "
        + ", ".join(
            f"{k} {1000 * v['residual_sway_m']:.0f} mm"
            + ("" if v["duration_s"] <= t_slew else f" (in {v['duration_s']:.2f} s)")
            for k, v in record["baselines"].items()
        )
    )
    for entry in record.get("scenarios", []):
        lines.append(
            f"  scenario {entry['label']}: verified residual sway {1000 * entry['verified']['residual_sway_m']:.3g} mm"
        )
    for name, (curve, span) in curves.items():
        worst = ", ".join(f"{k} {1000 * curve.worst(k, *span):.3g} mm" for k in curve.sway)
        lines.append(f"  worst residual sway for the {name} within +-{100 * span[1]:g} %: {worst}")
    profiles = "".join(f", profile_{k}.csv" for k in record["drives"] if k != "slew")
    curve_files = "".join(f", insensitivity_{k}.csv/.png" for k in curves)
    files = f"profile.csv{profiles}, spline.json, metrics.json, figures{curve_files}"
    lines.append(f"wrote {out}/: {files}")
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# verify
# --------------------------------------------------------------------------------------------


def _add_verify(commands: Any) -> None:
    p = commands.add_parser(
        "verify",
        help="run cranectl and the independent Exudyn model side by side; write discrepancies and figures",
        description="Simulate the manoeuvre of a problem file with cranectl (CVODES) and with the independent "
        "Exudyn model (needs the extra cranectl[verify]) and write DIR/discrepancies.csv, DIR/discrepancies.md "
        "and the side-by-side figures fig09-fig15 (PNG).",
    )
    _problem_argument(p)
    p.add_argument(
        "--profile",
        type=Path,
        metavar="CSV",
        help="slewing profile table with columns t (s) and phi_w (absolute angle, rad); default: the manoeuvre's",
    )
    p.add_argument(
        "--out", type=Path, metavar="DIR", help="output directory, replaced as a whole; default: out/<name>-verify"
    )
    p.add_argument("--t-end", type=float, metavar="S", help="end of the simulated time, s; default: [manoeuvre].t_end")
    p.set_defaults(handler=_run_verify)


def _run_verify(args: argparse.Namespace) -> int:
    from cranectl.verify import run_verification, table_markdown, write_verification
    from cranectl.verify.exudyn_model import exudyn_available

    if not exudyn_available():
        raise _UserError("'cranectl verify' needs Exudyn: pip install 'cranectl[verify]'")
    problem = load_problem(args.problem if args.problem is not None else default_problem_path())
    crane = _build_crane(problem)  # a crane that cannot stand is the user's error, named against the file, first
    drives, _ = _drives(problem, args.profile)
    t_end = problem.manoeuvre.t_end if args.t_end is None else args.t_end
    if not (math.isfinite(t_end) and t_end >= drives.end):
        raise _UserError(f"--t-end must be at least the end of the slewing motion T = {drives.end:g} s, got {t_end:g}")
    out = args.out if args.out is not None else Path("out") / f"{problem.name}-verify"
    try:
        verification = run_verification(problem, drives, t_end, crane=crane)
    except RuntimeError as exc:  # a solver of either model failed
        raise _FailedRun(f"{exc}; no files written to {out}") from exc
    with atomic_output_dir(out) as tmp:
        write_verification(verification, tmp)
    print(table_markdown(verification.rows, float(drives.end)), end="")
    print(f"wrote {out}/: discrepancies.csv, discrepancies.md, fig09..fig15 PNG")
    return 0


# --------------------------------------------------------------------------------------------
# Entry point
# --------------------------------------------------------------------------------------------


def _error(message: str) -> None:
    # Library messages may span lines; the CLI promises a one-line error.
    text = " ".join(message.split())
    print(f"cranectl: error: {text}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``cranectl`` with the arguments `argv` (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit code: 0 success, 2 bad input or usage, 3 failed simulation, 130 interrupted.
    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, usage errors: keep argparse's code
        if exc.code is None:
            return 0
        return exc.code if isinstance(exc.code, int) else EXIT_USAGE
    try:
        return int(args.handler(args))
    except _FailedRun as exc:
        _error(str(exc))
        return EXIT_FAILED_RUN
    except (_UserError, *_USER_ERRORS) as exc:
        _error(str(exc))
        return EXIT_USAGE
    except OSError as exc:  # e.g. the output directory cannot be written
        where = f"{exc.filename}: " if exc.filename else ""
        _error(f"{where}{exc.strerror or exc}")
        return EXIT_USAGE
    except KeyboardInterrupt:
        _error("interrupted; no files written")
        return 130
