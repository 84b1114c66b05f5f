"""The immutable result of a simulation: time grid, states, drive inputs and every output of the model.

Output arrays are indexed by time first: scalars (N,), vectors (N, 3), the support forces (N, 3, n_feet).
Contact modes of the load (section 2.4): 0 in the air, 1 lying still on the ground, 2 sliding.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from cranectl.model.contact_modes import MODE_NAMES
from cranectl.model.coordinates import INPUT_INDEX, INPUT_NAMES

__all__ = ["ContactEvent", "SimulationResult"]


@dataclass(frozen=True)
class ContactEvent:
    """A switch of the load's contact mode at time t (s)."""

    t: float
    before: int
    after: int

    def describe(self) -> str:
        return f"t = {self.t:.4f} s: {MODE_NAMES[self.before]} -> {MODE_NAMES[self.after]}"


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float, copy=True)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class SimulationResult:
    """A simulated motion of the crane.

    Attributes
    ----------
    t : (N,) time grid, s
    states : (N, 2n) state x = (w, w') on the grid
    inputs : (N, 6) drive inputs (phi_w rad, phi_w' rad/s, alpha_w rad, alpha_w' rad/s, l m, l' m/s)
    outputs : name -> array, the model's named outputs on the grid (SI units, see `cranectl.model.crane_model`)
    coordinate_names : names of the n generalised coordinates
    modes : (N,) contact mode of the load at each sample
    events : contact-mode switches, in time order
    slew_end : end T of the slewing motion, s (metrics of the residual motion start there)
    method : "rk4" or "cvodes"
    success : whether the run reached t_end with finite states
    status : "ok", "diverged", "too many steps", "solver error"
    message : human-readable cause when not successful
    wall_s : integration wall time, s (building the integrator excluded)
    build_s : wall time to build the integrator, s
    n_steps : integrator steps taken
    """

    t: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    outputs: Mapping[str, np.ndarray]
    coordinate_names: tuple[str, ...]
    modes: np.ndarray
    events: tuple[ContactEvent, ...]
    slew_end: float
    method: str
    success: bool
    status: str
    message: str = ""
    wall_s: float = 0.0
    build_s: float = 0.0
    n_steps: int = 0
    meta: Mapping[str, object] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", _frozen(self.t))
        object.__setattr__(self, "states", _frozen(self.states))
        object.__setattr__(self, "inputs", _frozen(self.inputs))
        modes = np.array(self.modes, dtype=np.int8, copy=True)
        modes.setflags(write=False)
        object.__setattr__(self, "modes", modes)
        object.__setattr__(self, "outputs", MappingProxyType({k: _frozen(v) for k, v in self.outputs.items()}))
        object.__setattr__(self, "meta", MappingProxyType(dict(self.meta)))

    def coordinate(self, name: str) -> np.ndarray:
        """Time history (N,) of the generalised coordinate `name`."""
        return self.states[:, self.coordinate_names.index(name)]

    def velocity(self, name: str) -> np.ndarray:
        """Time history (N,) of the velocity of coordinate `name`."""
        return self.states[:, len(self.coordinate_names) + self.coordinate_names.index(name)]

    def input(self, name: str) -> np.ndarray:
        """Time history (N,) of the drive input `name`, one of `cranectl.model.coordinates.INPUT_NAMES` (phi_w rad,
        phi_w_dot rad/s, alpha_w rad, alpha_w_dot rad/s, l m, l_dot m/s)."""
        if name not in INPUT_INDEX:
            raise KeyError(f"no drive input {name!r}; the inputs are {', '.join(INPUT_NAMES)}")
        return self.inputs[:, INPUT_INDEX[name]]
