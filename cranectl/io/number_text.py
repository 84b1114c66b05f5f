"""A table of floats as CSV text, the same characters as ``np.savetxt(fmt="%.10g", delimiter=",")``, vectorised.

`np.savetxt` formats number by number in Python (for the 12,001 x 32 trajectory of the reference run, about a tenth
of the whole ``cranectl simulate --no-figures`` process); this takes less than half its time. The 10 significant
digits come from NumPy arithmetic, m = rint(|x| 10^(9 - e)) with the decimal exponent e, and the characters from one
pattern per (e, last non-zero digit, sign), applied to all numbers of a pattern at once.

Why the digits are those of ``"%.10g" % x``: for 1e-12 <= |x| <= 1e21 the factor 10^(9 - e) is exact for
9 - e >= 0 and correctly rounded below, so |x| 10^(9 - e) is off the exact product by at most 2^-52 of 10^10,
2.3e-6 of a unit of m's last digit. Rounding to the nearest integer can then differ from the exact decimal
rounding only where the exact fraction lies within 2.3e-6 of one half; every number whose computed fraction lies
within 1e-3 of one half (about 0.2 % of them) is formatted by Python's own ``"%.10g" %``, and so are nan, inf
and the magnitudes outside that range. Zeros are "0" and "-0", as %g writes them.
"""

from __future__ import annotations

import functools

import numpy as np

__all__ = ["PRECISION", "format_table"]

PRECISION = 10  # significant digits, as %.10g
_HALF = PRECISION // 2
# Fraction of a last-digit unit about one half within which rounding is left to Python (the product's error is
# below 2.3e-6 of a unit: a margin of 400 times it)
_TIE_MARGIN = 1e-3
# Magnitudes the NumPy path takes, and the exponents e they have: |9 - e| <= 22, within the table below
_SMALLEST, _LARGEST = 1e-12, 1e21
_E_MIN, _E_MAX = -13, 22  # one beyond the range: log10 may be one off before the correction
# 10^-22 .. 10^22 as floats: exact from 10^0 on, correctly rounded below (strtod)
_SCALE_OFFSET = 22
_SCALE = np.array([float(f"1e{k}") for k in range(-_SCALE_OFFSET, _SCALE_OFFSET + 1)])
# Bytes of one number's characters (at most 16: "-0.0001234567891", "-1.234567891e-12") and of a record of its
# digits: 8 per half of 5 digits, d d d d d . 0 <none>, so that the point and a zero are there to copy too
_BODY = 16
_POINT, _ZERO, _NONE = 5, 6, 7  # offsets in a half-record
# Pattern numbers: ((e - _E_MIN) * PRECISION + last) * 2 + negative, then the zeros (+0, -0), then Python's
_N_REGULAR = (_E_MAX - _E_MIN + 1) * PRECISION * 2
_ZERO_KEY, _PYTHON_KEY = _N_REGULAR, _N_REGULAR + 2


def format_table(table: np.ndarray, delimiter: str = ",", newline: str = "\n") -> str:
    """The rows of `table` as text: each number as ``"%.10g" % x``, `delimiter` between columns, `newline` after
    each row; what `np.savetxt` writes for ``fmt="%.10g"``, without a header.

    Parameters
    ----------
    table : (N, n_columns) array of floats
    delimiter, newline : single ASCII characters

    Returns
    -------
    str
    """
    values = np.asarray(table, dtype=float)
    if values.ndim != 2:
        raise ValueError(f"expected a 2-D table, got an array of shape {values.shape}")
    if len(delimiter) != 1 or len(newline) != 1 or not (delimiter + newline).isascii():
        raise ValueError("delimiter and newline must be single ASCII characters")
    if values.size == 0:
        return newline * values.shape[0] if values.shape[1] == 0 else ""
    flat = values.ravel()
    mantissa, exponent, python = _digits(flat)
    high, low = np.divmod(mantissa, 10**_HALF)  # the first and the last 5 digits
    key = _pattern_keys(flat, high, low, exponent, python)
    grid = np.zeros((flat.size, _BODY + 2), dtype=np.uint8)  # a Python text may take one more byte
    grid[:, :_BODY] = _bodies(high, low, key)
    python &= flat != 0.0  # zeros have their pattern
    if python.any():
        texts = [b"%.10g" % x for x in flat[python].tolist()]  # the format reproduced
        grid[python, : _BODY + 1] = np.array(texts, dtype=f"S{_BODY + 1}").view(np.uint8).reshape(-1, _BODY + 1)
    ends = np.full(values.shape, ord(delimiter), dtype=np.uint8)
    ends[:, -1] = ord(newline)
    grid[:, -1] = ends.ravel()
    return grid.tobytes().translate(None, b"\0").decode("ascii")


def _digits(flat: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mantissa m (10^9 <= m < 10^10) and decimal exponent e of each |x| ~ m 10^(e - 9), and a mask of the
    numbers left to Python (zeros, nan, inf, out of range, near a tie; their m and e are placeholders)."""
    magnitude = np.abs(flat)
    with np.errstate(invalid="ignore"):
        python = ~((magnitude >= _SMALLEST) & (magnitude <= _LARGEST))
    safe = np.where(python, 1.0, magnitude)
    exponent = np.floor(np.log10(safe)).astype(np.int64)
    # log10 may be one off next to a power of ten, and rounding to 10 digits may carry into an 11th: correct e
    # until m has 10 digits (once is enough; a third pass cannot be needed)
    for _ in range(3):
        scaled = safe * _SCALE[PRECISION - 1 - exponent + _SCALE_OFFSET]
        mantissa = np.rint(scaled)
        # near a tie in any pass (also one whose rounding carried into an 11th digit): Python decides
        python |= np.abs(scaled - np.floor(scaled) - 0.5) < _TIE_MARGIN
        high, low = mantissa >= 10.0**PRECISION, mantissa < 10.0 ** (PRECISION - 1)
        if not (high.any() or low.any()):
            break
        exponent += high.astype(np.int64) - low.astype(np.int64)
    else:  # keep the guarantee regardless
        python |= (mantissa >= 10.0**PRECISION) | (mantissa < 10.0 ** (PRECISION - 1))
    mantissa[python] = 10.0 ** (PRECISION - 1)
    exponent[python] = 0
    return mantissa.astype(np.int64), exponent, python


def _pattern_keys(
    flat: np.ndarray, high: np.ndarray, low: np.ndarray, exponent: np.ndarray, python: np.ndarray
) -> np.ndarray:
    """The pattern number of each value (see `_N_REGULAR`)."""
    trailing = _half_records()[1]
    last = np.where(low != 0, PRECISION - 1 - trailing[low], _HALF - 1 - trailing[high])
    negative = np.signbit(flat).astype(np.int64)
    key = ((exponent - _E_MIN) * PRECISION + last) * 2 + negative
    key[python] = _PYTHON_KEY
    key[flat == 0.0] = _ZERO_KEY + negative[flat == 0.0]
    return key.astype(np.int16)


def _bodies(high: np.ndarray, low: np.ndarray, key: np.ndarray) -> np.ndarray:
    """(N, 16) bytes: the characters of each number by its pattern, 0 where there are none."""
    records = np.empty((high.size, 2), dtype=np.uint64)
    half_records = _half_records()[0]
    records[:, 0] = half_records[high]
    records[:, 1] = half_records[low]
    # numbers of one pattern side by side (a radix sort of the int16 keys), the 16-byte records moved as one
    order = np.argsort(key, kind="stable")
    sorted_keys = key[order]
    rows = records.view(np.complex128).ravel()[order].view(np.uint8).reshape(-1, _BODY)
    starts = np.flatnonzero(np.diff(sorted_keys, prepend=-1))
    ends = np.append(starts[1:], key.size)
    out = np.empty_like(rows)
    for start, end in zip(starts.tolist(), ends.tolist(), strict=True):
        sources, literals = _pattern(int(sorted_keys[start]))
        block = out[start:end]
        np.take(rows[start:end], sources, axis=1, out=block)
        for slot, char in literals:
            block[:, slot] = char
    bodies = np.empty_like(out)
    bodies.view(np.complex128).ravel()[order] = out.view(np.complex128).ravel()
    return bodies


def _pattern(key: int) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """For a pattern number: the record byte each of the 16 slots copies, and (slot, character) overrides."""
    if key >= _ZERO_KEY:
        text = {_ZERO_KEY: "0", _ZERO_KEY + 1: "-0"}.get(key, "")  # Python's numbers are filled in afterwards
        return np.full(_BODY, _NONE), [(i, ord(c)) for i, c in enumerate(text)]
    negative, rest = key % 2, key // 2
    e, last = rest // PRECISION + _E_MIN, rest % PRECISION
    digit = [k if k < _HALF else _BODY // 2 + k - _HALF for k in range(PRECISION)]  # d_k's byte in the record
    point, zero = _POINT, _ZERO
    if 0 <= e < PRECISION:  # d0..de[.de+1..dlast]
        slots = digit[: e + 1] + ([point, *digit[e + 1 : last + 1]] if last > e else [])
        literals: list[tuple[int, str]] = []
    elif -4 <= e < 0:  # 0.0..0d0..dlast
        slots = [zero, point] + [zero] * (-e - 1) + digit[: last + 1]
        literals = []
    else:  # d0[.d1..dlast]e+XX
        slots = digit[:1] + ([point, *digit[1 : last + 1]] if last >= 1 else [])
        tail = f"e{e:+03d}"
        literals = [(len(slots) + negative + i, c) for i, c in enumerate(tail)]
        slots += [_NONE] * len(tail)
    if negative:
        slots = [_NONE, *slots]
        literals.append((0, "-"))
    sources = np.array(slots + [_NONE] * (_BODY - len(slots)))
    return sources, [(slot, ord(c)) for slot, c in literals]


@functools.cache
def _half_records() -> tuple[np.ndarray, np.ndarray]:
    """The 8-byte half-records of 0 .. 99999 (5 ASCII digits, ".", "0", none) as uint64, and the count of
    trailing zeros of each number (0: 5); built on first use (a few ms), not by every import."""
    n = np.arange(10**_HALF)
    places = 10 ** np.arange(_HALF - 1, -1, -1)
    chars = np.zeros((n.size, 8), dtype=np.uint8)
    chars[:, :_HALF] = (n[:, None] // places[None, :]) % 10 + ord("0")
    chars[:, _POINT], chars[:, _ZERO] = ord("."), ord("0")
    trailing = np.zeros(n.size, dtype=np.int64)
    for k in range(1, _HALF + 1):
        trailing[n % 10**k == 0] = k
    return chars.view(np.uint64).ravel(), trailing
