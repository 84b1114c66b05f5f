"""A problem made ready to compute: its jib modes, its model (one build per structure) and its static state."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from cranectl.drives import Cycloidal, Drive, Hold, SampledDrive, Trapezoid
from cranectl.modal import JibModes, Section, jib_modes
from cranectl.model import CraneModel, build_model
from cranectl.params import Structure, structure_of
from cranectl.problem import Problem
from cranectl.profile_csv import read_profile_csv
from cranectl.simulate import DriveSet
from cranectl.statics import StaticState, static_state

__all__ = ["Crane", "build_crane", "manoeuvre_drives", "model_for", "problem_modes", "shifted"]


@dataclass(frozen=True)
class Crane:
    """Everything computed from a problem before any motion."""

    problem: Problem
    modes: JibModes
    model: CraneModel
    static: StaticState


def problem_modes(problem: Problem) -> JibModes:
    """Jib modes of a problem's jib (FEM with `model.fem_elements` elements)."""
    jib = problem.jib
    sections = [Section(s.x_start, s.x_end, s.mass_per_length, s.I_y, s.I_z) for s in jib.sections]
    return jib_modes(
        jib.length,
        jib.youngs_modulus,
        sections,
        jib.head_mass,
        problem.model.fem_elements,
        problem.model.modes_y,
        problem.model.modes_z,
    )


@functools.lru_cache(maxsize=16)
def model_for(structure: Structure) -> CraneModel:
    """The crane model of a structure, built once per process."""
    return build_model(structure)


def build_crane(problem: Problem) -> Crane:
    """Modes, model and static state of a problem (raises `StaticsError` if there is no stable static state)."""
    modes = problem_modes(problem)
    model = model_for(structure_of(problem))
    return Crane(problem=problem, modes=modes, model=model, static=static_state(model, problem, modes))


@dataclass(frozen=True)
class _Shifted:
    """A drive plus a constant offset (a profile given as an angle change, started from the initial angle)."""

    base: Drive
    offset: float

    def expr(self, t: ca.SX | ca.MX) -> tuple[ca.SX | ca.MX, ca.SX | ca.MX]:
        value, rate = self.base.expr(t)
        return value + self.offset, rate

    def evaluate(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        value, d1, d2 = self.base.evaluate(t)
        return value + self.offset, d1, d2

    @property
    def end_time(self) -> float:
        return self.base.end_time


def shifted(drive: Drive, offset: float) -> Drive:
    """`drive` + offset (rad or m)."""
    return drive if offset == 0 else _Shifted(drive, offset)


def manoeuvre_drives(problem: Problem, profile: Drive | None = None) -> DriveSet:
    """The drive functions of a problem's manoeuvre.

    Parameters
    ----------
    problem : Problem
    profile : Drive, optional
        A slewing profile phi_w(t) to use instead of the manoeuvre's own (absolute angle, rad).
    """
    man, phi0 = problem.manoeuvre, problem.initial.slewing_angle
    if profile is None:
        if man.profile == "hold":
            profile = Hold(phi0)
        elif man.profile == "cycloidal":
            profile = Cycloidal(amplitude=man.slew_angle, duration=man.duration, start=phi0)
        elif man.profile == "trapezoid":
            profile = Trapezoid(
                amplitude=man.slew_angle,
                duration=man.duration,
                max_speed=problem.limits.max_speed,
                max_acceleration=problem.limits.max_acceleration,
                start=phi0,
            )
        elif man.profile == "csv":
            if man.csv is None:
                raise ValueError("manoeuvre.csv: the csv profile needs a path")
            profile = read_profile_csv(man.csv)
        else:  # pragma: no cover - the loader rejects other names
            raise ValueError(f"unknown profile {man.profile!r}")
    # a profile that needs longer than T (a shaped baseline under tight limits) ends the slew at its own end
    slew_end = profile.end_time if isinstance(profile, SampledDrive) else max(man.duration, profile.end_time)
    return DriveSet(slew=profile, slew_end=slew_end)
