"""Lagrange's equations of the second kind, by CasADi's automatic differentiation.

For generalised coordinates q (n), velocities q' (n), kinetic energy E(q, q'), potential energy V(q, u),
dissipation function D(q, q', u) and non-potential generalised forces Q(q, q', u), eq. (2.1) of the paper,

    d/dt dE/dq' - dE/dq + dV/dq + dD/dq' = Q,

is brought to the form A_w(q) q'' = F(q, q', u) of eq. (2.16) with

    A_w = d2E/dq'2,
    F   = Q - dV/dq - dD/dq' + dE/dq - (d2E/dq' dq) q'.

The kinetic energy must not depend on the time-varying inputs u (scleronomic kinematics): the drives of the crane
act through spring-dampers, so its kinetic energy is a function of (q, q') only. This module knows nothing of cranes.

Symbols
-------
q, qd : generalised coordinates and velocities (SX column vectors)
E, V, D : kinetic energy (J), potential energy (J), dissipation function (W)
Q : non-potential generalised forces (N or N m, dual to q)
A_w, F : mass matrix and right-hand side of A_w q'' = F
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca

__all__ = ["EquationsOfMotion", "equations_of_motion"]


@dataclass(frozen=True)
class EquationsOfMotion:
    """Symbolic equations of motion A_w(q) q'' = F(q, q', u).

    Attributes
    ----------
    q, qd : ca.SX
        Coordinates and velocities the equations were derived for.
    mass_matrix : ca.SX
        A_w (n x n), symmetric; depends on q (and parameters) only.
    rhs : ca.SX
        F (n), generalised forces less the velocity-dependent inertia terms.
    """

    q: ca.SX
    qd: ca.SX
    mass_matrix: ca.SX
    rhs: ca.SX


def equations_of_motion(
    q: ca.SX,
    qd: ca.SX,
    kinetic: ca.SX,
    potential: ca.SX,
    dissipation: ca.SX | float = 0.0,
    forces: ca.SX | None = None,
    inputs: Sequence[ca.SX] = (),
) -> EquationsOfMotion:
    """Derive A_w and F from the energies by automatic differentiation.

    Parameters
    ----------
    q, qd : ca.SX
        Column vectors of the n coordinates and their velocities (pure symbols).
    kinetic : ca.SX
        Kinetic energy E(q, qd), J.
    potential : ca.SX
        Potential energy V(q, u), J.
    dissipation : ca.SX or float
        Rayleigh dissipation function D(q, qd, u), W.
    forces : ca.SX, optional
        Non-potential generalised forces Q (n), dual to q.
    inputs : sequence of ca.SX
        Time-varying input symbols; the kinetic energy must not depend on them.

    Returns
    -------
    EquationsOfMotion
    """
    if not (q.is_column() and qd.is_column() and q.numel() == qd.numel()):
        raise ValueError("q and qd must be column vectors of equal length")
    if not (q.is_valid_input() and qd.is_valid_input()):
        raise ValueError("q and qd must be purely symbolic")
    for name, expr in (("kinetic", kinetic), ("potential", potential)):
        if not ca.SX(expr).is_scalar():
            raise ValueError(f"{name} energy must be a scalar expression")
    for u in inputs:
        if ca.depends_on(ca.SX(kinetic), u):
            raise ValueError(
                "the kinetic energy depends on a time-varying input: the Lagrange form used here assumes "
                "scleronomic kinematics; drive such coordinates through spring-dampers instead"
            )
    n = q.numel()
    forces = ca.SX.zeros(n) if forces is None else ca.SX(forces)
    if forces.shape != (n, 1):
        raise ValueError(f"forces must have shape ({n}, 1), got {forces.shape}")

    momentum = ca.gradient(kinetic, qd)
    mass_matrix = ca.jacobian(momentum, qd)
    rhs = (
        forces
        - ca.gradient(potential, q)
        - ca.gradient(ca.SX(dissipation), qd)
        + ca.gradient(kinetic, q)
        - ca.jtimes(momentum, q, qd)
    )
    return EquationsOfMotion(q=q, qd=qd, mass_matrix=ca.densify(mass_matrix), rhs=rhs)
