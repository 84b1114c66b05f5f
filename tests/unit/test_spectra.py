"""cranectl.verify.spectra: a signal's spectral peak near a given period, against signals of known content."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cranectl.analysis.metrics import dominant_period
from cranectl.verify.spectra import spectral_peak

T = np.arange(15.0, 120.0 + 1e-9, 0.01)  # the residue of a 15 s slew simulated to 120 s, sampled every 10 ms


def _wave(period: float, amplitude: float, phase: float = 0.0) -> np.ndarray:
    return amplitude * np.sin(2.0 * math.pi * T / period + phase)


@pytest.mark.parametrize("ratio", [0.044, 0.5, 0.99, 1.01, 7.0])
def test_both_components_of_a_two_component_residue_are_recovered(ratio: float) -> None:
    # a 1.02 s and a 7.5 s component: each one's period and amplitude, whichever is larger
    x = 3e-9 + _wave(1.0194, 2e-9) + _wave(7.5068, ratio * 2e-9, 0.3)
    dominant = dominant_period(T, x)
    assert dominant == pytest.approx(1.0194 if ratio < 1 else 7.5068, rel=1e-5)
    structural, pendulum = spectral_peak(T, x, 1.02, dominant), spectral_peak(T, x, 7.51, dominant)
    assert structural.period == pytest.approx(1.0194, rel=1e-5)
    assert pendulum.period == pytest.approx(7.5068, rel=1e-5)
    assert structural.amplitude == pytest.approx(2e-9, rel=1e-3)
    assert pendulum.amplitude == pytest.approx(ratio * 2e-9, rel=1e-3)
    assert max(structural.share, pendulum.share) == pytest.approx(1.0, abs=1e-9)
    assert pendulum.share / structural.share == pytest.approx(ratio, rel=1e-3)


def test_where_there_is_no_component_only_the_windows_leakage_is_found() -> None:
    x = _wave(1.0194, 1.0)
    peak = spectral_peak(T, x, 7.5, dominant_period(T, x))
    # the Hann window's far sidelobes of the 1.02 s wave, 90 resolutions away: 3e-7 of it (or no maximum at all)
    assert not peak.share > 1e-6


def test_a_component_just_outside_the_band_is_not_taken_for_one_inside() -> None:
    # 7.5 s and 6.0 s: 3.1 resolutions of a 105 s record apart; looking near 7.5 s finds 7.5 s, not the larger 6 s
    x = _wave(7.5, 0.3) + _wave(6.0, 1.0)
    peak = spectral_peak(T, x, 7.45, dominant_period(T, x))
    assert peak.period == pytest.approx(7.5, rel=2e-3)
    assert peak.share == pytest.approx(0.3, rel=0.05)


def test_undefined_inputs_give_nan() -> None:
    x = _wave(7.5, 1.0)
    assert math.isnan(spectral_peak(T, x, float("nan"), 7.5).period)
    assert math.isnan(spectral_peak(T, np.where(T > 50, np.nan, x), 7.5, 7.5).amplitude)
    assert math.isnan(spectral_peak(T, np.zeros_like(T), 7.5, 7.5).share)
