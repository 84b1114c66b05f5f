"""Optimal drive profiles: build the collocation NLP once, solve it with Ipopt, verify by simulation.

The NLP plans the slew (and optionally the hoist and the luffing cylinder) over [0, T] for the least residual
oscillation energy at a given T, or for the shortest T under a residual-sway bound; several scenarios (load
masses, rope lengths) can share one profile (robust profile). A profile counts as a result only when Ipopt
converged and the verification (the full model, CVODES, over the whole simulated time, for every scenario) ran;
otherwise `OptimizationResult.success` is False and its status says why.

Symbols
-------
Phi : target change of the slewing angle, rad; T : motion time, s (a variable for the time objective)
c : B-spline coefficients of a drive's change, rad or m; E_res : energy of the residual oscillation at T, J
A_pred : residual sway amplitude predicted from the NLP's state at T, sqrt(dr^2 + (v / omega)^2), m,
    with omega = sqrt(g / l_GL) of the pendulum at the final commands
A_max : residual-sway bound of the time objective, m; imposed as E_res <= m_L g A_max^2 / (2 l_GL)
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

from cranectl.analysis.metrics import Metrics, compute_metrics
from cranectl.drives.drive_set import DriveSet
from cranectl.drives.limits import check_limits
from cranectl.drives.manoeuvre import manoeuvre_drives
from cranectl.drives.profiles import BSplineDrive, Drive
from cranectl.errors import OptionsError
from cranectl.model.crane import Crane, build_crane
from cranectl.optimization.compiled_derivatives import compiled_derivatives_cached
from cranectl.optimization.ipopt_settings import IpoptOptions
from cranectl.optimization.nlp_form import CollocationOptions, NlpForm, SplineSpec
from cranectl.optimization.slew_optimizer import NlpSolution, OptimizationError, SlewOptimizer, slew_optimizer
from cranectl.optimization.targets import DriveTarget, check_request, problem_targets, slew_target
from cranectl.problem.files import with_values
from cranectl.problem.schema import OBJECTIVES, Problem
from cranectl.simulation.result import SimulationResult
from cranectl.simulation.simulate import SimulationOptions, simulate

# The names of `slew_optimizer` and `targets` are re-exported: optimize_slew's vocabulary in one place
__all__ = [
    "OBJECTIVES",
    "DriveTarget",
    "IpoptOptions",
    "NlpSolution",
    "OptimizationError",
    "OptimizationResult",
    "SlewOptimizer",
    "nlp_problem",
    "optimize_slew",
    "problem_ipopt",
    "problem_targets",
    "slew_optimizer",
    "slew_target",
    "verification_drives",
]


@dataclass(frozen=True)
class OptimizationResult:
    """An optimised motion profile with its verification.

    Attributes
    ----------
    success : Ipopt converged, the limits hold on a 1 ms grid, and the verification ran to t_end (for every
        scenario)
    status : "ok", or why not ("ipopt: <status>", "verification: <status>", "limits: ...")
    nlp : the Ipopt solution (NLP prediction, timings, T)
    nlp_model : "full" or "reduced"
    build_s : NLP build time, s (0 when a cached build was used)
    verified : the full-model simulation of the profile for the nominal problem (None if not run)
    metrics : metrics of the verified nominal run (None if not run)
    scenario_metrics : metrics of the verified runs of the extra scenarios (robust profiles), in their order
    max_sway : the residual-sway bound of a time-optimal motion, m (None for the energy objective)
    derivatives : "compiled" if the NLP evaluated its per-point derivatives as compiled C, "vm" in the CasADi VM
    """

    success: bool
    status: str
    nlp: NlpSolution
    nlp_model: str
    build_s: float
    verified: SimulationResult | None
    metrics: Metrics | None
    scenario_metrics: tuple[Metrics, ...] = ()
    max_sway: float | None = None
    derivatives: str = "vm"

    @property
    def drive(self) -> BSplineDrive:
        return self.nlp.drive

    @property
    def duration(self) -> float:
        """The motion time T, s (the optimum for a time-optimal motion)."""
        return self.nlp.duration


def nlp_problem(problem: Problem, model_choice: str | None = None) -> Problem:
    """The problem whose model the NLP uses: the full one, or the reduced one (rigid jib)."""
    choice = model_choice or problem.optimization.model
    if choice == "full":
        return problem
    if choice == "reduced":
        return with_values(problem, model__modes_y=0, model__modes_z=0)
    raise ValueError(f"the NLP model must be 'full' or 'reduced', got {choice!r}")


def problem_ipopt(problem: Problem, verbose: bool = False) -> IpoptOptions:
    """Ipopt's settings from a problem's [optimization] table (iteration limit, barrier update)."""
    opt = problem.optimization
    return IpoptOptions(max_iter=opt.max_iter, mu_strategy=opt.mu_strategy, verbose=verbose)


def optimize_slew(
    problem: Problem,
    *,
    model_choice: str | None = None,
    guess: Drive | NlpSolution | None = None,
    ipopt: IpoptOptions | None = None,
    crane: Crane | None = None,
    verify: bool = True,
    compiled: bool | None = False,
    objective: str = "energy",
    max_sway: float | None = None,
    scenarios: Sequence[Problem] = (),
    targets: Mapping[str, DriveTarget] | None = None,
) -> OptimizationResult:
    """Optimise the drive profiles of a problem's manoeuvre and verify them with the full model.

    Parameters
    ----------
    problem : Problem
        Its [manoeuvre] (angle, T, t_end), [limits] and [optimization] tables define the NLP.
    model_choice : "full" or "reduced", optional
        Overrides [optimization].model.
    guess : Drive or NlpSolution, optional
        Initial guess or warm start.
    crane : Crane, optional
        The full-model crane of `problem`, if already built.
    verify : bool
        Simulate the optimum with the full model (required for success).
    compiled : bool or None
        Compiled per-point derivatives in the NLP (see `SlewOptimizer`); None: compiled exactly when their
        libraries are already in the cache (a lookup, no compiler run), else the CasADi VM.
    objective : "energy" or "time"
        Minimise the residual oscillation energy at the given T, or minimise T subject to a residual sway of at
        most `max_sway` (m) in every scenario; [manoeuvre].duration is then the initial guess of T.
    scenarios : sequence of Problem
        Further parameter sets of the same crane structure (other load masses, rope lengths, ...) that share the
        profile with `problem` in one NLP (robust profile): the energy objective is their mean residual energy,
        the time objective bounds each one's sway. Each is verified with its own full model.
    targets : mapping drive name -> DriveTarget, optional
        The optimised drives and what they must do; default: `problem_targets(problem)`, the slew of
        [manoeuvre] within [limits].
    """
    opt, man = problem.optimization, problem.manoeuvre
    targets = _checked_targets(problem, targets, objective, max_sway)
    choice = model_choice or opt.model
    problems = [problem, *scenarios]
    full, nlp_cranes = _cranes(problems, crane, choice)
    form = NlpForm(drives=tuple(targets), free_time=objective == "time", scenarios=len(problems))
    solver, built_now = _solver(problem, nlp_cranes[0], form, targets, ipopt or problem_ipopt(problem), compiled)
    statics = [c.static for c in nlp_cranes]
    bound = max_sway if objective == "time" else None
    sol = solver.solve(statics, targets, man.duration, guess, bound)
    build_s = solver.build_s if built_now else 0.0

    def failed(status: str, verified: SimulationResult | None = None) -> OptimizationResult:
        return OptimizationResult(False, status, sol, choice, build_s, verified, None, (), bound, solver.derivatives)

    if not sol.success:
        return failed(f"ipopt: {sol.status}")
    violations = _limit_violations(sol, targets)
    if violations:
        return failed("limits: " + "; ".join(violations))
    if not verify:
        return failed("not verified")
    runs = _verification_runs(problems, full, sol, man.t_end)
    if not runs[-1].success:
        return failed(f"verification: {runs[-1].status}", runs[-1])
    metrics = [compute_metrics(r) for r in runs]
    return OptimizationResult(
        True, "ok", sol, choice, build_s, runs[0], metrics[0], tuple(metrics[1:]), bound, solver.derivatives
    )


def _solver(
    problem: Problem,
    crane: Crane,
    form: NlpForm,
    targets: Mapping[str, DriveTarget],
    ipopt: IpoptOptions,
    compiled: bool | None,
) -> tuple[SlewOptimizer, bool]:
    """The NLP solver of `problem`'s [optimization] table on `crane`'s model (cached) and whether it was built now;
    `compiled` None: compiled derivatives exactly when their libraries are in the cache."""
    opt = problem.optimization
    if compiled is None:
        compiled = compiled_derivatives_cached(crane.model, form=form)
    return slew_optimizer(
        crane.model,
        SplineSpec(opt.n_coefficients, opt.spline_degree),
        CollocationOptions(intervals=opt.intervals, degree=opt.collocation_degree),
        opt.jerk_weight,
        any(t.max_jerk is not None for t in targets.values()),
        ipopt,
        compiled,
        form,
    )


def _checked_targets(
    problem: Problem, targets: Mapping[str, DriveTarget] | None, objective: str, max_sway: float | None
) -> dict[str, DriveTarget]:
    """The targets (default: the problem's), checked before any build: an objective, a sway bound for the time
    objective, a change to make and, with a given T, one that some profile can make."""
    if objective not in OBJECTIVES:
        raise ValueError(f"the objective must be one of {OBJECTIVES}, got {objective!r}")
    if objective == "time" and (max_sway is None or not (math.isfinite(max_sway) and max_sway > 0)):
        raise ValueError(f"a time-optimal slew needs a positive residual-sway bound (max_sway, m), got {max_sway}")
    targets = dict(targets) if targets is not None else problem_targets(problem)
    if not targets or all(t.change == 0 for t in targets.values()):
        raise OptionsError("nothing to optimise: every drive target has zero change")
    if objective == "energy":
        for name, target in targets.items():
            check_request(target, problem.manoeuvre.duration, name)
    return targets


def _verification_runs(
    problems: list[Problem], full: list[Crane], sol: NlpSolution, t_end: float
) -> list[SimulationResult]:
    """The full-model simulations of the profile over [0, t_end] (s), one per problem, up to the first that fails."""
    runs = []
    for p, c in zip(problems, full, strict=True):
        runs.append(simulate(c.model, c.static, verification_drives(p, sol), t_end, _verification_options(p)))
        if not runs[-1].success:
            break
    return runs


def _cranes(problems: list[Problem], crane: Crane | None, choice: str) -> tuple[list[Crane], list[Crane]]:
    """The full-model cranes of the problems (the first one given, if built) and the cranes of the NLP's model."""
    full = [crane if crane is not None else build_crane(problems[0])] + [build_crane(s) for s in problems[1:]]
    # the full model's crane serves the NLP too; only the reduced NLP needs cranes of its own (modes, statics)
    inner = [nlp_problem(p, choice) for p in problems]
    nlp_cranes = [f if i is p else build_crane(i) for f, i, p in zip(full, inner, problems, strict=True)]
    if len({c.model.structure for c in nlp_cranes}) != 1:
        raise ValueError("the scenarios of a robust profile must share the crane's structure (feet, modes)")
    return full, nlp_cranes


def _limit_violations(sol: NlpSolution, targets: Mapping[str, DriveTarget]) -> list[str]:
    """The drive limits the optimised profiles break on a 1 ms grid, as text."""
    violations = []
    for name, target in targets.items():
        report = check_limits(
            sol.drives[name], sol.duration, target.max_speed, target.max_acceleration, target.max_jerk, dt=1e-3
        )
        violations += [f"{name} {v}" for v in report.violations]
    return violations


def verification_drives(problem: Problem, sol: NlpSolution) -> DriveSet:
    """The problem's drives with the NLP's optimised ones in their place; the motion ends at the NLP's T."""
    base = manoeuvre_drives(problem, sol.drive)
    hoist = sol.drives.get("hoist", base.hoist)
    luff = sol.drives.get("luff", base.luff)
    return replace(base, hoist=hoist, luff=luff, slew_end=max(sol.duration, sol.drive.end_time))


def _verification_options(problem: Problem) -> SimulationOptions:
    sim = problem.simulation
    return SimulationOptions(method="cvodes", rtol=sim.rtol, atol=sim.atol, output_step=sim.output_step)
