"""The optimised slewing profile: infeasible requests, and the residual sway of the verified optimum."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cranectl.baselines import baseline_drives
from cranectl.cli import main
from cranectl.crane import Crane, manoeuvre_drives
from cranectl.drives import check_limits
from cranectl.metrics import compute_metrics
from cranectl.optimize import optimize_slew
from cranectl.problem import Problem, default_problem_path, with_values
from cranectl.simulate import simulate


def test_an_impossible_slew_is_refused_and_writes_nothing(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    text = default_problem_path().read_text().replace("duration = 15.0", "duration = 3.0")
    bad = tmp_path / "fast.toml"
    bad.write_text(text)
    out = tmp_path / "out"
    code = main(["optimize", str(bad), "--out", str(out)])
    assert code == 2
    err = capsys.readouterr().err
    assert "impossible" in err and "3 s" in err
    assert not out.exists()


def test_optimised_profile_leaves_millimetres_of_sway(reference_problem: Problem, reference_crane: Crane) -> None:
    result = optimize_slew(reference_problem, crane=reference_crane)
    assert result.success, result.status
    lim, man = reference_problem.limits, reference_problem.manoeuvre
    report = check_limits(result.drive, man.duration, lim.max_speed, lim.max_acceleration, dt=1e-3)
    assert report.ok, report.violations
    sway = result.metrics.residual_sway_m
    assert sway <= 2e-3
    baselines = {}
    for name in ("cycloidal", "zvd"):
        drive = baseline_drives(reference_problem, reference_crane)[name]
        run = simulate(
            reference_crane.model, reference_crane.static, manoeuvre_drives(reference_problem, drive), man.t_end
        )
        baselines[name] = compute_metrics(run).residual_sway_m
    assert sway * 200 <= baselines["cycloidal"]
    assert sway < baselines["zvd"]
    assert np.isfinite(result.nlp.predicted_sway_m)


# The rope cannot get 6 m longer (the load hangs 2 m above the ground): it gets 6 m shorter. T = 12 s leaves
# 0.5-1.6 m whatever the spline (measured; 13 s: 0.48 m): the drive limits leave no sway-free slew that short.
@pytest.mark.parametrize(
    "change", [{"load__mass": 2000.0}, {"initial__load_height": 8.0}, {"manoeuvre__duration": 14.0}], ids=str
)
def test_changed_cases_reach_the_same_bound(reference_problem: Problem, change: dict) -> None:
    result = optimize_slew(with_values(reference_problem, **change))
    assert result.success, result.status
    assert result.metrics.residual_sway_m <= 2e-3
