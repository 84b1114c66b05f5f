"""Numerical verification of cranectl against an independent multibody model built in Exudyn (optional extra
``cranectl[verify]``), as the paper verified its model with ADAMS."""

from __future__ import annotations

from cranectl.verify.compare import (
    COMPARED,
    CRITERIA,
    VERIFY_FIGURES,
    Criterion,
    Discrepancy,
    Verification,
    compare_results,
    criteria_markdown,
    judge,
    run_verification,
    table_markdown,
    write_verification,
)
from cranectl.verify.exudyn_model import ExudynOptions, ExudynRun, exudyn_available, simulate_exudyn
from cranectl.verify.spectra import SpectralPeak, spectral_peak

__all__ = [
    "COMPARED",
    "CRITERIA",
    "VERIFY_FIGURES",
    "Criterion",
    "Discrepancy",
    "ExudynOptions",
    "ExudynRun",
    "SpectralPeak",
    "Verification",
    "compare_results",
    "criteria_markdown",
    "exudyn_available",
    "judge",
    "run_verification",
    "simulate_exudyn",
    "spectral_peak",
    "table_markdown",
    "write_verification",
]
