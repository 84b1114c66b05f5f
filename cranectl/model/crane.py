"""A problem made ready to compute: its jib modes, its model (one build per structure) and its static state."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from cranectl.model.crane_model import CraneModel
from cranectl.model.modal import JibModes, Section, jib_modes
from cranectl.model.model_store import stored_model
from cranectl.model.params import Structure, structure_of
from cranectl.model.statics import StaticState, static_state
from cranectl.problem.schema import Problem

__all__ = ["Crane", "build_crane", "model_for", "problem_modes"]


@dataclass(frozen=True)
class Crane:
    """Everything computed from a problem before any motion."""

    problem: Problem
    modes: JibModes
    model: CraneModel
    static: StaticState

    def static_outputs(self) -> dict[str, np.ndarray]:
        """The model's named outputs (`OUTPUT_SHAPES`, and `support_forces` (3, n_feet)) in the static state.

        Vectors as (3,) arrays, scalars as 0-d arrays (``float(...)`` them), SI units.
        """
        s = self.static
        values = self.model.outputs(s.x, s.u, s.p)
        out = {}
        for name, value in zip(self.model.outputs.name_out(), values, strict=True):
            array = np.array(value, dtype=float)
            out[name] = array if name == "support_forces" else array.reshape(-1).squeeze()
        return out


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
    """The crane model of a structure, once per process: from the disk store (`stored_model`) or built there."""
    return stored_model(structure)


def build_crane(problem: Problem) -> Crane:
    """Modes, model and static state of a problem (raises `StaticsError` if there is no stable static state)."""
    modes = problem_modes(problem)
    model = model_for(structure_of(problem))
    return Crane(problem=problem, modes=modes, model=model, static=static_state(model, problem, modes))
