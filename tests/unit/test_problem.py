"""Tests of cranectl.problem: the reference file, the round trip and every class of bad input.

Expected values are typed in from the reference data set (docs/reference-crane.md), not copied from the loader.
"""

from __future__ import annotations

import dataclasses
import math
import pickle
from pathlib import Path, PurePosixPath

import pytest
from problem_edits import GOOD_TEXT, expect_error, write_edited

import cranectl
from cranectl.problem.files import (
    default_problem_path,
    load_default_problem,
    load_problem,
    problem_to_dict,
    read_toml,
    with_values,
)
from cranectl.problem.reader import problem_from_dict
from cranectl.problem.schema import Problem, ProblemError


@pytest.fixture(scope="module")
def problem() -> Problem:
    return load_default_problem()


# --------------------------------------------------------------------------------------------
# The reference file
# --------------------------------------------------------------------------------------------


REPO_PROBLEMS = Path(__file__).resolve().parents[2] / "problems"


def test_default_path_is_package_data() -> None:
    path = default_problem_path()
    assert path.is_file()
    assert path.name == "dut0203_slew90.toml"
    # inside the package, so that it is installed with it (not the repository's top-level folder)
    assert path.parent == Path(cranectl.__file__).resolve().parent / "problems"


def test_top_level_problems_are_the_package_copy() -> None:
    # One set of reference problems: the package ships cranectl/problems, the repository shows problems/.
    # Every file, the control battery's scenarios/ included (`cranectl control` reads them from the package too).
    package = default_problem_path().parent
    shipped = {str(p.relative_to(package)): p.read_bytes() for p in package.rglob("*") if p.is_file()}
    shown = {str(p.relative_to(REPO_PROBLEMS)): p.read_bytes() for p in REPO_PROBLEMS.rglob("*") if p.is_file()}
    assert sorted(shown) == sorted(shipped), "copy every file of problems/ to cranectl/problems/ (and back)"
    differ = [name for name in shown if shown[name] != shipped[name]]
    assert not differ, f"problems/ and cranectl/problems/ differ in {differ}: copy the edited file to the other"
    # and setuptools ships them all: every folder's files match a package-data pattern of pyproject.toml
    globs = read_toml(REPO_PROBLEMS.parent / "pyproject.toml")["tool"]["setuptools"]["package-data"]["cranectl"]
    assert all(any(PurePosixPath("problems", name).match(g) for g in globs) for name in shipped), globs


def test_missing_file_has_no_empty_key(tmp_path: Path) -> None:
    missing = tmp_path / "nonexist.toml"
    with pytest.raises(ProblemError) as info:
        load_problem(missing)
    assert info.value.key == ""
    assert str(info.value).startswith(f"{missing}: file not found")


def test_default_matches_data_set(problem: Problem) -> None:
    p = problem
    approx = pytest.approx
    assert p.name == "dut0203_slew90"
    assert p.source == default_problem_path()
    assert p.environment.gravity == approx(9.81)
    assert p.environment.ground_height == 0.0
    assert p.environment.friction_coefficient == approx(0.5)
    assert p.chassis.mass == approx(18_000.0)
    assert p.chassis.inertia == approx((1.6e4, 8.0e4, 8.5e4))
    assert p.chassis.com_height == approx(1.30)
    assert set(p.supports.feet) == {
        (2.40, 2.50, -1.30),
        (2.40, -2.50, -1.30),
        (-2.40, 2.50, -1.30),
        (-2.40, -2.50, -1.30),
    }
    assert p.supports.vertical_stiffness == approx(1.0e7)
    assert p.supports.vertical_damping == approx(1.0e5)
    assert p.supports.horizontal_stiffness == approx(3.0e6)
    assert p.supports.horizontal_damping == approx(3.0e4)
    assert p.upper.origin == approx((-1.00, 0.0, 0.90))
    assert p.upper.mass == approx(9500.0)
    assert p.upper.com == approx((-1.30, 0.0, 0.70))
    assert p.upper.inertia == approx((1.2e4, 2.4e4, 2.6e4))
    assert p.slewing_drive.stiffness == approx(1.2e8)
    assert p.slewing_drive.damping == approx(1.5e6)
    assert p.jib.hinge == approx((0.80, 0.0, 1.40))
    assert p.jib.rigid_mass == approx(1500.0)
    assert p.jib.rigid_com == approx((1.80, 0.0, 0.10))
    assert p.jib.rigid_inertia == approx((300.0, 1500.0, 1500.0))
    assert p.jib.length == approx(16.0)
    assert p.jib.youngs_modulus == approx(2.10e11)
    assert p.jib.head_mass == approx(250.0)
    table = [
        (0.0, 6.0, 260.0, 2.4e-3, 1.6e-3),
        (6.0, 11.0, 190.0, 1.4e-3, 0.9e-3),
        (11.0, 16.0, 130.0, 0.7e-3, 0.45e-3),
    ]
    got = [(s.x_start, s.x_end, s.mass_per_length, s.I_y, s.I_z) for s in p.jib.sections]
    assert got == [approx(row) for row in table]
    assert p.cylinder.pivot_upper == approx((1.40, 0.0, 0.20))
    assert p.cylinder.pivot_jib == approx((4.50, 0.0, -0.40))
    assert p.cylinder.stiffness == approx(5.0e7)
    assert p.cylinder.damping == approx(5.0e5)
    assert (p.cylinder.barrel_mass, p.cylinder.barrel_com_fraction) == approx((350.0, 0.30))
    assert (p.cylinder.rod_mass, p.cylinder.rod_com_fraction) == approx((150.0, 0.75))
    assert p.rope.drum == approx((-0.60, 0.0, 1.60))
    assert p.rope.axial_stiffness == approx(2.4e7)
    assert p.rope.damping_constant == approx(1.2e5)
    assert p.hoist.drum_radius == approx(0.30)
    assert p.hoist.drum_inertia == approx(45.0)
    assert p.hoist.stiffness == approx(4.0e6)
    assert p.hoist.damping == approx(4.0e4)
    assert p.load.mass == approx(4500.0)
    assert p.initial.luffing_angle == approx(0.8726646259971648, rel=1e-12)  # 50 deg
    assert p.initial.load_height == approx(2.0)
    assert p.initial.slewing_angle == 0.0
    assert p.manoeuvre.slew_angle == approx(math.pi / 2, rel=1e-12)  # 90 deg
    assert p.manoeuvre.duration == approx(15.0)
    assert p.manoeuvre.t_end == approx(120.0)  # 15 s slewing + 105 s free motion
    assert p.manoeuvre.csv is None
    assert p.limits.max_speed == approx(0.21)
    assert p.limits.max_acceleration == approx(0.10)
    assert p.limits.max_jerk is None
    assert (p.model.modes_y, p.model.modes_z) == (2, 2)
    assert p.model.fem_elements >= 20


def test_default_rigid_tip_height_matches_data_set_figure(problem: Problem) -> None:
    # The data set quotes a tip height of about 15.8 m; the rigid estimate ignores deflection.
    p = problem
    tip = p.chassis.com_height + p.upper.origin[2] + p.jib.hinge[2] + p.jib.length * math.sin(p.initial.luffing_angle)
    assert tip == pytest.approx(15.8, abs=0.1)


def test_feet_stand_on_the_ground_when_unstressed(problem: Problem) -> None:
    for foot in problem.supports.feet:
        assert problem.chassis.com_height + foot[2] == pytest.approx(problem.environment.ground_height)


def test_dataclasses_are_frozen(problem: Problem) -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        problem.load.mass = 1.0  # type: ignore[misc]


# --------------------------------------------------------------------------------------------
# Round trip
# --------------------------------------------------------------------------------------------


def test_round_trip(problem: Problem) -> None:
    data = problem_to_dict(problem)
    assert data["initial"]["luffing_angle_rad"] == problem.initial.luffing_angle
    assert "luffing_angle_deg" not in data["initial"]
    assert problem_from_dict(data) == problem


def test_round_trip_with_optional_values(tmp_path: Path) -> None:
    path = write_edited(
        tmp_path,
        ('profile = "cycloidal"', 'profile = "csv"'),
        ('# csv = "profiles/phi_w.csv"', 'csv = "profiles/phi_w.csv"'),
        ("# max_jerk = 0.1", "max_jerk = 0.1"),
        ("second_order = true ", "second_order = false"),
    )
    p = load_problem(path)
    assert not p.model.second_order
    assert p.manoeuvre.csv == (tmp_path / "profiles" / "phi_w.csv").resolve()
    assert p.limits.max_jerk == pytest.approx(0.1)
    assert problem_from_dict(problem_to_dict(p)) == p


def test_round_trip_detects_a_change(problem: Problem) -> None:
    data = problem_to_dict(problem)
    data["jib"]["sections"][1]["I_z"] = 1.0e-3
    assert problem_from_dict(data) != problem


def test_int_accepted_for_float(tmp_path: Path) -> None:
    p = load_problem(write_edited(tmp_path, ("mass = 18000.0", "mass = 18000")))
    assert isinstance(p.chassis.mass, float)
    assert p.chassis.mass == 18000.0


def test_simulation_table_is_optional(tmp_path: Path, problem: Problem) -> None:
    start = GOOD_TEXT.index("[simulation]")
    path = tmp_path / "nosim.toml"
    path.write_text(GOOD_TEXT[:start], encoding="utf-8")
    p = load_problem(path)
    assert p.simulation.method == "cvodes"
    assert (p.simulation.step, p.simulation.rtol, p.simulation.atol) == (1e-3, 1e-8, 1e-10)
    assert p.simulation.output_step == 0.01


def test_second_order_jib_is_the_default(tmp_path: Path, problem: Problem) -> None:
    # the reference problem says so, and a file without the key gets it too (the schema's default)
    assert problem.model.second_order
    line = next(x for x in GOOD_TEXT.splitlines(keepends=True) if x.startswith("second_order"))
    assert load_problem(write_edited(tmp_path, (line, ""))).model.second_order


def test_paper_problem_is_the_reference_with_the_first_order_jib(problem: Problem) -> None:
    paper = load_problem(default_problem_path().with_name("dut0203_paper.toml"))
    assert not paper.model.second_order
    same = with_values(problem, model__second_order=False)
    assert dataclasses.replace(paper, name=same.name, description=same.description, source=same.source) == same


def test_radian_key_is_accepted(tmp_path: Path) -> None:
    p = load_problem(write_edited(tmp_path, ("luffing_angle_deg = 50.0", "luffing_angle_rad = 0.5")))
    assert p.initial.luffing_angle == 0.5


def test_hold_profile_allows_zero_slew(tmp_path: Path) -> None:
    p = load_problem(
        write_edited(
            tmp_path,
            ('profile = "cycloidal"', 'profile = "hold"'),
            ("slew_angle_deg = 90.0", "slew_angle_deg = 0.0"),
        )
    )
    assert p.manoeuvre.profile == "hold"
    assert p.manoeuvre.slew_angle == 0.0


def test_negative_slew_is_accepted(tmp_path: Path) -> None:
    p = load_problem(write_edited(tmp_path, ("slew_angle_deg = 90.0", "slew_angle_deg = -45")))
    assert p.manoeuvre.slew_angle == pytest.approx(-math.pi / 4)


# --------------------------------------------------------------------------------------------
# Bad input: file level
# --------------------------------------------------------------------------------------------


def test_file_not_found(tmp_path: Path) -> None:
    expect_error(tmp_path / "missing.toml", "", "not found")


def test_toml_syntax_error_names_line(tmp_path: Path) -> None:
    path = write_edited(tmp_path, ("mass = 4500.0", "mass = 4500.0 kg"))
    line = 1 + next(i for i, s in enumerate(path.read_text().splitlines()) if "4500.0 kg" in s)
    expect_error(path, f"line {line}", "invalid toml")


def test_unknown_top_level_table(tmp_path: Path) -> None:
    path = write_edited(tmp_path, ("[load]", "[extras]\nfoo = 1\n\n[load]"))
    err = expect_error(path, "extras", "unknown")
    assert "manoeuvre" in err.reason  # lists the allowed tables


def test_unknown_nested_key(tmp_path: Path) -> None:
    path = write_edited(tmp_path, ("mass = 4500.0", "mass = 4500.0\nweight = 4500.0"))
    err = expect_error(path, "load.weight", "unknown")
    assert "mass" in err.reason


def test_unknown_key_in_section(tmp_path: Path) -> None:
    path = write_edited(tmp_path, ("mass_per_length = 190.0", "mass_per_length = 190.0\ncolour=1"))
    expect_error(path, "jib.sections[1].colour", "unknown")


def test_missing_key(tmp_path: Path) -> None:
    path = write_edited(tmp_path, ("youngs_modulus = 2.10e11", ""))
    expect_error(path, "jib.youngs_modulus", "missing")


def test_missing_table(tmp_path: Path) -> None:
    path = write_edited(tmp_path, ("[load]\nmass = 4500.0", ""))
    expect_error(path, "load", "missing")


@pytest.mark.parametrize(
    ("old", "new", "key", "fragment"),
    [
        ("gravity = 9.81", 'gravity = "9.81"', "environment.gravity", "must be a number"),
        ("head_mass = 250.0", "head_mass = true", "jib.head_mass", "boolean"),
        ("drum = [-0.60, 0.0, 1.60]", "drum = [-0.60, 1.60]", "rope.drum", "exactly 3"),
        ("drum = [-0.60, 0.0, 1.60]", "drum = -0.60", "rope.drum", "3 numbers"),
        ("com = [-1.30, 0.0, 0.70]", 'com = [-1.30, "0", 0.70]', "upper.com[1]", "number"),
        ("stiffness = 5.0e7", "stiffness = inf", "cylinder.stiffness", "finite"),
        ("rtol = 1.0e-8", "rtol = nan", "simulation.rtol", "finite"),
        ("modes_y = 2", "modes_y = 2.0", "model.modes_y", "integer"),
        ("second_order = true ", 'second_order = "yes"', "model.second_order", "true or false"),
        ('method = "cvodes"', 'method = "euler"', "simulation.method", '"rk4"'),
        ('name = "dut0203_slew90"', "name = 3", "meta.name", "string"),
    ],
)
def test_wrong_type(tmp_path: Path, old: str, new: str, key: str, fragment: str) -> None:
    expect_error(write_edited(tmp_path, (old, new)), key, fragment)


@pytest.mark.parametrize(
    ("old", "new", "key", "fragment"),
    [
        ("mass = 4500.0", "mass = -3.0", "load.mass", "must be > 0 (got -3"),
        ("mass = 9500.0", "mass = 0.0", "upper.mass", "> 0"),
        ("stiffness = 1.2e8", "stiffness = 0.0", "slewing_drive.stiffness", "> 0"),
        (
            "vertical_stiffness = 1.0e7",
            "vertical_stiffness = -1",
            "supports.vertical_stiffness",
            "",
        ),
        ("axial_stiffness = 2.4e7", "axial_stiffness = 0", "rope.axial_stiffness", "> 0"),
        ("damping = 5.0e5", "damping = -1.0", "cylinder.damping", ">= 0"),
        ("rod_com_fraction = 0.75", "rod_com_fraction = 1.2", "cylinder.rod_com_fraction", "<= 1"),
        ("gravity = 9.81", "gravity = 0", "environment.gravity", "> 0"),
        ("fem_elements = 24", "fem_elements = 19", "model.fem_elements", ">= 20"),
        ("I_y = 1.4e-3", "I_y = 0.0", "jib.sections[1].I_y", "> 0"),
        ("max_speed = 0.21", "max_speed = 0.0", "limits.max_speed", "> 0"),
        ("luffing_angle_deg = 50.0", "luffing_angle_deg = 90.0", "initial.luffing_angle_deg", "<"),
        ("luffing_angle_deg = 50.0", "luffing_angle_deg = 0", "initial.luffing_angle_deg", ">"),
        ("inertia = [1.6e4, 8.0e4, 8.5e4]", "inertia = [1e4, 1e4, 3e4]", "chassis.inertia", "tri"),
        ("inertia = [1.2e4, 2.4e4, 2.6e4]", "inertia = [1.2e4, 0, 2.6e4]", "upper.inertia[1]", ""),
    ],
)
def test_out_of_range(tmp_path: Path, old: str, new: str, key: str, fragment: str) -> None:
    expect_error(write_edited(tmp_path, (old, new)), key, fragment)


# --------------------------------------------------------------------------------------------
# Bad input: sections, angles, geometry, manoeuvre
# --------------------------------------------------------------------------------------------


def test_sections_gap(tmp_path: Path) -> None:
    path = write_edited(tmp_path, ("x_start = 6.0 ", "x_start = 6.5 "))
    expect_error(path, "jib.sections[1].x_start", "gap")


def test_sections_overlap(tmp_path: Path) -> None:
    path = write_edited(tmp_path, ("x_start = 11.0 ", "x_start = 10.0 "))
    expect_error(path, "jib.sections[2].x_start", "overlap")


def test_sections_not_reaching_length(tmp_path: Path) -> None:
    path = write_edited(tmp_path, ("x_end = 16.0 ", "x_end = 15.0 "))
    expect_error(path, "jib.sections[2].x_end", "jib.length")


def test_sections_first_not_at_hinge(tmp_path: Path) -> None:
    path = write_edited(tmp_path, ("x_start = 0.0 ", "x_start = 0.5 "))
    expect_error(path, "jib.sections[0].x_start", "must be 0")


def test_sections_within_tolerance_are_contiguous(tmp_path: Path) -> None:
    p = load_problem(write_edited(tmp_path, ("x_start = 6.0 ", "x_start = 6.0000000001 ")))
    assert p.jib.sections[1].x_start == pytest.approx(6.0)


def test_both_deg_and_rad(tmp_path: Path) -> None:
    path = write_edited(tmp_path, ("luffing_angle_deg = 50.0", "luffing_angle_deg = 50.0\nluffing_angle_rad = 0.87"))
    err = expect_error(path, "initial.luffing_angle_deg", "not both")
    assert "luffing_angle_rad" in err.reason


def test_neither_deg_nor_rad(tmp_path: Path) -> None:
    path = write_edited(tmp_path, ("slew_angle_deg = 90.0", ""))
    err = expect_error(path, "manoeuvre.slew_angle_deg", "missing")
    assert "slew_angle_rad" in err.reason


def _tip_height() -> float:
    # From the data set: CoM 1.30, upper origin z 0.90, hinge z 1.40, 16 m at 50 deg.
    return 1.30 + 0.90 + 1.40 + 16.0 * math.sin(math.radians(50.0))


def test_tip_below_load(tmp_path: Path) -> None:
    too_high = _tip_height() - 0.5 + 0.01
    path = write_edited(tmp_path, ("load_height = 2.0 ", f"load_height = {too_high!r} "))
    expect_error(path, "initial.load_height", "jib tip")


def test_tip_just_above_load_is_accepted(tmp_path: Path) -> None:
    height = _tip_height() - 0.5 - 0.01
    p = load_problem(write_edited(tmp_path, ("load_height = 2.0 ", f"load_height = {height!r} ")))
    assert p.initial.load_height == pytest.approx(height)


def test_t_end_before_duration(tmp_path: Path) -> None:
    path = write_edited(tmp_path, ("t_end = 120.0", "t_end = 10.0"))
    expect_error(path, "manoeuvre.t_end", "duration")


def test_zero_slew_needs_hold(tmp_path: Path) -> None:
    path = write_edited(tmp_path, ("slew_angle_deg = 90.0", "slew_angle_deg = 0.0"))
    expect_error(path, "manoeuvre.slew_angle_deg", "nonzero")


_FEET_START = GOOD_TEXT.index("feet = [")
FEET_BLOCK = GOOD_TEXT[_FEET_START : GOOD_TEXT.index("\n]\n", _FEET_START) + 2]


@pytest.mark.parametrize(
    "feet",
    [
        "feet = [[2.4, 2.5, -1.3], [0.0, 0.0, -1.3], [-2.4, -2.5, -1.3]]",
        "feet = [[2.4, 0, -1.3], [1, 0, -1.3], [-2.4, 0, -1.3], [0, 0, -1.0]]",
        "feet = [[1, 1, -1.3], [1, 1, -1.3], [1, 1, -1.3]]",
    ],
)
def test_collinear_feet(tmp_path: Path, feet: str) -> None:
    expect_error(write_edited(tmp_path, (FEET_BLOCK, feet)), "supports.feet", "collinear")


def test_too_few_feet(tmp_path: Path) -> None:
    path = write_edited(tmp_path, (FEET_BLOCK, "feet = [[2.4, 2.5, -1.3], [-2.4, -2.5, -1.3]]"))
    expect_error(path, "supports.feet", "at least 3")


def test_three_feet_spanning_a_triangle_are_accepted(tmp_path: Path) -> None:
    feet = "feet = [[2.4, 2.5, -1.3], [2.4, -2.5, -1.3], [-2.4, 0.0, -1.3]]"
    p = load_problem(write_edited(tmp_path, (FEET_BLOCK, feet)))
    assert len(p.supports.feet) == 3


def test_cylinder_pivots_coinciding(tmp_path: Path) -> None:
    # B (jib frame) chosen so that at psi = 50 deg it lands on A: B = R(psi)^T (A - O3).
    psi = math.radians(50.0)
    dx, dz = 1.40 - 0.80, 0.20 - 1.40
    bx = math.cos(psi) * dx + math.sin(psi) * dz
    bz = -math.sin(psi) * dx + math.cos(psi) * dz
    path = write_edited(tmp_path, ("pivot_jib = [4.50, 0.0, -0.40]", f"pivot_jib = [{bx!r}, 0.0, {bz!r}]"))
    expect_error(path, "cylinder.pivot_jib", "coincide")


def test_cylinder_pivot_out_of_plane(tmp_path: Path) -> None:
    path = write_edited(tmp_path, ("pivot_upper = [1.40, 0.0, 0.20]", "pivot_upper = [1.4, 0.1, 0.2]"))
    expect_error(path, "cylinder.pivot_upper", "y must be 0")


def test_jib_hinge_out_of_plane(tmp_path: Path) -> None:
    path = write_edited(tmp_path, ("hinge = [0.80, 0.0, 1.40]", "hinge = [0.8, -0.2, 1.4]"))
    expect_error(path, "jib.hinge", "y must be 0")


def test_csv_profile_without_path(tmp_path: Path) -> None:
    path = write_edited(tmp_path, ('profile = "cycloidal"', 'profile = "csv"'))
    expect_error(path, "manoeuvre.csv", "required")


def test_csv_path_without_csv_profile(tmp_path: Path) -> None:
    path = write_edited(tmp_path, ('# csv = "profiles/phi_w.csv"', 'csv = "x.csv"'))
    expect_error(path, "manoeuvre.csv", "only allowed")


def test_unknown_profile(tmp_path: Path) -> None:
    path = write_edited(tmp_path, ('profile = "cycloidal"', 'profile = "ramp"'))
    expect_error(path, "manoeuvre.profile", "cycloidal")


def test_dict_source_label(problem: Problem) -> None:
    data = problem_to_dict(problem)
    data["load"]["mass"] = -1.0
    with pytest.raises(ProblemError) as info:
        problem_from_dict(data)
    assert str(info.value) == "<dict>: load.mass: must be > 0 (got -1 kg)"


def test_problem_error_pickles() -> None:
    err = pickle.loads(pickle.dumps(ProblemError("f.toml", "load.mass", "must be > 0")))
    assert (err.source, err.key, err.reason) == ("f.toml", "load.mass", "must be > 0")
    assert str(err) == "f.toml: load.mass: must be > 0"
    assert isinstance(err, ValueError)


# --------------------------------------------------------------------------------------------
# with_values
# --------------------------------------------------------------------------------------------


def test_with_values_makes_new_problem(problem: Problem) -> None:
    q = with_values(problem, load__mass=2000.0, manoeuvre__duration=12.0)
    assert q is not problem
    assert q.load.mass == 2000.0
    assert q.manoeuvre.duration == 12.0
    assert problem.load.mass == 4500.0  # the original is untouched
    assert dataclasses.replace(q, load=problem.load, manoeuvre=problem.manoeuvre) == problem
    assert q.source == problem.source


def test_with_values_revalidates(problem: Problem) -> None:
    with pytest.raises(ProblemError) as info:
        with_values(problem, load__mass=-1)
    assert info.value.key == "load.mass"
    assert str(default_problem_path()) in str(info.value)
    with pytest.raises(ProblemError, match=r"manoeuvre\.t_end"):
        with_values(problem, manoeuvre__duration=130.0)


@pytest.mark.parametrize("key", ["load__weight", "payload__mass", "load", "jib__sections__7__I_y"])
def test_with_values_unknown_key(problem: Problem, key: str) -> None:
    with pytest.raises(ProblemError):
        with_values(problem, **{key: 1.0})


def test_with_values_angles_and_sections(problem: Problem) -> None:
    q = with_values(
        problem,
        initial__luffing_angle_deg=40.0,
        manoeuvre__slew_angle=-1.0,
        jib__sections__2__I_z=5.0e-4,
        limits__max_jerk=0.05,
    )
    assert q.initial.luffing_angle == pytest.approx(math.radians(40.0))
    assert q.manoeuvre.slew_angle == -1.0
    assert q.jib.sections[2].I_z == 5.0e-4
    assert q.limits.max_jerk == 0.05
    assert with_values(q, limits__max_jerk=None).limits.max_jerk is None
