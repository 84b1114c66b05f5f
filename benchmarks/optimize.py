"""Benchmark of the slewing optimisation: NLP build, Ipopt time and iterations, warm re-solve, per model.

Usage: python benchmarks/optimize.py [--models full,reduced] [--modes vm,compiled] [--repeats N] [--cold-cache]

For each NLP model (full: elastic jib; reduced: rigid jib) and each evaluation mode (vm: CasADi's VM;
compiled: the per-point Jacobian and Hessian as C) it prints the NLP build time (for compiled, including gcc
when the library is not cached yet; --cold-cache uses an empty cache directory), the median Ipopt time of
N cold solves of the reference case, the iterations, a warm re-solve for a 2000 kg load from the reference
optimum (same NLP, no rebuild) and the residual sway of the optimum verified with the full model.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time

from cranectl.crane import build_crane
from cranectl.optimize import optimize_slew
from cranectl.problem import load_default_problem, with_values


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", default="full,reduced")
    parser.add_argument("--modes", default="vm,compiled")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--cold-cache", action="store_true", help="compile into an empty cache directory")
    args = parser.parse_args()
    if args.cold_cache:
        os.environ["CRANECTL_CACHE_DIR"] = tempfile.mkdtemp(prefix="cranectl-bench-")
    problem = load_default_problem()
    heavier = with_values(problem, load__mass=2000.0)
    full = build_crane(problem)
    print(f"machine: os.cpu_count() = {os.cpu_count()}; {args.repeats} cold solves each, medians")
    head = f"{'model':8} {'mode':9} {'build s':>8} {'ipopt s':>8} {'iter':>5} {'build+ipopt':>11} "
    print(head + f"{'warm re-solve s':>15} {'(iter)':>6} {'verified sway mm':>17}  status")
    for model in args.models.split(","):
        for mode in args.modes.split(","):
            compiled = mode == "compiled"
            t0 = time.perf_counter()
            first = optimize_slew(problem, model_choice=model, crane=full, compiled=compiled)
            wall_first = time.perf_counter() - t0
            solves = [first.nlp.solve_s] + [
                optimize_slew(problem, model_choice=model, crane=full, compiled=compiled, verify=False).nlp.solve_s
                for _ in range(args.repeats - 1)
            ]
            warm = optimize_slew(heavier, model_choice=model, compiled=compiled, verify=False, guess=first.nlp)
            ipopt_s = statistics.median(solves)
            sway = first.metrics.residual_sway_m * 1e3 if first.metrics else float("nan")
            print(
                f"{model:8} {mode:9} {first.build_s:8.2f} {ipopt_s:8.2f} {first.nlp.iterations:5d} "
                f"{first.build_s + ipopt_s:11.2f} {warm.nlp.solve_s:15.2f} {warm.nlp.iterations:6d} {sway:17.4f}  "
                f"{first.nlp.status} (first call with verification: {wall_first:.1f} s)"
            )


if __name__ == "__main__":
    main()
