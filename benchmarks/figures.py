"""CPU and wall time of drawing the figure set of ``cranectl simulate`` (nine PNGs, 120 dpi) for the reference run.

The reference problem is simulated once in this process (default options, 12,001 samples); matplotlib is warmed
up and the figures' axes are built ahead as the command's figure process does while the command integrates
(`cranectl.analysis.plotting.warm_up`, `prepare_figures`; ``--cold``: not built ahead, as when the results come
first). Then the nine figures are drawn ``--repeats`` times into a temporary directory, each time by a fresh
process forked from this one, in it (``workers=1``) and on two processes it forks (``workers=2``, as the command
draws them). Printed: the median, fastest and slowest wall time, the median CPU time (user + system, with the
forked workers) and the load average; on a shared machine, compare medians of runs taken together only.

Usage: ``PYTHONPATH=. python benchmarks/figures.py [--repeats N] [--cold] [--results N] [--per-figure]
[--keep DIR] [--compare DIR] [--profile N] [--against DIR]``: ``--results 3`` overlays three results (the reference
and two scaled copies), as ``cranectl optimize`` draws its baselines; ``--per-figure`` adds the median CPU time of
each figure, building it and saving it; ``--keep DIR`` keeps the PNGs of the last repeat and ``--compare DIR`` says
for each whether its pixels equal those of another run's; ``--profile N`` prints the N costliest functions of one
drawing in this process; ``--against DIR`` runs this script for this checkout's cranectl and DIR's in turn, one
repeat each per process (both see the same load).
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import json
import os
import pickle
import pstats
import statistics
import subprocess
import sys
import tempfile
import time
import traceback
from collections.abc import Callable
from pathlib import Path

import numpy as np

import cranectl
from cranectl.cli.common import build_crane_checked
from cranectl.cli.simulate import simulation_drives, simulation_options
from cranectl.problem.files import default_problem_path, load_problem
from cranectl.simulation.result import SimulationResult
from cranectl.simulation.simulate import simulate


def reference_results(count: int) -> dict[str, SimulationResult]:
    """The reference run; with `count` > 1 also copies with the motion about the end position scaled up."""
    problem = load_problem(default_problem_path())
    drives, profile = simulation_drives(problem, None)
    crane = build_crane_checked(problem)
    result = simulate(crane.model, crane.static, drives, problem.manoeuvre.t_end, simulation_options(problem, None))
    if not result.success:
        raise SystemExit(f"the reference simulation failed: {result.status}")
    results = {profile: result}
    for k in range(1, count):
        scale = 1.0 + 0.5 * k  # a baseline with more sway: its curves lie apart from the first's
        outputs = {}
        for name, value in result.outputs.items():
            value = np.asarray(value, dtype=float)
            outputs[name] = value[-1] + scale * (value - value[-1])
        results[f"baseline {k}"] = dataclasses.replace(result, outputs=outputs)
    return results


def _forked(task: Callable[[], object]) -> tuple[object, float, float]:
    """`task()` run by a process forked from this one: its value, the wall and the CPU seconds (user + system,
    with the processes it forked and reaped). The child starts with this process's caches (its warm-up), as the
    command's figure process forks its workers, and with none of the drawings before."""
    read, write = os.pipe()
    start = time.perf_counter()
    pid = os.fork()
    if pid == 0:  # the child leaves without running this process's exit handlers
        os.close(read)
        code = 0
        try:
            with os.fdopen(write, "wb") as pipe:
                pickle.dump(task(), pipe)
        except BaseException:
            traceback.print_exc()
            code = 1
        finally:
            os._exit(code)
    os.close(write)
    with os.fdopen(read, "rb") as pipe:
        data = pipe.read()
    _, status, usage = os.wait4(pid, 0)
    wall = time.perf_counter() - start
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit("drawing the figures failed")
    return pickle.loads(data), wall, usage.ru_utime + usage.ru_stime


def time_set(results: dict[str, SimulationResult], out: Path, workers: int, repeats: int) -> tuple[list, list]:
    """Wall and CPU seconds of drawing the whole set `repeats` times, each time in a fresh forked process."""
    from cranectl.analysis.plotting import plot_figures

    walls, cpus = [], []
    for _ in range(repeats):
        _, wall, cpu = _forked(lambda: plot_figures(results, out, workers=workers))
        walls.append(wall)
        cpus.append(cpu)
    return walls, cpus


def _each_figure(results: dict[str, SimulationResult], out: Path) -> list[tuple[str, float, float, int]]:
    from cranectl.analysis.plotting import FIGURES, figure, save_png

    times = []
    for stem, _ in FIGURES:
        t0 = time.process_time()
        fig = figure(stem, results)
        t1 = time.process_time()
        save_png(fig, out / f"{stem}.png")
        times.append((stem, t1 - t0, time.process_time() - t1, (out / f"{stem}.png").stat().st_size))
    return times


def per_figure(results: dict[str, SimulationResult], out: Path, repeats: int) -> None:
    """Median CPU seconds of building and of saving each figure, the set drawn in order by a forked process."""
    runs = [_forked(lambda: _each_figure(results, out))[0] for _ in range(repeats)]
    for rows in zip(*runs, strict=True):
        stem, size = rows[0][0], rows[0][3]
        build = statistics.median(row[1] for row in rows)
        save = statistics.median(row[2] for row in rows)
        print(f"  {stem:22s} build {1e3 * build:6.1f} ms, savefig {1e3 * save:6.1f} ms, {size / 1e3:6.1f} kB")


def against(other: Path, repeats: int, cold: bool) -> None:
    """This checkout's cranectl and `other`'s, each run by this script in a fresh process, in turn."""
    here = Path(cranectl.__file__).resolve().parents[1]
    times: dict[Path, dict[str, list[list[float]]]] = {here: {}, other: {}}
    for _ in range(repeats):
        for source in (here, other):
            env = {
                **os.environ,
                "PYTHONPATH": os.pathsep.join(p for p in (str(source), os.environ.get("PYTHONPATH")) if p),
            }
            cmd = [sys.executable, str(Path(__file__).resolve()), "--repeats", "1", "--json"]
            cmd += ["--cold"] if cold else []
            proc = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
            if proc.returncode != 0:
                raise SystemExit(f"{source}: {proc.stderr}")
            for label, (wall, cpu) in json.loads(proc.stdout.splitlines()[-1]).items():
                times[source].setdefault(label, [[], []])
                times[source][label][0].append(wall)
                times[source][label][1].append(cpu)
    for source, cases in times.items():
        for label, (walls, cpus) in cases.items():
            _report(f"{label} [{source}]", walls, cpus)


def compare(out: Path, other: Path) -> None:
    """For each PNG of `out`, whether its pixels equal those of the file of the same name in `other`."""
    from PIL import Image

    for path in sorted(out.glob("*.png")):
        theirs = other / path.name
        if not theirs.is_file():
            print(f"  {path.name}: not in {other}")
            continue
        a = np.asarray(Image.open(path).convert("RGBA"), dtype=np.int16)
        b = np.asarray(Image.open(theirs).convert("RGBA"), dtype=np.int16)
        if a.shape != b.shape:
            print(f"  {path.name}: size {a.shape[1]}x{a.shape[0]} against {b.shape[1]}x{b.shape[0]}")
            continue
        diff = np.abs(a - b).max(axis=2)
        verdict = "identical" if not diff.any() else f"{np.count_nonzero(diff)} pixels differ, by <= {diff.max()}"
        print(f"  {path.name}: {verdict}")


def _report(label: str, walls: list[float], cpus: list[float]) -> None:
    print(
        f"{label}: wall median {statistics.median(walls):.3f} s (min {min(walls):.3f}, max {max(walls):.3f}), "
        f"CPU median {statistics.median(cpus):.3f} s, {len(walls)} runs"
    )


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7, help="timed drawings of the set per case (default 7)")
    parser.add_argument("--results", type=int, default=1, help="results overlaid in each figure (default 1)")
    parser.add_argument("--per-figure", action="store_true", help="also time each figure, build and savefig")
    parser.add_argument("--keep", type=Path, metavar="DIR", help="keep the PNGs of the last repeat in DIR")
    parser.add_argument("--compare", type=Path, metavar="DIR", help="compare the PNGs pixel by pixel with DIR's")
    parser.add_argument("--profile", type=int, metavar="N", default=0, help="print the N costliest functions")
    parser.add_argument("--against", type=Path, metavar="DIR", help="time DIR's cranectl in turn with this one")
    parser.add_argument(
        "--cold", action="store_true", help="no figures prepared ahead (as when the results come before they are)"
    )
    parser.add_argument("--json", action="store_true", help=argparse.SUPPRESS)  # one line for --against
    args = parser.parse_args(argv)
    if args.against is not None:
        print(f"load average before: {_load()}")
        against(args.against, args.repeats, args.cold)
        print(f"load average after: {_load()}")
        return
    results = reference_results(args.results)
    n = next(iter(results.values())).t.size
    from cranectl.analysis import plotting

    plotting.warm_up()
    prepare = getattr(plotting, "prepare_figures", None)  # absent in versions before it (--against)
    start = time.process_time()
    prepared = prepare() if prepare is not None and not args.cold else 0
    ahead = time.process_time() - start
    if not args.json:
        print(f"python {sys.version.split()[0]}; {len(results)} result(s) of {n} samples; {os.cpu_count()} CPUs")
        print(f"figures prepared ahead: {prepared} ({ahead:.3f} s of CPU before the timed drawings)")
        print(f"load average before: {_load()}")
    with tempfile.TemporaryDirectory() as tmp:
        out = args.keep if args.keep is not None else Path(tmp) / "figures"
        cases = {f"workers={w}": time_set(results, out, w, args.repeats) for w in (1, 2)}
        if args.json:
            print(json.dumps({label: [walls[0], cpus[0]] for label, (walls, cpus) in cases.items()}))
            return
        for label, (walls, cpus) in cases.items():
            _report(label, walls, cpus)
        if args.per_figure:
            per_figure(results, Path(tmp), max(1, args.repeats // 2))
        if args.profile:
            from cranectl.analysis.plotting import plot_figures

            profiler = cProfile.Profile()
            profiler.runcall(plot_figures, results, Path(tmp) / "profiled", workers=1)
            pstats.Stats(profiler).sort_stats("tottime").print_stats(args.profile)
        if args.compare is not None:
            print(f"pixels against {args.compare}:")
            compare(out, args.compare)
    print(f"load average after: {_load()}")


if __name__ == "__main__":
    main()
