"""The battery on the sweep's executors: two tiny cases in worker processes, their rows, and the resume."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import pytest

from cranectl.control.battery import case_path, run_battery
from cranectl.control.loop import run_loop
from cranectl.control.scenario import Scenario
from cranectl.problem.schema import Problem

KEYS = ("scenario", "controller", "slew_end_s", "residual_sway_m", "final_angle_error_rad", "limits_ok", "failed_steps")
T_END = 1.5  # s: tiny cases


@pytest.mark.slow
def test_battery_runs_its_cases_in_workers_and_resumes(tmp_path: Path, control_problem: Problem) -> None:
    problem = control_problem
    scenarios = [Scenario(name="nominal"), Scenario(name="rope_plus10", rope_length_error=0.10)]
    cases = tmp_path / "cases"
    seen: list[str] = []
    rows, errors = run_battery(
        problem, scenarios, ("mpc",), cases, KEYS, t_end=T_END, workers=2, progress=lambda r: seen.append(r["scenario"])
    )
    assert errors == []
    assert sorted(seen) == ["nominal", "rope_plus10"]
    assert [r["scenario"] for r in rows] == ["nominal", "rope_plus10"]
    # a worker's row is the in-process run's (the loop is deterministic: seeded noise, the same plant)
    direct = run_loop(problem, scenarios[1], t_end=T_END).metrics
    worker = json.loads(case_path(cases, "rope_plus10", "mpc").read_text())
    assert worker["final_angle_error_rad"] > 0.1  # mid-slew at 1.5 s: a figure that tells the runs apart
    for key in ("slew_end_s", "residual_sway_m", "final_angle_error_rad", "failed_steps", "limits_ok"):
        assert worker[key] == direct[key]
    assert worker["limits_ok"]
    # resume: a written case is not run again, a missing one is
    kept = case_path(cases, "nominal", "mpc")
    kept.write_text(json.dumps({**rows[0], "failed_steps": -1}) + "\n")
    case_path(cases, "rope_plus10", "mpc").unlink()
    seen.clear()
    rows, errors = run_battery(
        problem, scenarios, ("mpc",), cases, KEYS, t_end=T_END, workers=2, progress=lambda r: seen.append(r["scenario"])
    )
    assert errors == [] and seen == ["rope_plus10"]
    assert rows[0]["failed_steps"] == -1
    assert rows[1]["final_angle_error_rad"] == worker["final_angle_error_rad"]


@pytest.mark.slow
def test_battery_on_a_dask_cluster_gives_the_local_rows(
    tmp_path: Path, optional: Callable[[str], ModuleType], control_problem: Problem
) -> None:
    # the same cases on a live (local) Dask scheduler's workers: the rows equal the in-process runs'
    distributed = optional("distributed")  # a skip where it is missing; in CI (the dev extra has it) a failure
    problem = control_problem
    scenarios = [Scenario(name="nominal"), Scenario(name="rope_plus10", rope_length_error=0.10)]
    cases = tmp_path / "cases"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        rows, errors = run_battery(
            problem, scenarios, ("mpc", "zv"), cases, KEYS, t_end=T_END, scheduler=cluster.scheduler_address
        )
    assert errors == []
    assert [(r["scenario"], r["controller"]) for r in rows] == [
        ("nominal", "mpc"),
        ("nominal", "zv"),
        ("rope_plus10", "mpc"),
        ("rope_plus10", "zv"),
    ]
    direct = run_loop(problem, scenarios[1], t_end=T_END).metrics
    for key in ("slew_end_s", "residual_sway_m", "final_angle_error_rad", "failed_steps", "limits_ok"):
        assert rows[2][key] == direct[key]
    assert all(case_path(cases, r["scenario"], r["controller"]).is_file() for r in rows)
