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
(`cranectl.control`: ``cc.run_loop(problem, cc.load_scenario(path))``) are imported on first use, like every
name here (`cranectl.lazy`): ``import cranectl`` itself imports none of the stages.
"""

from __future__ import annotations

from cranectl.lazy import lazy_package

__version__ = "0.1.0"

# name -> the module that defines it, imported on first access: matplotlib and Exudyn cost seconds to import and
# many uses need neither; the optimisation stage (scipy.optimize, scipy.sparse) costs a quarter of a second
_EXPORTS = {
    "Metrics": "analysis.metrics",
    "compute_metrics": "analysis.metrics",
    "baseline_drives": "drives.baselines",
    "rope_length": "drives.baselines",
    "DriveSet": "drives.drive_set",
    "manoeuvre_drives": "drives.manoeuvre",
    "read_profile_csv": "drives.profile_csv",
    "write_profile_csv": "drives.profile_csv",
    "BSplineDrive": "drives.profiles",
    "Cycloidal": "drives.profiles",
    "Drive": "drives.profiles",
    "Hold": "drives.profiles",
    "SampledDrive": "drives.profiles",
    "Trapezoid": "drives.profiles",
    "ei": "drives.shaping",
    "two_hump_ei": "drives.shaping",
    "zv": "drives.shaping",
    "zvd": "drives.shaping",
    "CranectlError": "errors",
    "ProblemError": "errors",
    "Crane": "model.crane",
    "build_crane": "model.crane",
    "load_default_problem": "problem.files",
    "load_problem": "problem.files",
    "with_values": "problem.files",
    "Problem": "problem.schema",
    "SimulationResult": "simulation.result",
    "SimulationOptions": "simulation.simulate",
    "simulate": "simulation.simulate",
    "OptimizationResult": "optimization.optimizer",
    "optimize_slew": "optimization.optimizer",
    "insensitivity": "optimization.robust",
    "robust_scenarios": "optimization.robust",
    "plot_figures": "analysis.plotting",
    "insensitivity_figure": "analysis.plotting",
    "run_verification": "verify",
    "write_verification": "verify",
    "run_loop": "control.loop",
    "LoopResult": "control.loop",
    "Scenario": "control.scenario",
    "load_scenario": "control.scenario",
}

__all__ = ["__version__", *sorted(_EXPORTS)]

# the stages, reachable as ``cc.<stage>`` without an import of their own
_STAGES = ("problem", "model", "drives", "simulation", "analysis", "optimization", "io", "verify", "sweep", "control")

lazy_package(__name__, _EXPORTS, subpackages=_STAGES, extra=("__version__",))
