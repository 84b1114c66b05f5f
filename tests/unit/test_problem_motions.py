"""Tests of cranectl.problem's motions: hoisting and luffing segments, the slew's start, the hoist and luffing limits
(the working-cycle file, its round trip and its bad input)."""

from __future__ import annotations

from pathlib import Path

import pytest
from problem_edits import GOOD_TEXT, expect_error, write_edited

from cranectl.problem.files import (
    default_problem_path,
    load_default_problem,
    load_problem,
    problem_to_dict,
    with_values,
)
from cranectl.problem.reader import problem_from_dict
from cranectl.problem.schema import Problem, ProblemError


@pytest.fixture(scope="module")
def problem() -> Problem:
    return load_default_problem()


CYCLE_PATH = default_problem_path().parent / "dut0203_working_cycle.toml"
CYCLE_TEXT = CYCLE_PATH.read_text(encoding="utf-8")
LUFFING_BLOCK = """
[[luffing]]
stroke = 0.03
start = 41.0
duration = 6.0
"""


def write_cycle(tmp_path: Path, *edits: tuple[str, str], extra: str = "") -> Path:
    """Write the working-cycle file with each (old, new) edit applied (each old must occur once) and `extra` added."""
    return write_edited(tmp_path, *edits, name="cycle.toml", text=CYCLE_TEXT, extra=extra)


def test_working_cycle_file() -> None:
    p = load_problem(CYCLE_PATH)
    assert p.manoeuvre.start == 10.0 and p.manoeuvre.end == 25.0
    assert [(s.rope_change, s.start, s.duration, s.profile) for s in p.hoisting] == [
        (-2.0, 0.0, 8.0, "cycloidal"),
        (2.6, 30.0, 10.0, "cycloidal"),
    ]
    assert p.luffing == ()
    assert (p.limits.max_hoist_speed, p.limits.max_hoist_acceleration) == (0.6, 0.25)
    assert (p.limits.max_luff_speed, p.limits.max_luff_acceleration) == (0.05, 0.05)
    assert p.motion_end == 40.0
    # the crane is the reference crane's
    ref = load_default_problem()
    assert (p.jib, p.cylinder, p.rope, p.hoist, p.load, p.supports) == (
        ref.jib,
        ref.cylinder,
        ref.rope,
        ref.hoist,
        ref.load,
        ref.supports,
    )


def test_motions_round_trip_and_with_values(tmp_path: Path) -> None:
    p = load_problem(write_cycle(tmp_path, extra=LUFFING_BLOCK))
    assert p.luffing[0].stroke == 0.03 and p.luffing[0].profile == "cycloidal"  # profile defaults to cycloidal
    data = problem_to_dict(p)
    assert data["manoeuvre"]["start"] == 10.0 and len(data["hoisting"]) == 2 and len(data["luffing"]) == 1
    assert problem_from_dict(data, base_dir=tmp_path) == p
    q = with_values(p, hoisting__1__rope_change=2.5, luffing__0__start=42.0, limits__max_hoist_speed=None)
    assert q.hoisting[1].rope_change == 2.5 and q.luffing[0].start == 42.0 and q.limits.max_hoist_speed is None
    assert "hoisting" not in problem_to_dict(load_default_problem())  # no segments: no key


def test_old_style_dataclasses_still_construct() -> None:
    from cranectl.problem.schema import Limits, Manoeuvre

    assert Limits(0.2, 0.1).max_hoist_speed is None
    assert Manoeuvre("cycloidal", 1.0, 15.0, 120.0, None).start == 0.0
    assert load_default_problem().hoisting == () and load_default_problem().manoeuvre.start == 0.0


def test_segments_overlapping(tmp_path: Path) -> None:
    path = write_cycle(tmp_path, ("start = 30.0            # s: 5 s after the slew", "start = 7.0"))
    expect_error(path, "hoisting[1].start", "overlaps hoisting[0], which ends at start + duration = 8 s")


def test_segment_negative_duration(tmp_path: Path) -> None:
    path = write_cycle(tmp_path, ("duration = 8.0          # s", "duration = -8.0"))
    expect_error(path, "hoisting[0].duration", "must be > 0")


def test_segment_unknown_key(tmp_path: Path) -> None:
    path = write_cycle(tmp_path, extra=LUFFING_BLOCK + "speed = 0.1\n")
    err = expect_error(path, "luffing[0].speed", "unknown key")
    assert "stroke, start, duration, profile" in err.reason


def test_segment_missing_key(tmp_path: Path) -> None:
    path = write_cycle(tmp_path, extra=LUFFING_BLOCK.replace("stroke = 0.03\n", ""))
    expect_error(path, "luffing[0].stroke", "required key is missing")


@pytest.mark.parametrize(
    ("edit", "key", "fragment"),
    [
        (("max_hoist_speed = 0.6 ", "max_hoist_speed = 0.4 "), "hoisting[0].duration", "limits.max_hoist_speed"),
        (
            ("max_hoist_acceleration = 0.25", "max_hoist_acceleration = 0.1"),
            "hoisting[0].duration",
            "shortest duration that fits is 11.20998",
        ),
    ],
)
def test_segment_exceeding_a_hoist_limit(tmp_path: Path, edit: tuple[str, str], key: str, fragment: str) -> None:
    err = expect_error(write_cycle(tmp_path, edit), key, fragment)
    assert "rope_change = -2 m" in err.reason


def test_segment_exceeding_the_luff_speed_limit(tmp_path: Path) -> None:
    block = LUFFING_BLOCK.replace("duration = 6.0", "duration = 1.0")
    err = expect_error(write_cycle(tmp_path, extra=block), "luffing[0].duration", "limits.max_luff_speed = 0.05")
    assert "shortest duration that fits is 1.2 s" in err.reason


@pytest.mark.parametrize(
    ("edit", "extra", "key", "fragment"),
    [
        (("rope_change = -2.0 ", "rope_change = 0.0 "), "", "hoisting[0].rope_change", "must be nonzero"),
        (("rope_change = -2.0 ", "rope_change = -16.0 "), "", "hoisting[0].rope_change", "below the jib tip"),
        (("start = 0.0             # s", "start = -1.0"), "", "hoisting[0].start", "must be >= 0"),
        (('profile = "cycloidal"   # "cycloidal"', 'profile = "trapezoid"'), "", "hoisting[0].profile", "must be one"),
        (("duration = 10.0 ", "duration = 30.0 "), "", "hoisting[1].duration", "after the end of the simulation"),
        (("t_end = 55.0 ", "t_end = 20.0 "), "", "manoeuvre.t_end", "manoeuvre.start + manoeuvre.duration = 25 s"),
        (("start = 10.0 ", "start = -2.0 "), "", "manoeuvre.start", "must be >= 0"),
        (("", ""), LUFFING_BLOCK.replace("0.03", "2.0"), "luffing[0].stroke", "luffing angles 0 .. 90 deg"),
    ],
)
def test_motion_bad_values(tmp_path: Path, edit: tuple[str, str], extra: str, key: str, fragment: str) -> None:
    edits = (edit,) if edit[0] else ()
    expect_error(write_cycle(tmp_path, *edits, extra=extra), key, fragment)


def test_hoisting_must_be_an_array_of_tables(tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(GOOD_TEXT.replace("[meta]", "hoisting = 3\n\n[meta]", 1), encoding="utf-8")
    expect_error(path, "hoisting", "must be an array of [[hoisting]] tables")


def test_manoeuvre_start_not_with_csv(tmp_path: Path) -> None:
    path = write_edited(
        tmp_path,
        ('profile = "cycloidal"', 'profile = "csv"'),
        ('# csv = "profiles/phi_w.csv"', 'csv = "profiles/phi_w.csv"\nstart = 1.0'),
    )
    expect_error(path, "manoeuvre.start", 'must be 0 with profile = "csv"')


def test_with_values_no_such_segment(problem: Problem) -> None:
    with pytest.raises(ProblemError, match=r"no such segment.*0 \[\[hoisting\]\] segments"):
        with_values(problem, hoisting__0__start=1.0)
