"""Benchmark of the slewing optimisation: NLP build time, Ipopt time and iterations, full and reduced model.

Usage: python benchmarks/optimize.py [--models full,reduced] [--repeats N]

Each repeat re-solves the already built NLP (cold start from the cycloidal profile), so the build is timed once.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

from cranectl.crane import build_crane
from cranectl.optimize import optimize_slew
from cranectl.problem import load_default_problem


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", default="reduced,full")
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args()
    problem = load_default_problem()
    full = build_crane(problem)
    print(f"machine: os.cpu_count() = {os.cpu_count()}")
    print(f"{'model':8} {'build s':>8} {'ipopt s':>9} {'iter':>5} {'status':26} {'verified sway mm':>17}")
    for model in args.models.split(","):
        t0 = time.perf_counter()
        result = optimize_slew(problem, model_choice=model, crane=full)
        first_total = time.perf_counter() - t0
        solves = [result.nlp.solve_s]
        for _ in range(args.repeats - 1):
            solves.append(optimize_slew(problem, model_choice=model, crane=full, verify=False).nlp.solve_s)
        sway = result.metrics.residual_sway_m * 1e3 if result.metrics else float("nan")
        print(
            f"{model:8} {result.build_s:8.1f} {statistics.median(solves):9.1f} {result.nlp.iterations:5d} "
            f"{result.nlp.status:26} {sway:17.4f}   (first call in all {first_total:.1f} s)"
        )


if __name__ == "__main__":
    main()
