"""The figures of a command drawn by a process started before the run, which imports matplotlib meanwhile.

A command that writes figures spends a third of a second or more importing matplotlib and building its mathtext
grammar, and the run before (model, integration) keeps one CPU busy. A process forked at the start of the
command does that import on another CPU during the run, and then warms matplotlib up and builds the usual figures'
empty axes until the results are there (`cranectl.analysis.plotting.prepare_figures`; neither if they came during
the import). The results are sent to it and it draws the figures (`plot_figures`, itself on two forked
processes) while the command writes its other files. The command itself never imports matplotlib. Where the
platform cannot fork, the figures are drawn in the command's own process.

`started_for` starts the process for a command line before the command imports CasADi, the model and the rest
of cranectl: the process needs none of them (`cranectl.lazy`), and it has matplotlib imported and the figures'
axes built (0.4 s of CPU) before the results are there.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
import pickle
import sys
import threading
import traceback
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # imported by the drawing process when the results come: the command forks it before NumPy
    from cranectl.simulation.result import SimulationResult

__all__ = ["FIGURE_WORKERS", "NO_FIGURES", "FigureProcess", "plot_figures", "started_for"]

PlotFunction = Callable[[Mapping[str, "SimulationResult"], Path], list[Path]]

# Processes drawing the figures: a second CPU can halve their time, more gain little for 9 figures; one CPU, one.
FIGURE_WORKERS = min(2, os.cpu_count() or 1)
# The commands that draw their figures in this process, and the option that turns them off
FIGURE_COMMANDS = ("simulate",)
NO_FIGURES = "--no-figures"


def plot_figures(results: Mapping[str, SimulationResult], out_dir: Path) -> list[Path]:
    """`cranectl.analysis.plotting.plot_figures` on `FIGURE_WORKERS` processes, imported on first use."""
    from cranectl.analysis.plotting import plot_figures as plot

    return plot(results, out_dir, workers=FIGURE_WORKERS)


def _plot() -> PlotFunction:
    return plot_figures  # looked up when the figures are drawn (a test may replace it)


def _plain(result: SimulationResult) -> dict[str, object]:
    """A result's fields in picklable form (its outputs and meta are read-only mapping proxies)."""
    fields = {f.name: getattr(result, f.name) for f in dataclasses.fields(result)}
    return {**fields, "outputs": dict(result.outputs), "meta": dict(result.meta)}


def _warm_up(asked: Callable[[], bool]) -> None:
    """Import matplotlib, then, until `asked()` (the results are there), warm it up and build the figures' axes."""
    from cranectl.analysis.plotting import prepare_figures, warm_up

    # Results there already (a short run, a busy machine): the drawing processes load fonts and parser side by
    # side instead (drawing the set at once took 0.96 against 1.05 s of wall after a warm-up)
    if not asked():
        warm_up()
        prepare_figures(stop=asked)


def _serve(conn: Any, plot: Callable[[], PlotFunction]) -> None:
    """The drawing process: import and warm up, draw once asked, send back the paths or the exception."""
    failure: BaseException | None = None
    try:
        _warm_up(conn.poll)
    except KeyboardInterrupt:
        return
    except BaseException as exc:  # e.g. matplotlib missing: the command hears of it when it asks for figures
        exc.add_note(f"(in the figure process)\n{traceback.format_exc()}")
        failure = exc
    try:
        plain, out_dir = conn.recv()
    except (EOFError, KeyboardInterrupt):  # the command ended (or was interrupted) before asking
        return
    reply: tuple[str, object] = ("error", failure)
    if failure is None:
        from cranectl.simulation.result import SimulationResult

        results = {label: SimulationResult(**fields) for label, fields in plain.items()}
        try:
            reply = ("ok", plot()(results, out_dir))
        except BaseException as exc:  # every failure goes back to the command, which reports it
            exc.add_note(f"(in the figure process)\n{traceback.format_exc()}")
            reply = ("error", exc)
    try:
        try:
            conn.send(reply)
        except (pickle.PicklingError, TypeError, AttributeError):  # an exception that cannot be pickled: its text
            conn.send(("error", RuntimeError(f"{type(reply[1]).__name__}: {reply[1]}")))
    except OSError:  # the command is gone (killed): nobody to tell
        return


class FigureProcess:
    """Figures drawn by a forked process that is started (and imports matplotlib) before the run.

    Use as a context manager: ``start`` on entry, `draw` once the results are there, `wait` for the files;
    leaving the block ends the process if it is still running (an error in the command, an interrupt).

    Parameters
    ----------
    plot : returns the function that draws the figures, ``plot_figures(results, out_dir) -> paths`` (default:
        `plot_figures`); called in the drawing process when asked to draw (or in this one without fork), so that
        it is looked up then
    enabled : False: no process, `draw` and `wait` do nothing (a command run with ``--no-figures``)
    """

    def __init__(self, plot: Callable[[], PlotFunction] = _plot, enabled: bool = True) -> None:
        self._plot = plot
        self._enabled = enabled
        self._forked = enabled and "fork" in multiprocessing.get_all_start_methods()
        self._process: Any = None
        self._conn: Any = None
        self._paths: list[Path] = []
        self._asked = False
        self._done = False  # the drawing process has replied (and ends by itself)
        self._sender: threading.Thread | None = None
        self._send_error: OSError | None = None

    def __enter__(self) -> FigureProcess:
        self.start()
        return self

    def start(self) -> None:
        """Fork the drawing process (once; nothing without fork or when disabled)."""
        if self._forked and self._process is None:
            # nothing buffered may be written twice, once by each process
            sys.stdout.flush()
            sys.stderr.flush()
            context = multiprocessing.get_context("fork")
            self._conn, child = context.Pipe()
            # not a daemon: it forks the processes that draw (`plot_figures`)
            self._process = context.Process(target=_serve, args=(child, self._plot))
            self._process.start()
            child.close()

    def draw(self, results: Mapping[str, SimulationResult], out_dir: Path) -> None:
        """Start drawing the figures of `results` into `out_dir` (without fork: draw them now)."""
        if not self._enabled:
            return
        self._asked = True
        if self._forked:
            # Only what the figures read (3.2 of the reference run's 8 MB), pickled here, so that the first bytes
            # are in the pipe at once: the drawing process looks for them before each figure it prepares (the
            # thread's pickling had let it start another, up to 0.1 s). Sent by a thread: a process still importing
            # matplotlib reads them only once it is ready, and this one writes its files meanwhile (the pipe's
            # writes release the GIL).
            from cranectl.analysis.figure_view import figure_view  # with NumPy, which a command has by now

            request = ({label: _plain(figure_view(r)) for label, r in results.items()}, Path(out_dir))
            data = pickle.dumps(request, protocol=pickle.HIGHEST_PROTOCOL)  # what `recv` unpickles
            self._sender = threading.Thread(target=self._send, args=(data,), name="figure-request", daemon=True)
            self._sender.start()
        else:
            self._paths = self._plot()(results, Path(out_dir))

    def _send(self, data: bytes) -> None:
        try:
            self._conn.send_bytes(data)
        except OSError as exc:  # the process is gone; `wait` says so
            self._send_error = exc

    def wait(self) -> list[Path]:
        """The files drawn, once they are written; re-raises the drawing process's exception."""
        if not (self._forked and self._asked):
            return self._paths
        if self._sender is not None:
            self._sender.join()
        try:
            if self._send_error is not None:
                raise EOFError
            status, value = self._conn.recv()
        except EOFError:
            self._done = True
            self._process.join(5.0)
            code = self._process.exitcode
            raise RuntimeError(f"the figure process ended without drawing the figures (exit code {code})") from None
        self._asked, self._done = False, True
        if status == "error":
            raise value  # type: ignore[misc]
        self._paths = list(value)  # type: ignore[call-overload]
        return self._paths

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def close(self) -> None:
        """End the process: at once if it has not replied (the command failed or never asked); idempotent."""
        if self._process is None or self._conn.closed:
            return
        self._conn.close()
        if not self._done:
            # the command failed, or left before its figures were done: stop the process instead of waiting
            self._process.terminate()
        self._process.join()
        if self._sender is not None:
            self._sender.join(5.0)  # its write fails at once on the closed pipe


def started_for(argv: Sequence[str]) -> FigureProcess | None:
    """A figure process started now if the command line `argv` (without the program) draws its figures here.

    Read before the command line is parsed, from the command's name and `NO_FIGURES`: a guess that the command
    corrects (it closes a process it does not use, and starts one it needs); None for every other command line.
    """
    args = list(argv)
    if not args or args[0] not in FIGURE_COMMANDS or {NO_FIGURES, "-h", "--help"} & set(args):
        return None
    process = FigureProcess()
    process.start()
    return process
