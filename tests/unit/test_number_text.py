"""Tests of cranectl.io.number_text: the vectorised table formatter writes the very text of np.savetxt("%.10g")."""

from __future__ import annotations

import dataclasses
import io
from pathlib import Path

import numpy as np
import pytest
from test_plotting import synthetic_result

from cranectl.io import number_text
from cranectl.io.number_text import format_table
from cranectl.io.results import trajectory_table, write_trajectory_csv

PRECISION = number_text.PRECISION

AWKWARD = [
    0.0, -0.0, np.nan, -np.nan, np.inf, -np.inf,
    1e-300, -1e-300, 5e-324, 2.2250738585072014e-308, 1.7976931348623157e308, 1e300,
    1e-12, 1e21, 9.999999999e-13, 1.0000000001e21, 1e22, 1e23, 123456789012345678.0,
    9999999999.5, 9999999999.4999, 99999.999995, 0.5, 1.5, 2.5, 12345678905.0, 12345678915.0,
    1e-4, 9.99999999995e-5, 0.00099999999995, 1e-5, 1e10, 9999999999.0, 1e9, 1e15, 1e16,
    0.1, 0.2, 0.3, 1 / 3, 2 / 3, np.pi, -np.e, 3.0000000005, 2.0**53, 2.0**63, 1.25e-7,
    44145.0, 1.0, -1.0, 7.0, 100.0, 1e-10, 526194.1423, -0.00331391997,
]  # fmt: skip


def _savetxt(table: np.ndarray) -> str:
    buffer = io.StringIO()
    np.savetxt(buffer, table, fmt="%.10g", delimiter=",")
    return buffer.getvalue()


def _cells(text: str) -> list[str]:
    return text.replace("\n", ",").split(",")


def _assert_same_text(values: np.ndarray, columns: int) -> None:
    table = values[: values.size // columns * columns].reshape(-1, columns)
    expected, got = _savetxt(table), format_table(table)
    if got != expected:  # name the first number that differs, not a 100 kB diff
        numbers = zip(table.ravel(), _cells(expected), _cells(got), strict=False)
        for x, a, b in numbers:
            assert b == a, f"{x!r}: {b!r} instead of {a!r}"
    assert got == expected


def test_awkward_numbers_as_savetxt() -> None:
    values = np.array(AWKWARD + [-x for x in AWKWARD])
    _assert_same_text(values, 1)
    _assert_same_text(values, 2)  # and between delimiters, row by row
    with np.errstate(over="ignore"):  # the largest float's next is inf
        _assert_same_text(np.nextafter(values, np.inf), 3)
        _assert_same_text(np.nextafter(values, -np.inf), 5)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_numbers_of_every_size_as_savetxt(seed: int) -> None:
    rng = np.random.default_rng(seed)
    decades = 10.0 ** np.arange(-15, 24)
    values = np.concatenate(
        [
            rng.standard_normal(60_000) * 10.0 ** rng.integers(-16, 25, 60_000),  # across the NumPy range and out
            10.0 ** rng.uniform(-320, 308, 10_000),  # subnormal to huge: left to Python
            np.rint(rng.standard_normal(30_000) * 1e10) / 10.0 ** rng.integers(0, 14, 30_000),  # short decimals
            (np.arange(1, 20_001) + 0.5) * 10.0 ** rng.integers(-15, 5, 20_000),  # ties of the 10th digit
            rng.integers(-(10**12), 10**12, 10_000).astype(float),
            decades,
            np.nextafter(decades, 0.0),
            np.nextafter(decades, np.inf),
            (10**PRECISION - 0.5) * decades / 1e10,  # 9999999999.5 10^k: rounds up into an 11th digit
        ]
    )
    rng.shuffle(values)
    _assert_same_text(values, 8)


def test_trajectory_csv_is_savetxt_text(tmp_path: Path) -> None:
    base = synthetic_result(0.2)
    # the outputs a trajectory has besides those of the figures, of every size
    scalars = ("phi", "psi", "alpha", "rope_force", "cylinder_force", "rope_stretch")
    extra = {name: np.sin(base.t * (k + 1)) * 10.0 ** (3 * k - 6) for k, name in enumerate(scalars)}
    result = dataclasses.replace(base, outputs={**base.outputs, **extra})
    path = tmp_path / "trajectory.csv"
    write_trajectory_csv(path, result)
    names, table = trajectory_table(result)
    buffer = io.StringIO()
    np.savetxt(buffer, table, fmt="%.10g", delimiter=",", header=",".join(names), comments="")
    assert path.read_text(encoding="utf-8") == buffer.getvalue()


def test_shapes_and_separators() -> None:
    assert format_table(np.zeros((0, 3))) == ""
    assert format_table(np.zeros((2, 0))) == "\n\n"
    assert format_table(np.array([[1.5, -2.0], [0.0, 1e-20]]), delimiter=";", newline="|") == "1.5;-2|0;1e-20|"
    with pytest.raises(ValueError, match="2-D"):
        format_table(np.zeros(3))
    with pytest.raises(ValueError, match="single ASCII"):
        format_table(np.zeros((1, 1)), delimiter=", ")
