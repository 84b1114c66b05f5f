"""The load on the ground (section 2.4): the three contact modes, their equations and switching events.

The load is a particle with inertial coordinates, so its block of A_w is m_L I and uncoupled from the rest:
each mode only replaces the load's three equations, the crane's equations are the same in every mode.

Symbols
-------
S = (S_x, S_y, S_z) : rope force on the load, N
R_z = m_L g - S_z : normal reaction of the ground when the load rests on it, N
mu : Coulomb friction coefficient (-); z_g : height of the ground plane, m
Modes: AIR (R_z <= 0 or above the ground: 3 DOF), STICK (R_z > 0 and |S_xy| < mu R_z: 0 DOF),
SLIDE (R_z > 0 and |S_xy| >= mu R_z: 2 DOF, friction mu R_z against the sliding velocity).

Event functions (each mode watches the ones that can end it; a sign change from + to - triggers):
touchdown = z_L - z_g (AIR), lift = R_z (STICK, SLIDE), grip = mu R_z - |S_xy| (STICK),
moving = |v_xy| - v_stop (SLIDE).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from cranectl.model.contact_modes import AIR, MODE_NAMES, SLIDE, STICK
from cranectl.model.crane_model import CraneModel

__all__ = [
    "AIR",
    "EVENT_NAMES",
    "MODE_NAMES",
    "SLIDE",
    "STICK",
    "V_STOP",
    "ContactFunctions",
    "apply_switch",
    "contact_functions",
    "impact",
    "initial_mode",
    "mode_after",
    "touchdown_values",
]

EVENT_NAMES = ("touchdown", "lift", "grip", "moving")
WATCHED = {AIR: ("touchdown",), STICK: ("lift", "grip"), SLIDE: ("lift", "moving")}
V_STOP = 1e-4  # m/s: a sliding load slower than this is caught by static friction if it can hold it


@dataclass(frozen=True)
class ContactFunctions:
    """ODEs of the three modes and the event functions, all (x, u, p) -> ..."""

    ode: dict[int, ca.Function]
    events: ca.Function  # (x, u, p) -> (4,) in the order of EVENT_NAMES
    deceleration: ca.Function  # (x, u, p) -> slowing-down rate of a sliding load along its velocity, m/s^2


def contact_functions(model: CraneModel) -> ContactFunctions:
    """Build the mode ODEs and event functions of a crane model."""
    n = model.coords.n
    load = model.coords.load
    par_idx = model.params.index
    x = ca.MX.sym("x", 2 * n)
    u = ca.MX.sym("u", model.n_inputs)
    p = ca.MX.sym("p", model.params.size)
    m_l, g = p[par_idx("m_L")], p[par_idx("g")]
    mu = p[par_idx("mu")]
    xdot_air = model.ode(x, u, p)
    # The load block of A_w is m_L I, so the rope's pull on the load is m_L (a_L + g e_z): the "load_force"
    # output, without the linear solve of the ODE (the events are evaluated at every output sample).
    xs, us, ps = (ca.SX.sym(name, f.size1()) for name, f in zip("xup", (x, u, p), strict=True))
    pull_sx = model.outputs(x=xs, u=us, p=ps)["load_force"]
    rope = ca.Function("load_force", [xs, us, ps], [pull_sx])(x, u, p)
    r_z = m_l * g - rope[2]
    v_xy = x[n + load.start : n + load.start + 2]
    speed = ca.norm_2(v_xy)
    pull = rope[:2]

    xdot_stick = ca.MX(xdot_air)
    xdot_stick[load.start : load.stop] = 0
    xdot_stick[n + load.start : n + load.stop] = 0

    # Friction opposes the sliding velocity; from rest it opposes the pull that started the slide.
    direction = ca.if_else(speed > 1e-9, v_xy / ca.fmax(speed, 1e-300), pull / ca.fmax(ca.norm_2(pull), 1e-300))
    acc_slide = (pull - mu * r_z * direction) / m_l
    xdot_slide = ca.MX(xdot_air)
    xdot_slide[load.start + 2] = 0
    xdot_slide[n + load.start : n + load.start + 2] = acc_slide
    xdot_slide[n + load.start + 2] = 0

    args, names = [x, u, p], ["x", "u", "p"]
    # In the air the load is free: the mode ODE is the model's own. A wrapper around it would cost CVODES a
    # third more per Jacobian (MX's chain rule through the call; 95 against 72 ms of a reference run, measured).
    odes = {AIR: model.ode}
    for mode, label, expr in ((STICK, "stick", xdot_stick), (SLIDE, "slide", xdot_slide)):
        odes[mode] = ca.Function(f"crane_ode_{label}", args, [expr], names, ["xdot"])
    z_load = x[load.start + 2]
    events = ca.Function(
        "contact_events",
        args,
        [ca.vertcat(z_load - p[par_idx("z_g")], r_z, mu * r_z - ca.norm_2(pull), speed - V_STOP)],
        names,
        ["events"],
    ).expand()  # no linear solve in it: as SX, the VM evaluates it at every output sample in a few microseconds
    along = v_xy / ca.fmax(speed, 1e-300)
    deceleration = ca.Function(
        "slide_deceleration", args, [(mu * r_z - ca.dot(pull, along)) / m_l], names, ["deceleration"]
    ).expand()
    return ContactFunctions(ode=odes, events=events, deceleration=deceleration)


def touchdown_values(states: np.ndarray, model: CraneModel, p: np.ndarray) -> np.ndarray:
    """The touchdown event of `ContactFunctions.events`, z_L - z_g (m), at many states (k, 2n) at once in NumPy.

    In the air it is the only watched event; mapped over 1,000 output samples, a CasADi call costs about 3 ms
    whatever it computes, and the full event Function 5 ms (measured).
    """
    return states[:, model.coords.load.start + 2] - float(p[model.params.index("z_g")][0])


def initial_mode(events: np.ndarray, tol: float = 1e-9) -> int:
    """Contact mode of a state from its event values (touchdown, lift, grip, moving)."""
    touchdown, lift, grip, _ = events
    if touchdown > tol or lift <= 0:
        return AIR
    return STICK if grip > 0 else SLIDE


def mode_after(mode: int, event: str, events: np.ndarray) -> int:
    """The mode that follows `event` in `mode`, given the event values at the switching state."""
    _, lift, grip, moving = events
    if event == "touchdown":  # events of the state after the impact
        if lift <= 0:
            return AIR
        return STICK if (moving <= 0 and grip > 0) else SLIDE
    if event == "lift":
        return AIR
    if event == "grip":
        return SLIDE
    if event == "moving":
        return STICK if grip > 0 else SLIDE
    raise ValueError(f"unknown contact event {event!r}")


def impact(x: np.ndarray, n: int, load: slice, z_g: float) -> np.ndarray:
    """State just after the load hits the ground: on the plane, its vertical velocity lost (inelastic)."""
    x = np.array(x, dtype=float, copy=True)
    x[load.start + 2] = z_g
    x[n + load.start + 2] = 0.0
    return x


def apply_switch(x: np.ndarray, n: int, load: slice, after: int) -> np.ndarray:
    """State on entering mode `after`: a load caught by static friction stops."""
    x = np.array(x, dtype=float, copy=True)
    if after == STICK:
        x[n + load.start : n + load.stop] = 0.0
    return x
