"""The outcome of one sweep case: its table row (`CaseResult`), the table's columns, the run's own failures.

Used by `cranectl.sweep.spec` (the sweep's data), `cranectl.sweep.store` (journal and table) and
`cranectl.sweep.runner` (solving the cases).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from cranectl.analysis.metrics import Metrics

__all__ = ["METRIC_COLUMNS", "RESULT_COLUMNS", "CaseResult", "SweepInterrupted", "SweepWorkerError", "Value"]

# A number or string of a [base] override (vectors are lists of numbers).
Value = Any
# Columns after the grid values, in table order: the metrics are the fields of `Metrics` except t_from (the start of
# the residual window, which the duration_s column gives)
METRIC_COLUMNS = tuple(f.name for f in fields(Metrics) if f.name != "t_from")
RESULT_COLUMNS = (
    "success",
    "status",
    "nlp_model",
    "iterations",
    "duration_s",
    "objective_J",
    "predicted_residual_energy_J",
    "predicted_residual_sway_m",
    *METRIC_COLUMNS,
    "solve_s",
    "build_s",
    "wall_s",
    "spline",
)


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
        ``"ok"``; for a success, ``"over bound: ..."`` when the verified sway of a time-optimal case exceeds
        ``max_sway``; else why not: ``"ipopt: <status>"``, ``"limits: ..."``, ``"verification: ..."``,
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
        """The table row: ``case``, ``case_id``, the grid keys, then `RESULT_COLUMNS`."""
        out: dict[str, Value] = {"case": self.number, "case_id": self.case_id}
        out.update(self.values)
        out.update({name: getattr(self, name) for name in RESULT_COLUMNS})
        return out

    def to_record(self) -> dict[str, Value]:
        """The journal record (JSON-ready; the grid values as ``[key, value]`` pairs to keep their order)."""
        record: dict[str, Value] = {name: getattr(self, name) for name in RESULT_COLUMNS}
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
        for name in RESULT_COLUMNS:
            if name not in record:
                raise ValueError(f"no field {name!r}")
            fields[name] = record[name]
        values = tuple((str(k), v) for k, v in record["values"])
        if not all(isinstance(v, numbers.Real) and not isinstance(v, bool) for _, v in values):
            raise ValueError("grid values must be numbers")
        if not isinstance(fields["success"], bool) or not isinstance(fields["status"], str):
            raise ValueError("bad success or status")
        for name in ("iterations", "duration_s", "objective_J", *METRIC_COLUMNS, "solve_s", "build_s", "wall_s"):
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
