"""``cranectl sweep SWEEP.toml``: the command-line adapter of `cranectl.sweep`.

`add_sweep` declares the sub-command on the parser of `cranectl.cli`. Bad input (sweep file, a case's problem,
options) raises the errors `cranectl.cli.app` reports as ``cranectl: error: ...`` with exit code 2, before
anything is written; failed cases end the run with exit code 3 after the table is written; Ctrl-C exits with
130 and keeps the journal for the rerun.

Progress goes to stderr, one line per finished case; the summary to stdout.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cranectl.cli.common import FailedRun

# The sweep stage (and the optimisation below it) is imported by the handler: every command builds this parser.
if TYPE_CHECKING:
    from cranectl.sweep.spec import CaseResult, SweepOutcome, SweepSpec

__all__ = ["add_sweep"]

EXIT_INTERRUPTED = 130


def add_sweep(commands: Any) -> None:
    """Declare ``cranectl sweep`` on the sub-parsers `commands` of `cranectl.cli.build_parser`."""
    p = commands.add_parser(
        "sweep",
        help="optimise a grid of variations of a problem; write a table (CSV or Parquet) of the optimal profiles",
        description="Run a design sweep: every case of the sweep file's [grid] (the base problem with [base] and "
        "one value per grid key) is optimised and verified like 'cranectl optimize', on local worker processes or "
        "a Dask cluster, and written as one row of a table (CSV; Parquet if the name ends in .parquet and pyarrow "
        "is installed). Finished cases are kept in <output>.partial.jsonl: an interrupted sweep resumes where it "
        "stopped when run again.",
    )
    p.add_argument("sweep", type=Path, metavar="SWEEP", help="sweep file (TOML)")
    p.add_argument(
        "--out",
        type=Path,
        metavar="FILE",
        help="output table, .csv or .parquet; default: [sweep].output, else <sweep file name>.csv next to it",
    )
    p.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="local worker processes; default: the number of CPUs (at most one per case)",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the cases on the Dask cluster at ADDRESS (tcp://host:8786) instead; needs cranectl[sweep]",
    )
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr (the summary is still printed)")
    p.set_defaults(handler=_run_sweep)


def _fmt_mm(value: float | None) -> str:
    return "n/a" if value is None else f"{1000 * value:.3g} mm"


def _case_line(finished: int, total: int, result: CaseResult) -> str:
    width = len(str(total))
    values = " ".join(f"{key}={value:g}" for key, value in result.values)
    head = f"[{finished:{width}d}/{total}] case {result.number}: {values}:"
    if result.success:
        # status: "ok", or "over bound: ..." for a time-optimal case whose verified sway exceeds its bound
        return (
            f"{head} {result.status}, sway {_fmt_mm(result.residual_sway_m)} "
            f"(NLP {_fmt_mm(result.predicted_residual_sway_m)}), "
            f"{result.iterations} it, {result.wall_s:.1f} s"
        )
    return f"{head} FAILED {result.status}"


def _summary(outcome: SweepOutcome) -> str:
    n, failed = len(outcome.results), len(outcome.failed)
    over = sum(1 for r in outcome.results if r.success and r.status != "ok")
    over_note = f"{over} solved but over the max_sway bound on the full model, " if over else ""
    return (
        f"wrote {outcome.spec.output}: {n} cases, {n - failed - over} ok, {over_note}{failed} failed; "
        f"{len(outcome.computed)} computed, {len(outcome.reused)} reused from the journal ({outcome.wall_s:.1f} s)"
    )


def _run_sweep(args: argparse.Namespace) -> int:
    from cranectl.sweep.runner import run_sweep
    from cranectl.sweep.spec import SweepError, SweepInterrupted, SweepWorkerError, load_sweep

    spec: SweepSpec = load_sweep(args.sweep)
    if args.out is not None:
        spec = spec.with_output(args.out)
    if args.workers is not None and args.workers < 1:
        raise SweepError(f"--workers must be at least 1 (got {args.workers})")
    where = f"the Dask cluster at {args.scheduler}" if args.scheduler else None
    stream = sys.stderr

    def on_start(total: int, reused: int, skipped: int) -> None:
        if args.quiet:
            return
        to_run = total - reused
        runner = where or f"{min(args.workers or os.cpu_count() or 1, to_run)} local worker processes"
        plan = f"{to_run} to run on {runner}" if to_run else "nothing left to run"
        note = f"; {skipped} unreadable or stale journal lines ignored" if skipped else ""
        stream.write(f"sweep {spec.source}: {total} cases, {reused} reused from {spec.journal.name}, {plan}{note}\n")
        stream.flush()

    def on_case(finished: int, total: int, result: CaseResult) -> None:
        if not args.quiet:
            stream.write(_case_line(finished, total, result) + "\n")
            stream.flush()

    try:
        outcome = run_sweep(spec, workers=args.workers, scheduler=args.scheduler, on_start=on_start, on_case=on_case)
    except SweepInterrupted as exc:
        stream.write(
            f"cranectl: error: interrupted after {exc.finished} of {exc.total} cases; {exc.journal} keeps them: "
            "run the same command again to resume\n"
        )
        return EXIT_INTERRUPTED
    except SweepWorkerError as exc:
        raise FailedRun(str(exc)) from exc
    print(_summary(outcome))
    if outcome.failed:
        first = outcome.failed[0]
        raise FailedRun(
            f"{len(outcome.failed)} of {len(outcome.results)} cases failed (first: case {first.number}, "
            f"{first.status}); their rows in {spec.output} have success = false"
        )
    return 0
