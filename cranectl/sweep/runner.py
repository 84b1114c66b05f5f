"""Design sweeps: a grid of variations of one problem, each optimised and verified, gathered in one table.

A sweep file (TOML) names a base problem file, optional ``[base]`` overrides applied to every case and a
``[grid]`` of dotted problem keys, each with a list of values; the cases are the Cartesian product of the grid
in file order (the last key varies fastest). Every case is validated before any optimisation starts, then
optimised with `cranectl.optimize.optimize_slew` on a local process pool or a Dask cluster. A case that cannot
be solved (Ipopt fails, the crane tips over, the slew is impossible within the limits) becomes a row with
``success = false`` and the reason; it never stops the sweep.

Each finished case is appended at once, durably, to a journal next to the output table; a rerun reads it and
skips the cases found there. When all cases are done the table is written atomically and the journal removed.
The sweep file and its cases are read in `cranectl.sweep.spec`, the journal and the table kept by
`cranectl.sweep.store`; this module solves the cases and runs them (re-exporting the public names of both).

Symbols and terms
-----------------
base problem : the problem file named by ``sweep.problem``, with the ``[base]`` overrides applied
grid key : a dotted problem key ``<table>.<key>`` (``load.mass``, kg; ``initial.luffing_angle_deg``, deg;
    ``manoeuvre.duration``, s; ...), or ``jib.sections[<i>].<key>``; units as in the problem file
case : the base problem with one value per grid key; numbered 1..n in grid order
case id : the first 16 hex digits of the SHA-256 of the problem file's bytes, the ``[base]`` overrides, the
    ``model`` choice and the case's grid values: a rerun reuses a journal line only if all of them are equal
journal : ``<output>.partial.jsonl``, one JSON object per finished case (its table row), fsync'ed per line
residual_sway_m : verified residual sway, the max horizontal load-tip distance after T on the full model, m
predicted_residual_sway_m : the NLP's own prediction A_pred of it from its state at T, m
"""

from __future__ import annotations

import ctypes
import json
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, CancelledError, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import replace
from typing import Any

from cranectl.drives.profiles import InfeasibleProfileError
from cranectl.model.statics import StaticsError
from cranectl.optimization.optimizer import OptimizationError, optimize_slew
from cranectl.problem.schema import Problem
from cranectl.sweep.spec import (
    METRIC_COLUMNS,
    TABLE_SUFFIXES,
    CaseResult,
    CaseSettings,
    GridAxis,
    PreparedSweep,
    SweepCase,
    SweepError,
    SweepInterrupted,
    SweepOutcome,
    SweepSpec,
    SweepWorkerError,
    journal_path,
    load_sweep,
    prepare_cases,
)
from cranectl.sweep.store import Journal, import_pyarrow, read_journal, read_table_csv, table_columns, write_table

__all__ = [
    "TABLE_SUFFIXES",
    "CaseResult",
    "CaseSettings",
    "GridAxis",
    "PreparedSweep",
    "SweepCase",
    "SweepError",
    "SweepInterrupted",
    "SweepOutcome",
    "SweepSpec",
    "SweepWorkerError",
    "connect_dask",
    "journal_path",
    "load_sweep",
    "prepare_cases",
    "read_journal",
    "read_table_csv",
    "run_calls",
    "run_sweep",
    "solve_case",
    "table_columns",
    "write_table",
]

# --------------------------------------------------------------------------------------------
# One case (runs in a worker process)
# --------------------------------------------------------------------------------------------


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def solve_case(case: SweepCase, problem: Problem, settings: CaseSettings) -> CaseResult:
    """Optimise and verify one case: `optimize_slew` on its problem, as a table row.

    Runs in a worker process, whose NLP (`cranectl.optimization.slew_optimizer`, kept with the model) serves
    every later case of the same structure. Every Exception becomes a failed row; only an interrupt propagates.

    Parameters
    ----------
    case : SweepCase
    problem : Problem
        The case's validated problem.
    settings : CaseSettings
        NLP model (None: the problem's ``optimization.model``), objective and sway bound.

    Returns
    -------
    CaseResult
    """
    t0 = time.perf_counter()

    def failed(status: str) -> CaseResult:
        return CaseResult(
            case.case_id, case.number, case.values, False, _one_line(status), wall_s=time.perf_counter() - t0
        )

    try:
        result = optimize_slew(
            problem, model_choice=settings.model, objective=settings.objective, max_sway=settings.max_sway
        )
    except StaticsError as exc:  # the crane tips over or has no equilibrium
        return failed(f"statics: {exc}")
    except InfeasibleProfileError as exc:  # beyond the bang-bang bound of the limits
        return failed(f"infeasible: {exc}")
    except OptimizationError as exc:
        return failed(f"optimization: {exc}")
    except Exception as exc:  # one odd case must not cost the rest of a long sweep; its row says what
        return failed(f"error: {type(exc).__name__}: {exc}")
    nlp = result.nlp
    common = {
        "nlp_model": result.nlp_model,
        "iterations": nlp.iterations,
        "duration_s": nlp.duration,
        "solve_s": nlp.solve_s,
        "build_s": result.build_s,
    }
    if not (result.success and result.metrics is not None):
        return replace(failed(result.status), **common)
    spline = nlp.drive.as_dict()
    metrics = result.metrics.to_dict()
    return CaseResult(
        case.case_id,
        case.number,
        case.values,
        True,
        bound_status(settings, metrics["residual_sway_m"]),
        objective_J=nlp.objective,
        predicted_residual_energy_J=nlp.residual_energy,
        predicted_residual_sway_m=nlp.predicted_sway_m,
        **{name: metrics[name] for name in METRIC_COLUMNS},
        spline=json.dumps(spline, allow_nan=False),
        wall_s=time.perf_counter() - t0,
        **common,
    )


def bound_status(settings: CaseSettings, verified_sway: float) -> str:
    """``"ok"``, or ``"over bound: ..."`` when a time-optimal case's verified sway (m) exceeds its bound.

    The NLP holds the bound on its own model; with ``model = "reduced"`` the full model's verification can exceed
    it (measured: 0.148 m against 0.05 m), and such a row must not read as a plain success.
    """
    if settings.max_sway is None or verified_sway <= settings.max_sway:
        return "ok"
    return (
        f"over bound: verified residual sway {1000 * verified_sway:.3g} mm > max_sway {1000 * settings.max_sway:.3g} mm"
    )


# --------------------------------------------------------------------------------------------
# Running
# --------------------------------------------------------------------------------------------

OnStart = Callable[[int, int, int], None]
OnCase = Callable[[int, int, CaseResult], None]


# How often a worker checks that its parent is still alive, s.
_PARENT_POLL_S = 0.5
# prctl(2) option: the signal the kernel sends a process when the thread that started it dies.
_PR_SET_PDEATHSIG = 1


def _worker_init(parent_pid: int) -> None:
    """Set up a worker process of `_run_local`; `parent_pid` is the sweep's own process."""
    # Ctrl-C reaches the whole process group; the parent alone handles it (and stops the workers), so that a
    # case is not torn in the middle with a traceback from every worker.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _end_with_parent(parent_pid)


def _end_with_parent(parent_pid: int) -> None:
    """End this worker when the sweep's process dies, however it dies (a SIGKILL leaves it no time to stop us).

    On Linux the kernel kills the worker at once (prctl PR_SET_PDEATHSIG), even in the middle of a solve that
    holds the GIL; everywhere a daemon thread also polls the parent's pid and exits when it changed (an orphan is
    re-parented), which also covers a parent that died before this worker got here. (The kernel's "parent" is the
    thread that started the worker: the pool starts its workers from the thread that submits the cases, which
    waits in `_run_local` until the pool is shut down.)
    """
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):  # no libc with prctl: the watchdog below does it
            pass

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(_PARENT_POLL_S)
        os._exit(1)  # no cleanup: the parent that would collect this worker's result is gone

    if os.getppid() != parent_pid:
        os._exit(1)
    threading.Thread(target=watch, name="cranectl-parent-watchdog", daemon=True).start()


def _stop_pool(executor: ProcessPoolExecutor) -> None:
    """Stop a pool now: cancel queued cases and end the running ones (they would run to their end)."""
    terminate = getattr(executor, "terminate_workers", None)  # Python >= 3.14
    if terminate is not None:
        terminate()
        return
    # before 3.14 the pool offers no way to stop a running task; its process table is the only handle
    processes = list(getattr(executor, "_processes", {}).values())
    executor.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.terminate()
    for process in processes:
        process.join(timeout=10)


def _run_local(
    function: Callable[..., Any],
    calls: Sequence[tuple],
    workers: int,
    on_result: Callable[[Any], None],
) -> None:
    # spawn: each worker is a fresh interpreter; CasADi (and its compiled functions) are not fork-safe once used
    context = multiprocessing.get_context("spawn")
    executor = ProcessPoolExecutor(
        max_workers=workers, mp_context=context, initializer=_worker_init, initargs=(os.getpid(),)
    )
    try:
        pending: set[Future[Any]] = {executor.submit(function, *call) for call in calls}
        while pending:
            # wait() with a timeout, not as_completed(): it returns to Python regularly, so Ctrl-C is seen at once
            done, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            for future in done:
                on_result(future.result())
    except BaseException:
        _stop_pool(executor)
        raise
    executor.shutdown(wait=True)


def _dask_client(address: str) -> Any:
    """A client of the Dask scheduler at `address`, connected before anything is written."""
    try:
        from distributed import Client
    except ImportError:
        raise SweepError("--scheduler needs Dask's distributed scheduler: pip install 'cranectl[sweep]'") from None
    try:
        return Client(address, set_as_default=False, timeout="20s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise SweepError(f"cannot reach the Dask scheduler at {address}: {_one_line(str(exc))}") from None


def _run_dask(
    client: Any,
    function: Callable[..., Any],
    calls: Sequence[tuple],
    on_result: Callable[[Any], None],
) -> None:
    from distributed import as_completed

    # pure=False: two cases are never merged by Dask's key hashing; each worker's NLP cache still serves them
    futures = [client.submit(function, *call, pure=False) for call in calls]
    try:
        for future in as_completed(futures, loop=client.loop):  # loop: this client is not the default
            try:
                result = future.result()
            except Exception as exc:  # the functions run here return their own errors: this one is the cluster's
                raise SweepWorkerError(
                    f"the Dask cluster lost a case ({type(exc).__name__}: {_one_line(str(exc))})"
                ) from exc
            on_result(result)
    except BaseException:
        client.cancel(futures)
        raise


def run_calls(
    function: Callable[..., Any],
    calls: Sequence[tuple],
    on_result: Callable[[Any], None],
    *,
    workers: int | None = None,
    client: Any = None,
) -> None:
    """Run ``function(*call)`` for every call on the sweep's executors, `on_result` of each result as it ends.

    On the Dask `client` (`connect_dask`) if given, else on local worker processes (spawned, at most `workers`,
    default the CPU count), which end with this process and are stopped on an interrupt. `function` must be
    importable by the workers (a module-level function) and return its own errors: an exception it raises ends
    the run (`SweepWorkerError` on Dask). Results arrive in the order the calls end, not the order given.
    """
    if not calls:
        return
    if client is not None:
        _run_dask(client, function, calls, on_result)
    else:
        _run_local(function, calls, min(workers or os.cpu_count() or 1, len(calls)), on_result)


def connect_dask(address: str) -> Any:
    """A client of the Dask scheduler at `address` (``tcp://host:8786``); `SweepError` if it cannot be reached."""
    return _dask_client(address)


def _run_jobs(
    spec: SweepSpec,
    jobs: Sequence[tuple[SweepCase, Problem]],
    workers: int | None,
    client: Any,
    on_result: Callable[[CaseResult], None],
    finished: Callable[[], int],
    total: int,
) -> None:
    """Run the cases on the Dask `client`, else on local worker processes; an interrupt or a lost worker becomes
    the sweep's own error, which names the journal that keeps the `finished()` cases."""
    if not jobs:
        return
    try:
        calls = [(case, problem, spec.settings) for case, problem in jobs]
        run_calls(solve_case, calls, on_result, workers=workers, client=client)
    except KeyboardInterrupt:
        raise SweepInterrupted(spec.journal, finished(), total) from None
    except (BrokenProcessPool, CancelledError) as exc:
        raise SweepWorkerError(
            f"a worker stopped before its case ended ({_one_line(str(exc)) or type(exc).__name__}); "
            f"{spec.journal} keeps the {finished()} finished cases, run the sweep again to resume"
        ) from exc


def run_sweep(
    spec: SweepSpec,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    on_start: OnStart | None = None,
    on_case: OnCase | None = None,
) -> SweepOutcome:
    """Run every case not yet in the journal, then write the table and remove the journal.

    Parameters
    ----------
    spec : SweepSpec
    workers : int, optional
        Local worker processes (default ``os.cpu_count()``, at most one per case to run); ignored with
        `scheduler`.
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://host:8786``): the cases run on its workers instead.
    on_start : callable(total, reused, skipped_lines), optional
        Called once the journal was read, before the first case runs.
    on_case : callable(finished, total, result), optional
        Called after each case of this run is in the journal; `finished` counts the reused cases too.

    Returns
    -------
    SweepOutcome

    Raises
    ------
    ProblemError
        For a bad sweep or case (before anything is written).
    SweepError
        For a bad option, a .parquet table without pyarrow, Dask missing or unreachable.
    SweepInterrupted
        On Ctrl-C (or an interrupt raised by a callback): the journal keeps the finished cases.
    """
    t0 = time.perf_counter()
    if workers is not None and not workers >= 1:
        raise SweepError(f"--workers must be at least 1 (got {workers})")
    prepared = prepare_cases(spec)
    if spec.output.suffix.lower() == ".parquet":
        import_pyarrow()  # before hours of computing, not after
    if spec.output.is_dir():
        raise SweepError(f"{spec.output} is a directory; the output is a table file (.csv or .parquet)")
    client = _dask_client(scheduler) if scheduler is not None else None
    journal = Journal(spec.journal)
    try:
        spec.output.parent.mkdir(parents=True, exist_ok=True)
        found, bad_lines = journal.open()
        # the journal's number is the case's place in the grid of its run; an extended grid may have moved it
        done = {c.case_id: replace(found[c.case_id], number=c.number) for c in prepared.cases if c.case_id in found}
        skipped = bad_lines + len(found) - len(done)
        reused = tuple(case.case_id for case in prepared.cases if case.case_id in done)
        total = len(prepared.cases)
        jobs = [(c, p) for c, p in zip(prepared.cases, prepared.problems, strict=True) if c.case_id not in done]
        computed: list[str] = []
        if on_start is not None:
            on_start(total, len(reused), skipped)

        def on_result(result: CaseResult) -> None:
            journal.append(result)
            done[result.case_id] = result
            computed.append(result.case_id)
            if on_case is not None:
                on_case(len(done), total, result)

        _run_jobs(spec, jobs, workers, client, on_result, finished=lambda: len(done), total=total)
        results = tuple(done[case.case_id] for case in prepared.cases)
        write_table(spec.output, spec, results)
        journal.remove()
    finally:
        journal.close()
        if client is not None:
            client.close()
    return SweepOutcome(spec, results, reused, tuple(computed), skipped, time.perf_counter() - t0)
