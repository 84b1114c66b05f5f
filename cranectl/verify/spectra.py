"""Spectral components of a residual oscillation: the size of a signal's spectral peak near a given period.

The period criterion of `cranectl verify` compares each model's dominant period (the peak of its spectrum,
`cranectl.analysis.metrics.dominant_period`) with the other model's spectrum at that period. A residue that mixes
two components peaks at the larger one, so when the models weigh them differently (the default optimum's chassis
residue: a decaying 1.02 s structural part of equal size in both, a 7.5 s pendulum part 165 times larger in
Exudyn, both far below the amplitude floors) their peaks are different components while both periods agree. These
functions give the period and the size of a signal's spectral peak near a given period, with the same window as
`dominant_period` (Hann, the window-weighted mean removed, a non-uniform grid resampled onto a uniform one).

Symbols
-------
f : frequency, Hz
span : length of the record, s
A(f) : windowed amplitude spectrum, |sum_k w_k x_k exp(-2 pi i f t_k)| / (sum_k w_k / 2); a sinusoid of amplitude a
    well inside the record has A = a at its frequency
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["SpectralPeak", "spectral_peak"]

# Zero padding of the coarse FFT scan (as dominant_period): 8 bins per resolution 1/span, so a peak within one
# resolution of the period sought is an interior maximum of the 16-17 bins scanned
_PAD = 8


@dataclass(frozen=True)
class SpectralPeak:
    """A signal's spectral peak near a given period.

    Attributes
    ----------
    period : period of the local maximum of A(f), s; NaN where A has no maximum inside the search band (no
        component there) or the signal is constant
    amplitude : A at that maximum (at the band's larger end where there is none), in the signal's unit
    largest : A at the signal's dominant period (`dominant_period`), in the signal's unit
    """

    period: float
    amplitude: float
    largest: float

    @property
    def share(self) -> float:
        """amplitude / largest, -: 1 at the dominant component, NaN for a constant signal."""
        return self.amplitude / self.largest if self.largest > 0 else float("nan")


def _windowed(t: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """The windowed samples on a uniform grid, their times from 0 (s) and the normalisation sum(w) / 2."""
    t = np.asarray(t, dtype=float).reshape(-1)
    x = np.asarray(x, dtype=float).reshape(-1)
    if t.shape != x.shape or t.size < 4:
        raise ValueError(f"t and the signal need the same length of at least 4 samples, got {t.size} and {x.size}")
    grid = np.linspace(t[0], t[-1], t.size)
    x = np.interp(grid, t, x)
    window = np.hanning(t.size + 2)[1:-1]  # as dominant_period: no zero end points
    x = (x - np.sum(window * x) / np.sum(window)) * window
    return x, grid - grid[0], 0.5 * float(np.sum(window))


def _amplitude(x: np.ndarray, tau: np.ndarray, norm: float, f: float) -> float:
    return float(abs(np.dot(x, np.exp(-2j * np.pi * f * tau)))) / norm


def spectral_peak(t: np.ndarray, signal: np.ndarray, period: float, dominant: float) -> SpectralPeak:
    """The local maximum of a signal's amplitude spectrum within one resolution 1/span of the frequency 1/period.

    Parameters
    ----------
    t : (N,) strictly increasing sample times, s
    signal : (N,) samples
    period : where to look, s (e.g. the other model's dominant period)
    dominant : the signal's own dominant period, s (its `dominant_period`), for `SpectralPeak.largest`

    Returns
    -------
    SpectralPeak
        All NaN for a non-finite period or signal.
    """
    nan = float("nan")
    if not (math.isfinite(period) and period > 0 and math.isfinite(dominant) and dominant > 0):
        return SpectralPeak(nan, nan, nan)
    if not np.all(np.isfinite(signal)):
        return SpectralPeak(nan, nan, nan)
    x, tau, norm = _windowed(t, signal)
    largest = _amplitude(x, tau, norm, 1.0 / dominant)
    span, f0 = float(tau[-1]), 1.0 / period
    # coarse scan: the zero-padded FFT (as dominant_period), its bins within one resolution 1/span of f0
    n_fft = 1 << math.ceil(math.log2(_PAD * x.size))
    bin_width = 1.0 / (n_fft * (span / (x.size - 1)))
    values = np.abs(np.fft.rfft(x, n_fft)) / norm
    first, last = math.ceil((f0 - 1.0 / span) / bin_width), math.floor((f0 + 1.0 / span) / bin_width)
    first = max(first, 1)
    if last - first < 2:
        return SpectralPeak(nan, nan, largest)
    k = first + int(np.argmax(values[first : last + 1]))
    if k in (first, last):  # rising towards the band's end: the peak is another component's, not one here
        return SpectralPeak(nan, float(values[k]), largest)
    from scipy.optimize import minimize_scalar  # only the comparison needs it, not the simulation's start-up

    best = minimize_scalar(
        lambda f: -_amplitude(x, tau, norm, f),
        bounds=((k - 1) * bin_width, (k + 1) * bin_width),
        method="bounded",
        options={"xatol": 1e-10 * k * bin_width},
    )
    return SpectralPeak(1.0 / float(best.x), -float(best.fun), largest)
