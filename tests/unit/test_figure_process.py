"""Tests of cranectl.cli.figure_process: figures drawn by a process started before the run, as in the command's own."""

from __future__ import annotations

import multiprocessing
import subprocess
import sys
import time
from collections.abc import Mapping
from pathlib import Path

import pytest
from test_plotting import synthetic_result

from cranectl.analysis.plotting import plot_figures
from cranectl.cli import figure_process
from cranectl.cli.figure_process import FigureProcess
from cranectl.simulation.result import SimulationResult

pytestmark = pytest.mark.skipif(
    "fork" not in multiprocessing.get_all_start_methods(), reason="the figure process is forked"
)
STEMS = ["fig09_eta", "fig16_support_forces"]


def _two(results: Mapping[str, SimulationResult], out_dir: Path) -> list[Path]:
    return plot_figures(results, out_dir, dpi=40, stems=STEMS, workers=2)


def test_the_process_writes_the_files_of_plot_figures(tmp_path: Path) -> None:
    results = {"optimum": synthetic_result(0.002), "cycloidal": synthetic_result(0.5)}
    here = plot_figures(results, tmp_path / "here", dpi=40, stems=STEMS)
    (tmp_path / "there").mkdir()
    with FigureProcess(lambda: _two) as figures:
        assert figures._process.is_alive()
        figures.draw(results, tmp_path / "there")
        there = figures.wait()
    assert [p.name for p in there] == [p.name for p in here]
    for a, b in zip(here, there, strict=True):
        assert a.read_bytes() == b.read_bytes(), a.name
    assert figures._process.exitcode == 0


def test_a_failure_in_the_process_is_raised_by_wait(tmp_path: Path) -> None:
    def no_space(results: object, out_dir: Path) -> list[Path]:
        raise OSError(28, "No space left on device")

    with pytest.raises(OSError, match="No space left") as caught, FigureProcess(lambda: no_space) as figures:
        figures.draw({"run": synthetic_result(0.01)}, tmp_path)
        figures.wait()
    assert caught.value.errno == 28
    assert any("in the figure process" in note for note in caught.value.__notes__)
    assert not figures._process.is_alive()


def test_a_command_that_fails_first_stops_the_process(tmp_path: Path) -> None:
    start = time.perf_counter()
    with pytest.raises(ValueError, match="bad input"), FigureProcess(lambda: _two) as figures:
        raise ValueError("bad input")  # before anything was drawn
    assert not figures._process.is_alive()
    assert figures._process.exitcode != 0  # terminated, not left to import and wait
    assert time.perf_counter() - start < 30.0
    assert list(tmp_path.iterdir()) == []


def test_disabled_draws_nothing(tmp_path: Path) -> None:
    def never(results: object, out_dir: Path) -> list[Path]:
        raise AssertionError("drawn although disabled")

    with FigureProcess(lambda: never, enabled=False) as figures:
        figures.draw({"run": synthetic_result(0.01)}, tmp_path)
        assert figures.wait() == []
    assert figures._process is None


def test_warm_up_and_prepared_figures_change_no_pixel(tmp_path: Path) -> None:
    # in fresh processes: figures drawn after `warm_up`, and on the axes `prepare_figures` built ahead (in this
    # process and in forked workers), have the bytes of those drawn cold
    script = (
        f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); from pathlib import Path; "
        "from cranectl.analysis import plotting; from test_plotting import synthetic_result; "
        "mode = sys.argv[2]; mode != 'cold' and plotting.warm_up(); "
        "assert plotting.prepare_figures() == 9 if mode.startswith('prepared') else True; "
        "plotting.plot_figures({'a': synthetic_result(0.3), 'b': synthetic_result(0.1, slew_end=16.0)}, "
        "Path(sys.argv[1]), dpi=60, workers=2 if mode == 'prepared, forked' else 1)"
    )
    modes = ("cold", "warm", "prepared", "prepared, forked")
    for mode in modes:
        subprocess.run([sys.executable, "-c", script, str(tmp_path / mode), mode], check=True, timeout=300)
    for stem in [path.name for path in (tmp_path / "cold").iterdir()]:
        cold = (tmp_path / "cold" / stem).read_bytes()
        assert all((tmp_path / mode / stem).read_bytes() == cold for mode in modes), stem


def test_draw_does_not_wait_for_a_process_still_warming_up(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # the results (megabytes) are sent while the command writes its other files, not once the process reads them
    monkeypatch.setattr(figure_process, "_warm_up", lambda asked: time.sleep(3.0))
    results = {"run": synthetic_result(0.01, t_end=400.0)}  # 20,001 samples: more than a pipe holds
    with FigureProcess(lambda: _two) as figures:
        start = time.perf_counter()
        figures.draw(results, tmp_path)
        assert time.perf_counter() - start < 1.5
        assert [p.name for p in figures.wait()] == [f"{stem}.png" for stem in STEMS]


def test_a_failed_warm_up_is_raised_by_wait(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def no_matplotlib(asked: object) -> None:
        raise ImportError("No module named 'matplotlib'")

    monkeypatch.setattr(figure_process, "_warm_up", no_matplotlib)
    with pytest.raises(ImportError, match="matplotlib"), FigureProcess(lambda: _two) as figures:
        figures.draw({"run": synthetic_result(0.01)}, tmp_path)
        figures.wait()
    assert list(tmp_path.iterdir()) == []


def test_no_warm_up_once_the_results_are_there(monkeypatch: pytest.MonkeyPatch) -> None:
    from cranectl.analysis import plotting

    calls: list[str] = []
    monkeypatch.setattr(plotting, "warm_up", lambda: calls.append("warm_up"))
    monkeypatch.setattr(plotting, "prepare_figures", lambda stop: calls.append(f"prepare until {stop()}"))
    figure_process._warm_up(lambda: True)  # the results came while matplotlib was imported
    assert calls == []
    figure_process._warm_up(lambda: False)
    assert calls == ["warm_up", "prepare until False"]


@pytest.mark.parametrize(
    ("argv", "started"),
    [
        (["simulate"], True),
        (["simulate", "problems/dut0203_luff.toml", "--out", "x"], True),
        (["simulate", "--no-figures"], False),
        (["simulate", "--help"], False),
        (["optimize"], False),
        (["verify"], False),
        ([], False),
    ],
)
def test_started_for_a_command_line_that_draws_its_figures(argv: list[str], started: bool) -> None:
    process = figure_process.started_for(argv)
    try:
        assert (process is not None) == started
        if process is not None:
            assert process._process.is_alive()
    finally:
        if process is not None:
            process.close()
            process.close()  # idempotent, as the command and `main` both close it
            assert not process._process.is_alive()


def test_the_early_process_imports_neither_casadi_nor_the_model() -> None:
    # what `cranectl.cli.app` imports before it forks, and what the drawing process imports to draw: NumPy and
    # matplotlib, not CasADi or the model (`cranectl.lazy`); in a fresh interpreter, as `cranectl` starts
    code = (
        "import sys\n"
        "import cranectl.cli.app\n"
        "before = {'numpy', 'casadi', 'matplotlib'} & set(sys.modules)\n"
        "from cranectl.cli.figure_process import _warm_up\n"
        "_warm_up(lambda: True)\n"
        "from cranectl.simulation.result import SimulationResult\n"
        "print(sorted(before), 'casadi' in sys.modules, 'cranectl.model.crane_model' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["[]", "False", "False"]
