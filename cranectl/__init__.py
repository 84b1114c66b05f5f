"""cranectl: sway-free slewing of mobile telescopic cranes.

The curated API, in the way of ``import control as ct``::

    import cranectl as cc

    problem = cc.load_problem("problems/dut0203_slew90.toml")   # or cc.load_default_problem()
    crane = cc.build_crane(problem)                               # jib modes, CasADi model, static state
    result = cc.simulate(crane.model, crane.static, cc.manoeuvre_drives(problem), t_end=120.0)
    print(cc.compute_metrics(result).residual_sway_m)             # m
    best = cc.optimize_slew(problem)                              # collocation + Ipopt, verified by simulation

The stages live in subpackages, each importing only the ones below it:
`problem` < `model` < `drives` < `simulation` < `analysis` < `optimization` < `io` < `verify` < `sweep` < `control`
< `cli`. Figures (`cranectl.analysis.plotting`, matplotlib), the Exudyn model (`cranectl.verify`) and the closed loop
(`cranectl.control`: ``cc.run_loop(problem, cc.load_scenario(path))``) are imported on first use.
"""

from __future__ import annotations

import importlib
from typing import Any

from cranectl.analysis.metrics import Metrics, compute_metrics
from cranectl.drives.baselines import baseline_drives, rope_length
from cranectl.drives.drive_set import DriveSet
from cranectl.drives.manoeuvre import manoeuvre_drives
from cranectl.drives.profile_csv import read_profile_csv, write_profile_csv
from cranectl.drives.profiles import BSplineDrive, Cycloidal, Drive, Hold, SampledDrive, Trapezoid
from cranectl.drives.shaping import ei, two_hump_ei, zv, zvd
from cranectl.errors import CranectlError, ProblemError
from cranectl.model.crane import Crane, build_crane
from cranectl.problem.files import load_default_problem, load_problem, with_values
from cranectl.problem.schema import Problem
from cranectl.simulation.result import SimulationResult
from cranectl.simulation.simulate import SimulationOptions, simulate

__version__ = "0.1.0"

# name -> module, imported on first access: matplotlib and Exudyn cost seconds to import and many uses need neither;
# the optimisation stage (scipy.optimize, scipy.sparse) costs a quarter of a second of every `cranectl simulate`.
_LAZY = {
    "OptimizationResult": "cranectl.optimization.optimizer",
    "optimize_slew": "cranectl.optimization.optimizer",
    "insensitivity": "cranectl.optimization.robust",
    "robust_scenarios": "cranectl.optimization.robust",
    "plot_figures": "cranectl.analysis.plotting",
    "insensitivity_figure": "cranectl.analysis.plotting",
    "run_verification": "cranectl.verify",
    "write_verification": "cranectl.verify",
    "run_loop": "cranectl.control.loop",
    "LoopResult": "cranectl.control.loop",
    "Scenario": "cranectl.control.scenario",
    "load_scenario": "cranectl.control.scenario",
}

__all__ = [
    "BSplineDrive",
    "Crane",
    "CranectlError",
    "Cycloidal",
    "Drive",
    "DriveSet",
    "Hold",
    "Metrics",
    "Problem",
    "ProblemError",
    "SampledDrive",
    "SimulationOptions",
    "SimulationResult",
    "Trapezoid",
    "__version__",
    "baseline_drives",
    "build_crane",
    "compute_metrics",
    "ei",
    "load_default_problem",
    "load_problem",
    "manoeuvre_drives",
    "read_profile_csv",
    "rope_length",
    "simulate",
    "two_hump_ei",
    "with_values",
    "write_profile_csv",
    "zv",
    "zvd",
    *_LAZY,
]


# the stages, reachable as ``cc.<stage>`` without an import of their own
_STAGES = ("problem", "model", "drives", "simulation", "analysis", "optimization", "io", "verify", "sweep", "control")


def __dir__() -> list[str]:
    # the curated names and the stages (not this module's own imports such as `importlib` or `Any`)
    return sorted({*__all__, *_STAGES})


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    if name in _STAGES:
        return importlib.import_module(f"cranectl.{name}")
    raise AttributeError(f"module 'cranectl' has no attribute {name!r}")
