"""`cranectl sweep`: a 2 x 3 x 3 grid locally and on Dask, resuming from the journal, and bad sweep files.

The grid is the example's (load mass x luffing angle x slewing time) on a coarse, reduced-model NLP so that
a case costs about a second; one uninterrupted local run (module fixture) is the reference for the others.
"""

from __future__ import annotations

import contextlib
import io
import itertools
import json
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from cranectl.cli import sweep as sweep_cli
from cranectl.cli.app import main as cli_main
from cranectl.optimization.optimizer import optimize_slew
from cranectl.problem.files import default_problem_path, load_problem, with_values
from cranectl.sweep.runner import bound_status, run_sweep
from cranectl.sweep.spec import CaseSettings, SweepOutcome, journal_path, load_sweep
from cranectl.sweep.store import read_journal, read_table_csv, table_columns

GRID: dict[str, list[float | int]] = {
    "load.mass": [1000.0, 2000.0],  # kg
    "initial.luffing_angle_deg": [45, 50, 55],  # deg
    "manoeuvre.duration": [14, 15, 16],  # s
}
# A coarse NLP (10 intervals of 2 Radau points, 9 spline coefficients) on the rigid-jib model, 25 s verified:
# about 1 s a case (measured), where the reference problem's own settings take about 30 s.
BASE: dict[str, float | int] = {
    "optimization.intervals": 10,
    "optimization.collocation_degree": 2,
    "optimization.n_coefficients": 9,
    "manoeuvre.t_end": 25.0,
}
MODEL = "reduced"
# Wall times differ from run to run; every other column must not.
TIMING = frozenset({"solve_s", "build_s", "wall_s"})


def toml_value(value: object) -> str:
    return json.dumps(value)  # numbers and strings: JSON and TOML spell them alike


def write_sweep(
    folder: Path, *, grid: str | None = None, extra: str = "", output: str = "chart.csv", model: str = MODEL
) -> Path:
    grid_text = grid if grid is not None else "\n".join(f'"{k}" = {toml_value(v)}' for k, v in GRID.items())
    base_text = "\n".join(f'"{k}" = {toml_value(v)}' for k, v in BASE.items())
    text = (
        f'[sweep]\nproblem = "{default_problem_path()}"\noutput = "{output}"\nmodel = "{model}"\n{extra}\n'
        f"[base]\n{base_text}\n\n[grid]\n{grid_text}\n"
    )
    path = folder / "sweep.toml"
    path.write_text(text)
    return path


@dataclass(frozen=True)
class Run:
    code: int
    stdout: str
    stderr: str


def run_cli(*argv: str) -> Run:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli_main(["sweep", *argv])
    return Run(code, out.getvalue(), err.getvalue())


def assert_same_table(rows: list[dict], reference: list[dict]) -> None:
    """Equal row by row, column by column, except the wall times; floats to rounding."""
    assert len(rows) == len(reference)
    for row, ref in zip(rows, reference, strict=True):
        assert row.keys() == ref.keys()
        for name in row.keys() - TIMING:
            if name == "spline" and ref[name] is not None:
                a, b = json.loads(row[name]), json.loads(ref[name])
                assert a["degree"] == b["degree"]
                np.testing.assert_allclose(a["knots"], b["knots"], rtol=1e-12)
                np.testing.assert_allclose(a["coefficients"], b["coefficients"], rtol=1e-9, atol=1e-12)
            elif isinstance(ref[name], float):
                assert row[name] == pytest.approx(ref[name], rel=1e-9, abs=1e-12), name
            else:
                assert row[name] == ref[name], name


@dataclass(frozen=True)
class Reference:
    sweep_file: Path
    outcome: SweepOutcome
    rows: list[dict]


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Reference:
    """The uninterrupted local sweep with 2 worker processes."""
    path = write_sweep(tmp_path_factory.mktemp("sweep"))
    outcome = run_sweep(load_sweep(path), workers=2)
    return Reference(path, outcome, read_table_csv(outcome.spec.output))


@pytest.fixture
def sweep_copy(tmp_path: Path) -> Path:
    return write_sweep(tmp_path)


# --------------------------------------------------------------------------------------------
# (1) local
# --------------------------------------------------------------------------------------------


def test_local_sweep_gives_one_row_per_grid_point(reference: Reference) -> None:
    rows, outcome = reference.rows, reference.outcome
    assert len(rows) == 18
    assert list(rows[0]) == list(table_columns(outcome.spec))
    expected = list(itertools.product(*GRID.values()))
    assert [tuple(row[key] for key in GRID) for row in rows] == expected
    assert [row["case"] for row in rows] == list(range(1, 19))
    assert len({row["case_id"] for row in rows}) == 18
    assert [row["status"] for row in rows] == ["ok"] * 18
    assert all(row["success"] and row["nlp_model"] == MODEL for row in rows)
    # What the rows hold, measured 2026-12-17 (this fixture): verified sway 0.50-1.13 m (the coarse NLP has three
    # free spline coefficients), 6-26 Ipopt iterations, the verification 0.97-1.19 x the NLP's rigid-jib prediction,
    # 1000 and 2000 kg within 0.66 % of each other. Theory: a pendulum's sway does not depend on its mass, and a
    # longer slew of the same angle leaves less of it.
    for row in rows:
        assert 0 < row["iterations"] <= 60, row["iterations"]
        assert 0.7 < row["residual_sway_m"] / row["predicted_residual_sway_m"] < 1.4, row
    sway = {tuple(row[key] for key in GRID): row["residual_sway_m"] for row in rows}
    for angle in GRID["initial.luffing_angle_deg"]:
        for duration in GRID["manoeuvre.duration"]:
            light, heavy = (sway[(mass, angle, duration)] for mass in GRID["load.mass"])
            assert heavy == pytest.approx(light, rel=0.015), (angle, duration)
        for mass in GRID["load.mass"]:
            by_duration = [sway[(mass, angle, duration)] for duration in GRID["manoeuvre.duration"]]
            assert by_duration == sorted(by_duration, reverse=True), (mass, angle, by_duration)
    # every case was computed in this run, and the journal is gone with the table written
    assert sorted(outcome.computed) == sorted(row["case_id"] for row in rows) and outcome.reused == ()
    assert not journal_path(outcome.spec.output).exists()


def test_a_row_equals_an_independent_optimisation_of_its_case(reference: Reference) -> None:
    row = next(r for r in reference.rows if (r["load.mass"], r["initial.luffing_angle_deg"]) == (2000.0, 50))
    changes = {**BASE, **{key: row[key] for key in GRID}}
    problem = with_values(load_problem(default_problem_path()), **{k.replace(".", "__"): v for k, v in changes.items()})
    alone = optimize_slew(problem, model_choice=MODEL)
    assert alone.success and alone.metrics is not None
    assert row["residual_sway_m"] == pytest.approx(alone.metrics.residual_sway_m, rel=1e-9)
    assert row["predicted_residual_sway_m"] == pytest.approx(alone.nlp.predicted_sway_m, rel=1e-9)
    assert row["eta_max"] == pytest.approx(alone.metrics.eta_max, rel=1e-12)
    assert row["iterations"] == alone.nlp.iterations
    spline = json.loads(row["spline"])
    assert spline["degree"] == alone.drive.degree
    np.testing.assert_allclose(spline["coefficients"], alone.drive.coefficients, rtol=1e-9, atol=1e-12)


# --------------------------------------------------------------------------------------------
# (2) Dask
# --------------------------------------------------------------------------------------------


def test_the_same_sweep_on_a_dask_cluster_gives_the_same_table(
    reference: Reference, tmp_path: Path, optional: Callable[[str], ModuleType]
) -> None:
    distributed = optional("distributed")  # a skip where it is missing; in CI (the dev extra has it) a failure
    out = tmp_path / "dask.csv"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        result = run_cli(str(reference.sweep_file), "--out", str(out), "--scheduler", cluster.scheduler_address)
    assert result.code == 0, result.stderr
    assert "18 cases, 18 ok, 0 failed; 18 computed, 0 reused" in result.stdout
    assert_same_table(read_table_csv(out), reference.rows)
    assert not journal_path(out).exists()


# --------------------------------------------------------------------------------------------
# (3) resume
# --------------------------------------------------------------------------------------------


@contextlib.contextmanager
def interrupt_after(monkeypatch: pytest.MonkeyPatch, k: int) -> Iterator[None]:
    """Ctrl-C right after the k-th progress line, i.e. once k cases are in the journal."""
    real = sweep_cli._case_line
    calls = []

    def line(finished: int, total: int, result: object) -> str:
        calls.append(result)
        if len(calls) == k:
            raise KeyboardInterrupt
        return real(finished, total, result)

    with monkeypatch.context() as m:
        m.setattr(sweep_cli, "_case_line", line)
        yield


def computed_cases(stderr: str) -> list[int]:
    return [int(line.split("case ")[1].split(":")[0]) for line in stderr.splitlines() if "] case " in line]


def test_an_interrupted_sweep_resumes_without_recomputing(
    reference: Reference, sweep_copy: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = sweep_copy.parent / "chart.csv"
    journal = journal_path(out)
    with interrupt_after(monkeypatch, 4):
        first = run_cli(str(sweep_copy), "--workers", "2")
    assert first.code == 130
    assert "interrupted after 4 of 18 cases" in first.stderr and str(journal) in first.stderr
    assert not out.exists()
    kept, bad = read_journal(journal)
    assert len(kept) == 4 and bad == 0
    by_id = {row["case_id"]: row for row in reference.rows}
    assert kept.keys() <= by_id.keys()
    # and a 5th case killed while its line was being written: half a line, no newline
    cut = next(r for r in reference.outcome.results if r.case_id not in kept)
    text = json.dumps(cut.to_record())
    with journal.open("a") as f:
        f.write(text[: len(text) // 2])

    seen: list[tuple[int, int]] = []
    real = sweep_cli._case_line

    def spy(finished: int, total: int, result: object) -> str:
        if not seen:  # the first record of the rerun is on a line of its own, after the cut one
            records, unreadable = read_journal(journal)
            seen.append((len(records), unreadable))
        return real(finished, total, result)

    monkeypatch.setattr(sweep_cli, "_case_line", spy)
    second = run_cli(str(sweep_copy), "--workers", "2")
    assert second.code == 0, second.stderr
    assert "4 reused from chart.csv.partial.jsonl, 14 to run" in second.stderr
    assert "1 unreadable or stale journal lines ignored" in second.stderr
    assert "14 computed, 4 reused" in second.stdout
    assert seen == [(5, 1)]
    recomputed = computed_cases(second.stderr)
    assert cut.number in recomputed
    assert sorted(recomputed + [r.number for r in kept.values()]) == list(range(1, 19))
    rows = read_table_csv(out)
    assert_same_table(rows, reference.rows)
    # the reused rows are the journal's, timings included: they were not computed again
    for row in rows:
        if row["case_id"] in kept:
            assert row["wall_s"] == kept[row["case_id"]].wall_s
    assert not journal.exists()


# --------------------------------------------------------------------------------------------
# (5) a line cut short by a kill
# --------------------------------------------------------------------------------------------


def test_a_truncated_last_journal_line_is_ignored(reference: Reference, tmp_path: Path) -> None:
    journal = tmp_path / "chart.csv.partial.jsonl"
    records = [json.dumps(r.to_record(), sort_keys=True) for r in reference.outcome.results]
    last = reference.outcome.results[-1]
    for cut in (1, len(records[-1]) // 2, len(records[-1]) - 1):  # cut anywhere in the last line
        journal.write_text("\n".join(records[:-1]) + "\n" + records[-1][:cut])
        kept, bad = read_journal(journal)
        assert bad == 1 and last.case_id not in kept
        assert list(kept.values()) == list(reference.outcome.results[:-1])


# --------------------------------------------------------------------------------------------
# (4) bad sweep files
# --------------------------------------------------------------------------------------------

GRID_TEXT = "\n".join(f'"{k}" = {toml_value(v)}' for k, v in GRID.items())


@pytest.mark.parametrize(
    ("grid", "extra", "key", "words"),
    [
        (GRID_TEXT, 'outptu = "x.csv"', "sweep.outptu", "unknown key"),
        ('"load.mass" = []', "", 'grid."load.mass"', "empty list"),
        ('"load.mass" = [1000.0, "heavy"]', "", 'grid."load.mass"', "item 2 must be a finite number"),
        ('"load.weight" = [1000.0]', "", 'grid."load.weight"', "unknown key"),
        ('"load.mass" = [1000.0, -500.0]', "", 'grid."load.mass"', "value -500: must be > 0"),
        ('"load.mass" = [1000.0, 1000]', "", 'grid."load.mass"', "given twice"),
        ('"massload" = [1000.0]', "", 'grid."massload"', "dotted problem key"),
        (GRID_TEXT, "", "sweep.model", "must be one of"),
        (GRID_TEXT, 'objective = "time"', "sweep.max_sway", "is needed"),
        (GRID_TEXT, 'objective = "time"\nmax_sway = -0.02', "sweep.max_sway", "positive"),
        (GRID_TEXT, "max_sway = 0.02", "sweep.max_sway", "time"),
        (GRID_TEXT, 'objective = "fast"', "sweep.objective", "must be one of"),
    ],
    ids=[
        "unknown key",
        "empty list",
        "not a number",
        "unknown grid key",
        "negative mass",
        "repeated",
        "undotted",
        "bad model",
        "time without bound",
        "negative bound",
        "bound without time",
        "bad objective",
    ],
)
def test_a_bad_sweep_file_is_refused_before_anything_runs(
    tmp_path: Path, grid: str, extra: str, key: str, words: str
) -> None:
    model = "rigid" if key == "sweep.model" else MODEL
    path = write_sweep(tmp_path, grid=grid, extra=extra, output="out/chart.csv", model=model)
    result = run_cli(str(path))
    assert result.code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr
    assert lines[0].startswith(f"cranectl: error: {path}: {key}: ")
    assert words in lines[0]
    assert not (tmp_path / "out").exists()


def test_a_bad_base_value_names_the_base_key(tmp_path: Path) -> None:
    path = write_sweep(tmp_path, extra="", output="out/chart.csv")
    path.write_text(path.read_text().replace('"optimization.intervals" = 10', '"optimization.intervals" = 2'))
    result = run_cli(str(path))
    assert result.code == 2
    assert result.stderr.startswith(f'cranectl: error: {path}: base."optimization.intervals": value 2: ')
    assert not (tmp_path / "out").exists()


def test_a_bad_output_name_is_refused(sweep_copy: Path) -> None:
    result = run_cli(str(sweep_copy), "--out", str(sweep_copy.parent / "chart.xlsx"))
    assert result.code == 2 and "must end in .csv or .parquet" in result.stderr
    assert not any(p.name.startswith("chart") for p in sweep_copy.parent.iterdir())


def test_a_missing_dask_is_a_clear_error(sweep_copy: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import builtins

    real_import = builtins.__import__

    def no_distributed(name: str, *args: object, **kwargs: object) -> object:
        if name == "distributed" or name.startswith("distributed."):
            raise ImportError(f"No module named {name!r}")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_distributed)
    result = run_cli(str(sweep_copy), "--scheduler", "tcp://127.0.0.1:1")
    assert result.code == 2
    assert "pip install 'cranectl[sweep]'" in result.stderr
    assert not (sweep_copy.parent / "chart.csv").exists()


def test_failed_cases_are_rows_and_the_exit_code_is_3(tmp_path: Path) -> None:
    """A slew that no profile can do within the limits fails alone; the table is still written."""
    # 90 deg at 0.21 rad/s and 0.1 rad/s^2 takes at least 9.58 s (bang-bang bound): 9 s is impossible
    path = write_sweep(tmp_path, grid='"manoeuvre.duration" = [9, 15]')
    result = run_cli(str(path), "--workers", "1")
    assert result.code == 3
    assert "1 of 2 cases failed (first: case 1, infeasible:" in result.stderr
    rows = read_table_csv(tmp_path / "chart.csv")
    assert [row["success"] for row in rows] == [False, True]
    assert rows[0]["status"].startswith("infeasible: ") and rows[0]["spline"] is None
    assert rows[0]["residual_sway_m"] is None and math.isfinite(rows[1]["residual_sway_m"])


@pytest.mark.parametrize(
    ("max_sway", "sway", "ok"), [(None, 5.0, True), (0.05, 0.05, True), (0.05, 0.0500001, False), (0.02, 0.148, False)]
)
def test_a_row_over_its_sway_bound_says_so(max_sway: float | None, sway: float, ok: bool) -> None:
    status = bound_status(CaseSettings("reduced", "energy" if max_sway is None else "time", max_sway), sway)
    assert (status == "ok") == ok, status


def test_a_time_objective_sweep_charts_the_shortest_slews(tmp_path: Path) -> None:
    # the chart of the shortest slews: each case's T is the optimum, above the bang-bang bound of the limits
    bound = 0.05  # m
    grid = '"load.mass" = [1000.0, 2000.0]'
    path = write_sweep(tmp_path, grid=grid, extra=f'objective = "time"\nmax_sway = {bound}')
    outcome = run_sweep(load_sweep(path), workers=2)
    rows = read_table_csv(outcome.spec.output)
    problem = load_problem(default_problem_path())
    t_min = (
        problem.manoeuvre.slew_angle / problem.limits.max_speed
        + problem.limits.max_speed / problem.limits.max_acceleration
    )
    assert [row["load.mass"] for row in rows] == [1000.0, 2000.0]
    for row in rows:
        assert row["success"], row["status"]
        # the coarse NLP of these tests (three free spline coefficients) needs longer than the problem's 15 s:
        # 20.12 s and 19.85 s measured 2026-12-17
        assert t_min < problem.manoeuvre.duration < row["duration_s"] < 21.0, row["duration_s"]
        assert row["predicted_residual_sway_m"] <= bound * (1 + 1e-6)
        # the rigid-jib NLP meets the bound on its own model; verified on the full one these rows leave 0.148 and
        # 0.147 m (measured), and the row says so instead of a plain "ok"
        over = row["residual_sway_m"] > bound
        assert row["status"].startswith("over bound") == over, (row["status"], row["residual_sway_m"])
        if over:
            assert f"{1000 * row['residual_sway_m']:.3g} mm > max_sway {1000 * bound:.3g} mm" in row["status"]
    # the expected T of a row: the same time-optimal NLP solved alone
    changes = {**BASE, "load.mass": rows[1]["load.mass"]}
    alone = optimize_slew(
        with_values(problem, **{k.replace(".", "__"): v for k, v in changes.items()}),
        model_choice=MODEL,
        objective="time",
        max_sway=bound,
        verify=False,
    )
    assert alone.nlp.success
    assert rows[1]["duration_s"] == pytest.approx(alone.nlp.duration, rel=1e-9)


# --------------------------------------------------------------------------------------------
# (5) the workers end with their parent
# --------------------------------------------------------------------------------------------


def _children(pid: int) -> list[int]:
    """The pids whose parent is `pid` (from /proc)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            after_name = stat.read_text().rpartition(")")[2].split()
        except OSError:  # the process ended while we looked
            continue
        if int(after_name[1]) == pid:
            found.append(int(stat.parent.name))
    return found


def _running(pid: int) -> bool:
    """Whether `pid` is a live process (a zombie waiting to be reaped is not)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0]
    except OSError:
        return False
    return state != "Z"


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads the process table from /proc")
def test_the_workers_end_when_the_sweep_is_killed(tmp_path: Path) -> None:
    """SIGKILL of `cranectl sweep --workers 1` mid-case: its worker process must not live on as an orphan."""
    # one case with the reference problem's own NLP (about 30 s), so the worker is busy when its parent dies
    path = write_sweep(tmp_path, grid='"load.mass" = [1000.0]', model="full")
    path.write_text(path.read_text().split("[base]")[0] + '[grid]\n"load.mass" = [1000.0]\n')
    proc = subprocess.Popen(
        [sys.executable, "-m", "cranectl", "sweep", str(path), "--workers", "1", "--quiet"],
        cwd=tmp_path,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    workers: list[int] = []
    try:
        deadline = time.monotonic() + 60.0
        while not workers and time.monotonic() < deadline and proc.poll() is None:
            workers = [pid for pid in _children(proc.pid) if "spawn_main" in _cmdline(pid)]
            time.sleep(0.1)
        assert workers, "the sweep started no worker process"
        time.sleep(2.0)  # let the worker get into its case
        assert proc.poll() is None, "the sweep ended before it could be killed"
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        deadline = time.monotonic() + 5.0
        while any(_running(pid) for pid in workers) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not [pid for pid in workers if _running(pid)], "a worker outlived the killed sweep"
    finally:
        if proc.poll() is None:
            proc.kill()
        for pid in workers:  # on failure, do not leave the orphan behind
            if _running(pid):
                os.kill(pid, signal.SIGKILL)
