"""Design sweeps: a grid of variations of one problem, each optimised and verified, gathered in one table.

A sweep file (TOML) names a base problem file, optional ``[base]`` overrides applied to every case and a
``[grid]`` of dotted problem keys, each with a list of values; the cases are the Cartesian product of the grid
in file order (the last key varies fastest). Every case is validated before any optimisation starts, then
optimised with `cranectl.optimize.optimize_slew` on a local process pool or a Dask cluster. A case that cannot
be solved (Ipopt fails, the crane tips over, the slew is impossible within the limits) becomes a row with
``success = false`` and the reason; it never stops the sweep.

Each finished case is appended at once, durably, to a journal next to the output table; a rerun reads it and
skips the cases found there. When all cases are done the table is written atomically and the journal removed.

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

import csv
import hashlib
import io
import itertools
import json
import math
import multiprocessing
import numbers
import os
import re
import signal
import threading
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, CancelledError, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, BinaryIO

from cranectl.drives import InfeasibleProfileError
from cranectl.optimize import OBJECTIVES, OptimizationError, optimize_slew
from cranectl.problem import Problem, ProblemError, load_problem, read_toml, with_values
from cranectl.problem_schema import OPTIMIZATION_MODELS
from cranectl.results import atomic_write_bytes, atomic_write_text
from cranectl.statics import StaticsError

try:
    import fcntl
except ImportError:  # Windows: no advisory lock on the journal
    fcntl = None  # type: ignore[assignment]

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
    "journal_path",
    "load_sweep",
    "prepare_cases",
    "read_journal",
    "read_table_csv",
    "run_sweep",
    "solve_case",
    "table_columns",
    "write_table",
]

# A number or string of a [base] override (vectors are lists of numbers).
Value = Any
# Tag hashed into every case id: a change of what a case computes must change it.
_ID_FORMAT = "cranectl-sweep-1"
TABLE_SUFFIXES = (".csv", ".parquet")
# A typo such as a 1000-value list times four more keys must be an error, not a week of computing.
_MAX_CASES = 100_000
_TABLES = {"sweep": ("problem", "output", "model", "objective", "max_sway"), "grid": (), "base": ()}
_KEY_PART = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_SECTION = re.compile(r"sections\[(\d+)\]")
# Columns after the grid values, in table order; the metrics columns are those of `Metrics.to_dict`.
_METRIC_COLUMNS = (
    "residual_sway_m",
    "residual_tip_m",
    "eta_max",
    "eta_min",
    "eta_s_max",
    "eta_s_min",
    "sway_period_s",
)
_RESULT_COLUMNS = (
    "success",
    "status",
    "nlp_model",
    "iterations",
    "duration_s",
    "objective_J",
    "predicted_residual_energy_J",
    "predicted_residual_sway_m",
    *_METRIC_COLUMNS,
    "solve_s",
    "build_s",
    "wall_s",
    "spline",
)


class SweepError(ValueError):
    """A sweep that cannot run as asked (bad option, unusable output, Dask missing or unreachable)."""


class SweepWorkerError(RuntimeError):
    """A worker died or the cluster lost a case (not a failed case: those are rows); the journal is kept."""


class SweepInterrupted(KeyboardInterrupt):
    """The sweep was interrupted (Ctrl-C); the journal keeps the cases finished so far.

    Attributes
    ----------
    journal : Path
        The journal file, kept for the rerun.
    finished : int
        Cases in the journal (reused and computed in this run).
    total : int
        Cases of the sweep.
    """

    def __init__(self, journal: Path, finished: int, total: int) -> None:
        self.journal = journal
        self.finished = finished
        self.total = total
        super().__init__(f"interrupted after {finished} of {total} cases; {journal} keeps them")


# --------------------------------------------------------------------------------------------
# Data
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class GridAxis:
    """One key of the grid.

    Attributes
    ----------
    key : str
        Dotted problem key, e.g. ``"load.mass"``.
    values : tuple of int or float
        Its values in file order, in the key's unit (as in the problem file); all int, or all float.
    """

    key: str
    values: tuple[int | float, ...]


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep file.

    Attributes
    ----------
    source : Path
        The sweep file.
    problem_file : Path
        The base problem file (absolute).
    output : Path
        The table to write (``.csv`` or ``.parquet``).
    model : str or None
        ``"full"`` or ``"reduced"``: the model inside the NLP, overriding ``optimization.model``; None keeps it.
    objective : str
        ``"energy"`` (least residual energy in each case's T) or ``"time"`` (the shortest T with a residual
        sway of at most `max_sway`).
    max_sway : float or None
        Residual-sway bound of the time objective, m.
    base : tuple of (str, value)
        Dotted overrides applied to every case, in file order.
    grid : tuple of GridAxis
        The grid keys in file order.
    """

    source: Path
    problem_file: Path
    output: Path
    model: str | None
    base: tuple[tuple[str, Value], ...]
    grid: tuple[GridAxis, ...]
    objective: str = "energy"
    max_sway: float | None = None

    @property
    def settings(self) -> CaseSettings:
        """What every case's optimisation uses besides its problem."""
        return CaseSettings(self.model, self.objective, self.max_sway)

    @property
    def n_cases(self) -> int:
        """Number of cases, the product of the grid's list lengths."""
        return math.prod(len(axis.values) for axis in self.grid)

    @property
    def journal(self) -> Path:
        """The journal next to the output table."""
        return journal_path(self.output)

    def with_output(self, output: Path) -> SweepSpec:
        """The same sweep writing to `output` (the ``--out`` option).

        Raises
        ------
        SweepError
            If `output` does not end in ``.csv`` or ``.parquet``.
        """
        if output.suffix.lower() not in TABLE_SUFFIXES:
            raise SweepError(f"--out {output}: the output table must end in .csv or .parquet")
        return replace(self, output=output)


@dataclass(frozen=True)
class CaseSettings:
    """The optimisation settings shared by all cases: NLP model, objective, residual-sway bound (m)."""

    model: str | None = None
    objective: str = "energy"
    max_sway: float | None = None


@dataclass(frozen=True)
class SweepCase:
    """One point of the grid.

    Attributes
    ----------
    number : int
        1-based position in grid order (the table's row order).
    values : tuple of (str, int or float)
        One value per grid key, in grid order and in the key's unit.
    case_id : str
        Hash identifying the case across runs (see the module docstring).
    """

    number: int
    values: tuple[tuple[str, int | float], ...]
    case_id: str

    def label(self) -> str:
        """``load.mass=1000 initial.luffing_angle_deg=45 ...`` for messages."""
        return " ".join(f"{key}={value:g}" for key, value in self.values)


@dataclass(frozen=True)
class CaseResult:
    """The outcome of one case: a table row.

    A failed case keeps only its diagnostics (iterations, times); its profile and metrics are None, because a
    profile counts as a result only when Ipopt converged and the verification ran.

    Attributes
    ----------
    case_id : str
    number : int
        1-based position in grid order.
    values : tuple of (str, int or float)
        The grid values, in the keys' units.
    success : bool
        Ipopt converged, the limits hold on 1 ms and the full-model verification ran to t_end.
    status : str
        ``"ok"``, or why not: ``"ipopt: <status>"``, ``"limits: ..."``, ``"verification: ..."``,
        ``"statics: ..."`` (no stable static state), ``"infeasible: ..."`` (impossible within the limits),
        ``"optimization: ..."``, ``"error: <type>: ..."`` (an unexpected exception).
    nlp_model : str or None
        ``"full"`` or ``"reduced"``, the model inside the NLP.
    iterations : int or None
        Ipopt iterations.
    duration_s : float or None
        Slewing time T of the profile, s: the case's own, or the shortest one found (``objective = "time"``).
    objective_J, predicted_residual_energy_J : float or None
        Objective and residual oscillation energy E_res at the optimum, J.
    predicted_residual_sway_m : float or None
        The NLP's predicted residual sway A_pred, m.
    residual_sway_m, residual_tip_m : float or None
        Verified residual sway and tip excursion after T (full model, CVODES), m.
    eta_max, eta_min, eta_s_max, eta_s_min : float or None
        Extremes of the rope and cylinder force coefficients, -.
    sway_period_s : float or None
        Dominant sway period after T, s (None with fewer than 2 cycles).
    solve_s : float or None
        Ipopt wall time, s.
    build_s : float or None
        NLP build time, s (0 when the worker's cached build was used).
    wall_s : float
        Wall time of the whole case in its worker, s.
    spline : str or None
        The optimal phi_w(t) as JSON: ``{"degree": int, "knots": [s], "coefficients": [rad]}``.
    """

    case_id: str
    number: int
    values: tuple[tuple[str, int | float], ...]
    success: bool
    status: str
    nlp_model: str | None = None
    iterations: int | None = None
    duration_s: float | None = None
    objective_J: float | None = None
    predicted_residual_energy_J: float | None = None
    predicted_residual_sway_m: float | None = None
    residual_sway_m: float | None = None
    residual_tip_m: float | None = None
    eta_max: float | None = None
    eta_min: float | None = None
    eta_s_max: float | None = None
    eta_s_min: float | None = None
    sway_period_s: float | None = None
    solve_s: float | None = None
    build_s: float | None = None
    wall_s: float = 0.0
    spline: str | None = None

    def row(self) -> dict[str, Value]:
        """The table row: ``case``, ``case_id``, the grid keys, then `_RESULT_COLUMNS`."""
        out: dict[str, Value] = {"case": self.number, "case_id": self.case_id}
        out.update(self.values)
        out.update({name: getattr(self, name) for name in _RESULT_COLUMNS})
        return out

    def to_record(self) -> dict[str, Value]:
        """The journal record (JSON-ready; the grid values as ``[key, value]`` pairs to keep their order)."""
        record: dict[str, Value] = {name: getattr(self, name) for name in _RESULT_COLUMNS}
        record.update(case_id=self.case_id, number=self.number, values=[list(pair) for pair in self.values])
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in record.items()}

    @classmethod
    def from_record(cls, record: Mapping[str, Value]) -> CaseResult:
        """Inverse of `to_record`.

        Raises
        ------
        ValueError
            If the record lacks a field or has a field of the wrong type.
        """
        if not isinstance(record, Mapping):
            raise ValueError("not a JSON object")
        fields: dict[str, Value] = {}
        for name in _RESULT_COLUMNS:
            if name not in record:
                raise ValueError(f"no field {name!r}")
            fields[name] = record[name]
        values = tuple((str(k), v) for k, v in record["values"])
        if not all(isinstance(v, numbers.Real) and not isinstance(v, bool) for _, v in values):
            raise ValueError("grid values must be numbers")
        if not isinstance(fields["success"], bool) or not isinstance(fields["status"], str):
            raise ValueError("bad success or status")
        for name in ("iterations", "duration_s", "objective_J", *_METRIC_COLUMNS, "solve_s", "build_s", "wall_s"):
            value = fields[name]
            if value is not None and (isinstance(value, bool) or not isinstance(value, numbers.Real)):
                raise ValueError(f"{name} must be a number or null")
        wall = fields.pop("wall_s")
        return cls(
            case_id=str(record["case_id"]),
            number=int(record["number"]),
            values=values,
            wall_s=float(wall) if wall is not None else 0.0,
            **fields,
        )


@dataclass(frozen=True)
class SweepOutcome:
    """What `run_sweep` did.

    Attributes
    ----------
    spec : SweepSpec
    results : tuple of CaseResult
        One per case, in grid order (the table's rows).
    reused : tuple of str
        Case ids taken from the journal of an earlier run.
    computed : tuple of str
        Case ids computed in this run, in the order they finished.
    skipped_lines : int
        Journal lines that could not be read (a line cut short by a kill) or belonged to another sweep.
    wall_s : float
        Wall time of the run, s.
    """

    spec: SweepSpec
    results: tuple[CaseResult, ...]
    reused: tuple[str, ...]
    computed: tuple[str, ...]
    skipped_lines: int
    wall_s: float

    @property
    def failed(self) -> tuple[CaseResult, ...]:
        """The cases with ``success = false``."""
        return tuple(r for r in self.results if not r.success)


@dataclass(frozen=True)
class PreparedSweep:
    """The validated cases of a sweep, each with its problem (`prepare_cases`).

    Attributes
    ----------
    spec : SweepSpec
    cases : tuple of SweepCase
        In grid order.
    problems : tuple of Problem
        The validated problem of each case, in the same order.
    """

    spec: SweepSpec
    cases: tuple[SweepCase, ...]
    problems: tuple[Problem, ...] = field(repr=False)


# --------------------------------------------------------------------------------------------
# Sweep file
# --------------------------------------------------------------------------------------------


def journal_path(output: Path) -> Path:
    """The journal of an output table: ``<output>.partial.jsonl`` in the same folder."""
    return output.with_name(f"{output.name}.partial.jsonl")


def _describe(value: object) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, str):
        return f"string {value!r}"
    if isinstance(value, Mapping):
        return "a table"
    if isinstance(value, list):
        return f"an array of {len(value)} items"
    return f"{type(value).__name__} {value!r}"


def _flatten(table: Mapping[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    # `"load.mass" = [...]` and `load.mass = [...]` (a nested TOML table) mean the same key.
    items: list[tuple[str, Any]] = []
    for key, value in table.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, Mapping):
            items += _flatten(value, f"{dotted}.")
        else:
            items.append((dotted, value))
    return items


def _dunder(key: str, source: str, where: str) -> str:
    """``load.mass`` -> ``load__mass``; ``jib.sections[1].I_y`` -> ``jib__sections__1__I_y`` (with_values)."""
    text = _SECTION.sub(r"sections.\1", key)
    parts = text.split(".")
    ok = len(parts) == 2 or (len(parts) == 4 and parts[1] == "sections" and parts[2].isdigit())
    ok = ok and all(p.isdigit() or (_KEY_PART.fullmatch(p) and "__" not in p) for p in parts)
    if not ok:
        raise ProblemError(
            source,
            where,
            'must be a dotted problem key <table>.<key> (e.g. "load.mass") or jib.sections[<i>].<key>',
        )
    return "__".join(parts)


def _angle_stem(key: str) -> str:
    # initial.luffing_angle_deg and initial.luffing_angle_rad set the same value
    for suffix in ("_deg", "_rad"):
        if key.endswith(suffix):
            return key[: -len(suffix)]
    return key


def _check_suffix(output: Path, source: str, where: str) -> None:
    if output.suffix.lower() not in TABLE_SUFFIXES:
        raise ProblemError(
            source,
            where,
            f"the output table must end in .csv or .parquet (got {output.name!r})",
        )


def _number_value(value: object) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def load_sweep(path: str | os.PathLike[str]) -> SweepSpec:
    """Read and validate a sweep file (the problem's own values are checked by `prepare_cases`).

    Parameters
    ----------
    path : path-like
        The sweep file (TOML). ``sweep.problem`` and ``sweep.output`` are relative to its folder.

    Returns
    -------
    SweepSpec

    Raises
    ------
    ProblemError
        Naming the sweep file and the key: unreadable file, unknown table or key, a missing problem file, a grid
        list that is empty, holds a non-number or a repeated value, a key given twice.
    """
    given = Path(path)
    source = str(given)
    data = read_toml(given)
    for name in data:
        if name not in _TABLES:
            raise ProblemError(source, name, f"unknown table; check the spelling (allowed: {', '.join(_TABLES)})")
    for name in ("sweep", "grid"):
        if name not in data:
            raise ProblemError(source, name, f"required table is missing; add [{name}]")
    for name in _TABLES:
        if name in data and not isinstance(data[name], Mapping):
            raise ProblemError(source, name, f"must be a table [{name}] (got {_describe(data[name])})")
    folder = given.resolve().parent

    sweep = data["sweep"]
    for key in sweep:
        if key not in _TABLES["sweep"]:
            raise ProblemError(
                source,
                f"sweep.{key}",
                f"unknown key; check the spelling (allowed in [sweep]: {', '.join(_TABLES['sweep'])})",
            )

    def text(key: str, required: bool) -> str | None:
        if key not in sweep:
            if required:
                raise ProblemError(source, f"sweep.{key}", f'required key is missing; add `{key} = "..."`')
            return None
        value = sweep[key]
        if not isinstance(value, str) or not value.strip():
            raise ProblemError(source, f"sweep.{key}", f"must be a non-empty string (got {_describe(value)})")
        return value

    problem_text = text("problem", required=True)
    problem_file = folder / str(problem_text)
    if not problem_file.is_file():
        raise ProblemError(
            source,
            "sweep.problem",
            f"no such problem file {problem_file}; the path is relative to the sweep file's folder",
        )
    output_text = text("output", required=False)
    output = folder / output_text if output_text is not None else folder / f"{given.stem}.csv"
    _check_suffix(output, source, "sweep.output")
    model = text("model", required=False)
    if model is not None and model not in OPTIMIZATION_MODELS:
        raise ProblemError(source, "sweep.model", f"must be one of {', '.join(OPTIMIZATION_MODELS)} (got {model!r})")
    objective = text("objective", required=False) or "energy"
    if objective not in OBJECTIVES:
        raise ProblemError(source, "sweep.objective", f"must be one of {', '.join(OBJECTIVES)} (got {objective!r})")
    max_sway = sweep.get("max_sway")
    if objective == "time":
        if max_sway is None:
            raise ProblemError(source, "sweep.max_sway", 'is needed with objective = "time" (the sway bound, m)')
        if not _number_value(max_sway) or not (math.isfinite(float(max_sway)) and float(max_sway) > 0):
            raise ProblemError(source, "sweep.max_sway", f"must be a positive length in m (got {_describe(max_sway)})")
        max_sway = float(max_sway)
    elif max_sway is not None:
        raise ProblemError(source, "sweep.max_sway", 'applies to objective = "time" only; remove it')

    grid_items = _flatten(data["grid"])
    if not grid_items:
        raise ProblemError(source, "grid", 'is empty; add at least one key, e.g. "load.mass" = [1000.0, 2000.0]')
    axes: list[GridAxis] = []
    for key, values in grid_items:
        where = f'grid."{key}"'
        _dunder(key, source, where)
        if not isinstance(values, list):
            raise ProblemError(source, where, f"must be a list of numbers (got {_describe(values)})")
        if not values:
            raise ProblemError(source, where, "is an empty list; give at least one value")
        for i, value in enumerate(values):
            if not _number_value(value) or not math.isfinite(float(value)):
                raise ProblemError(source, where, f"item {i + 1} must be a finite number (got {_describe(value)})")
        if not all(isinstance(v, int) for v in values):
            values = [float(v) for v in values]  # one type per column; 2000 and 2000.0 are the same mass
        if len(set(values)) != len(values):
            repeated = next(v for v in values if values.count(v) > 1)
            raise ProblemError(source, where, f"value {repeated:g} is given twice; each case must be distinct")
        axes.append(GridAxis(key, tuple(values)))

    base_items = _flatten(data.get("base", {}))
    for key, _ in base_items:
        _dunder(key, source, f'base."{key}"')
    seen: dict[str, str] = {}
    for where, key in [(f'base."{k}"', k) for k, _ in base_items] + [(f'grid."{a.key}"', a.key) for a in axes]:
        stem = _angle_stem(key)
        if stem in seen:
            raise ProblemError(source, where, f"sets the same value as {seen[stem]}; give each key once")
        seen[stem] = where
    n_cases = math.prod(len(a.values) for a in axes)
    if n_cases > _MAX_CASES:
        raise ProblemError(source, "grid", f"gives {n_cases} cases, more than {_MAX_CASES}; split the sweep")
    return SweepSpec(
        source=given,
        problem_file=problem_file,
        output=output,
        model=model,
        base=tuple(base_items),
        grid=tuple(axes),
        objective=objective,
        max_sway=max_sway,
    )


def _case_id(problem_digest: str, spec: SweepSpec, values: Sequence[tuple[str, int | float]]) -> str:
    def norm(value: Value) -> Value:
        # 45 and 45.0 are the same case
        return float(value) if _number_value(value) else value

    key = {
        "format": _ID_FORMAT,
        "problem_sha256": problem_digest,
        "base": [[k, norm(v) if not isinstance(v, list) else [norm(x) for x in v]] for k, v in spec.base],
        "model": spec.model,
        # the energy objective keeps the ids of sweeps written before the time objective existed
        **({"objective": spec.objective, "max_sway": spec.max_sway} if spec.objective != "energy" else {}),
        "values": [[k, norm(v)] for k, v in values],
    }
    text = json.dumps(key, sort_keys=True, allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def _apply(problem: Problem, items: Iterable[tuple[str, Value]], source: str, where: str, what: str) -> Problem:
    """`with_values` with dotted keys; its error restated against the sweep file."""
    changes = {_dunder(key, source, where): value for key, value in items}
    try:
        return with_values(problem, **changes)
    except ProblemError as exc:
        name = Path(exc.source).name if exc.source else "the problem"
        raise ProblemError(source, where, f"{what}: {exc.reason} ({name}: {exc.key})") from None


def prepare_cases(spec: SweepSpec) -> PreparedSweep:
    """Load the base problem and build and validate the problem of every case, before any optimisation.

    Each ``[base]`` key is checked alone, then each grid value alone on the base problem (so that a bad value is
    named with its own key), then every combination.

    Raises
    ------
    ProblemError
        Naming the sweep file, the ``[base]`` or grid key and the value at fault (or the whole case when only a
        combination fails, e.g. a jib tip below the load).
    """
    source = str(spec.source)
    problem = load_problem(spec.problem_file)
    digest = hashlib.sha256(spec.problem_file.read_bytes()).hexdigest()
    for key, value in spec.base:
        _apply(problem, [(key, value)], source, f'base."{key}"', f"value {value!r}")
    base = _apply(problem, spec.base, source, "base", "the [base] overrides together") if spec.base else problem
    for axis in spec.grid:
        for value in axis.values:
            _apply(base, [(axis.key, value)], source, f'grid."{axis.key}"', f"value {value:g}")
    cases: list[SweepCase] = []
    problems: list[Problem] = []
    keys = [axis.key for axis in spec.grid]
    for number, combo in enumerate(itertools.product(*(axis.values for axis in spec.grid)), start=1):
        values = tuple(zip(keys, combo, strict=True))
        case = SweepCase(number, values, _case_id(digest, spec, values))
        problems.append(_apply(base, values, source, "grid", f"case {number} ({case.label()})"))
        cases.append(case)
    return PreparedSweep(spec, tuple(cases), tuple(problems))


# --------------------------------------------------------------------------------------------
# One case (runs in a worker process)
# --------------------------------------------------------------------------------------------

# One case at a time per process: the cached NLP (one Ipopt instance per structure) must not be entered by two
# threads at once, e.g. on a Dask worker with several threads.
_SOLVE_LOCK = threading.Lock()


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def solve_case(case: SweepCase, problem: Problem, settings: CaseSettings) -> CaseResult:
    """Optimise and verify one case: `optimize_slew` on its problem, as a table row.

    Runs in a worker process, whose NLP cache (`cranectl.optimize.slew_optimizer`) serves every later case of
    the same structure. Every Exception becomes a failed row; only an interrupt propagates.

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
    with _SOLVE_LOCK:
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
            "ok",
            objective_J=nlp.objective,
            predicted_residual_energy_J=nlp.residual_energy,
            predicted_residual_sway_m=nlp.predicted_sway_m,
            **{name: metrics[name] for name in _METRIC_COLUMNS},
            spline=json.dumps(spline, allow_nan=False),
            wall_s=time.perf_counter() - t0,
            **common,
        )


# --------------------------------------------------------------------------------------------
# Journal
# --------------------------------------------------------------------------------------------


def read_journal(path: Path) -> tuple[dict[str, CaseResult], int]:
    """The finished cases in a journal, by case id, and the number of lines that could not be read.

    A line cut short (the process was killed while writing it) or otherwise unreadable is skipped, not an error.

    Parameters
    ----------
    path : Path
        The journal; a missing file holds no cases.
    """
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        return {}, 0
    return _parse_journal(data)


def _parse_journal(data: bytes) -> tuple[dict[str, CaseResult], int]:
    results: dict[str, CaseResult] = {}
    bad = 0
    for line in data.split(b"\n"):
        if not line.strip():
            continue
        try:
            result = CaseResult.from_record(json.loads(line.decode("utf-8")))
        except (ValueError, TypeError, KeyError, UnicodeDecodeError):
            bad += 1
            continue
        results[result.case_id] = result
    return results, bad


class _Journal:
    """The open journal of a running sweep: locked against a second sweep, appended to line by line."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._file: BinaryIO | None = None

    def open(self) -> tuple[dict[str, CaseResult], int]:
        """Open (create) and lock the journal; its finished cases and unreadable lines (see `read_journal`)."""
        created = not self.path.exists()
        f = self.path.open("a+b")
        try:
            if fcntl is not None:
                try:
                    fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    raise SweepError(
                        f"{self.path}: another cranectl sweep is writing this journal; wait for it or use --out"
                    ) from None
            f.seek(0)
            data = f.read()
            if data and not data.endswith(b"\n"):
                # a line cut short by a kill: end it, or the next record would be glued to it and lost too
                f.write(b"\n")
                f.flush()
                os.fsync(f.fileno())
        except BaseException:
            f.close()
            raise
        self._file = f
        if created:
            _fsync_dir(self.path.parent)
        return _parse_journal(data)

    def append(self, result: CaseResult) -> None:
        """Append one case, flushed and fsync'ed, so that a crash right after it keeps it."""
        if self._file is None:
            raise RuntimeError("the journal is not open")
        line = json.dumps(result.to_record(), sort_keys=True, allow_nan=False) + "\n"
        self._file.write(line.encode("utf-8"))
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None

    def remove(self) -> None:
        """Delete the journal (the table holds every case now), then release it."""
        self.path.unlink(missing_ok=True)
        self.close()


def _fsync_dir(folder: Path) -> None:
    # a new file's directory entry is durable only once the directory is synced (POSIX)
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


# --------------------------------------------------------------------------------------------
# Table
# --------------------------------------------------------------------------------------------


def table_columns(spec: SweepSpec) -> tuple[str, ...]:
    """The table's columns: ``case``, ``case_id``, the grid keys, then the result columns."""
    return ("case", "case_id", *(axis.key for axis in spec.grid), *_RESULT_COLUMNS)


def _csv_cell(value: Value) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ""  # repr: the shortest text that reads back exactly
    return str(value)


def write_table(path: Path, spec: SweepSpec, results: Sequence[CaseResult]) -> None:
    """Write the rows atomically as CSV or Parquet, by the suffix of `path`.

    CSV: a header of `table_columns`, ``true``/``false`` for booleans, an empty cell for a missing value, floats
    to full precision. Parquet needs pyarrow.

    Raises
    ------
    SweepError
        For a ``.parquet`` path without pyarrow.
    """
    columns = table_columns(spec)
    rows = [result.row() for result in sorted(results, key=lambda r: r.number)]
    if path.suffix.lower() == ".parquet":
        pa, pq = _pyarrow()
        table = pa.Table.from_pylist(rows, schema=_arrow_schema(pa, spec, rows))
        sink = pa.BufferOutputStream()
        pq.write_table(table, sink)
        atomic_write_bytes(path, sink.getvalue().to_pybytes())
        return
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        writer.writerow([_csv_cell(row[name]) for name in columns])
    atomic_write_text(path, buffer.getvalue())


def _pyarrow() -> tuple[Any, Any]:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise SweepError("a .parquet table needs pyarrow: pip install pyarrow (or write .csv)") from None
    return pa, pq


def _arrow_schema(pa: Any, spec: SweepSpec, rows: Sequence[Mapping[str, Value]]) -> Any:
    # an explicit schema: a column of a sweep whose cases all failed holds only nulls, whose type is unknown
    types: dict[str, Any] = {"case": pa.int64(), "case_id": pa.string()}
    for axis in spec.grid:
        types[axis.key] = pa.int64() if all(isinstance(v, int) for v in axis.values) else pa.float64()
    for name in _RESULT_COLUMNS:
        kind = {"success": pa.bool_(), "iterations": pa.int64()}.get(name)
        if kind is None:
            kind = pa.string() if name in ("status", "nlp_model", "spline") else pa.float64()
        types[name] = kind
    return pa.schema([(name, types[name]) for name in table_columns(spec)])


def read_table_csv(path: Path) -> list[dict[str, Value]]:
    """Read a CSV table written by `write_table`: one dict per row, numbers as float/int, None for empty cells."""

    def cell(name: str, text: str) -> Value:
        if text == "":
            return None
        if name == "success":
            return text == "true"
        if name in ("case_id", "status", "nlp_model", "spline"):
            return text
        if name in ("case", "iterations"):
            return int(text)
        number = float(text)
        return int(text) if re.fullmatch(r"-?\d+", text) else number

    with path.open(encoding="utf-8", newline="") as f:
        return [{name: cell(name, text) for name, text in row.items()} for row in csv.DictReader(f)]


# --------------------------------------------------------------------------------------------
# Running
# --------------------------------------------------------------------------------------------

OnStart = Callable[[int, int, int], None]
OnCase = Callable[[int, int, CaseResult], None]


def _worker_init() -> None:
    # Ctrl-C reaches the whole process group; the parent alone handles it (and stops the workers), so that a
    # case is not torn in the middle with a traceback from every worker.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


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
    jobs: Sequence[tuple[SweepCase, Problem]],
    settings: CaseSettings,
    workers: int,
    on_result: Callable[[CaseResult], None],
) -> None:
    # spawn: each worker is a fresh interpreter; CasADi (and its compiled functions) are not fork-safe once used
    context = multiprocessing.get_context("spawn")
    executor = ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=_worker_init)
    try:
        pending: set[Future[CaseResult]] = {
            executor.submit(solve_case, case, problem, settings) for case, problem in jobs
        }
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
    jobs: Sequence[tuple[SweepCase, Problem]],
    settings: CaseSettings,
    on_result: Callable[[CaseResult], None],
) -> None:
    from distributed import as_completed

    # pure=False: two cases are never merged by Dask's key hashing; each worker's NLP cache still serves them
    futures = [client.submit(solve_case, case, problem, settings, pure=False) for case, problem in jobs]
    try:
        for future in as_completed(futures, loop=client.loop):  # loop: this client is not the default
            try:
                result = future.result()
            except Exception as exc:  # solve_case returns every case's error: this one is the cluster's
                raise SweepWorkerError(
                    f"the Dask cluster lost a case ({type(exc).__name__}: {_one_line(str(exc))})"
                ) from exc
            on_result(result)
    except BaseException:
        client.cancel(futures)
        raise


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
        _pyarrow()  # before hours of computing, not after
    if spec.output.is_dir():
        raise SweepError(f"{spec.output} is a directory; the output is a table file (.csv or .parquet)")
    client = _dask_client(scheduler) if scheduler is not None else None
    journal = _Journal(spec.journal)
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

        try:
            if jobs and client is not None:
                _run_dask(client, jobs, spec.settings, on_result)
            elif jobs:
                n_workers = min(workers or os.cpu_count() or 1, len(jobs))
                _run_local(jobs, spec.settings, n_workers, on_result)
        except KeyboardInterrupt:
            raise SweepInterrupted(spec.journal, len(done), total) from None
        except (BrokenProcessPool, CancelledError) as exc:
            raise SweepWorkerError(
                f"a worker stopped before its case ended ({_one_line(str(exc)) or type(exc).__name__}); "
                f"{spec.journal} keeps the {len(done)} finished cases, run the sweep again to resume"
            ) from exc
        results = tuple(done[case.case_id] for case in prepared.cases)
        write_table(spec.output, spec, results)
        journal.remove()
    finally:
        journal.close()
        if client is not None:
            client.close()
    return SweepOutcome(spec, results, reused, tuple(computed), skipped, time.perf_counter() - t0)
