"""Numerical verification of cranectl against an independent multibody model built in Exudyn (optional extra
``cranectl[verify]``), as the paper verified its model with ADAMS."""

from __future__ import annotations

from cranectl.verify.compare import (
    COMPARED,
    VERIFY_FIGURES,
    Discrepancy,
    Verification,
    compare_results,
    run_verification,
    table_markdown,
    write_verification,
)
from cranectl.verify.exudyn_model import ExudynOptions, ExudynRun, exudyn_available, simulate_exudyn

__all__ = [
    "COMPARED",
    "VERIFY_FIGURES",
    "Discrepancy",
    "ExudynOptions",
    "ExudynRun",
    "Verification",
    "compare_results",
    "exudyn_available",
    "run_verification",
    "simulate_exudyn",
    "table_markdown",
    "write_verification",
]
