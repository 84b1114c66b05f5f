"""The crane of section 2 of the paper as named CasADi Functions of (state, drive inputs, parameters).

Coordinates w (eq. 2.17; n = 12 + m_y + m_z)
-------------------------------------------
x_01, y_01, z_01 : chassis centre of mass in 0XYZ, m
phi_x1, phi_y1, phi_z1 : chassis Cardan angles (z-y-x), rad
phi : slewing angle of the upper structure, rad
psi : luffing angle of the jib above the X_2Y_2 plane, rad
eta_y1..eta_ym_y, eta_z1..eta_zm_z : modal coordinates of the jib deflections u_y4, u_z4 (eq. 2.6), kg^0.5 m
alpha : hoist drum angle, rad (positive winds rope in)
x_L, y_L, z_L : load position in 0XYZ, m

Drive inputs u = (phi_w, phi_w', alpha_w, alpha_w', l, l'): commanded slewing angle (rad) and rate, commanded drum
angle and rate, commanded (unstressed) cylinder length (m) and rate. State x = (w, w').

Energies (section 2): kinetic energy of the chassis, upper structure and rigid jib part from their homogeneous
transformations, E = 1/2 tr(B' J-hat B'^T) (eq. 2.3); of the flexible jib from r = B_03 (x, S_y eta_y, S_z eta_z)
(eq. 2.7) with the modal inertia integrals; of the two cylinder masses, the drum and the load as particles.
They enter as mass elements of `cranectl.model.lagrange` (A_w = sum J^T M J), the same equations as differentiating
E twice with half the operations.
Potential energy: gravity of every mass (eqs. 2.4, 2.9, 2.11), the 12 support springs (2.4), jib bending (2.10),
cylinder (2.12), rope (2.13), slewing and hoist drives (2.14, 2.15). Dissipation: supports, cylinder, drives.
The rope is limp and unilateral: its spring acts only when stretched, and its damping force is a non-potential
generalised force that never makes the total rope force compressive.

Rope: l_u = l_u0 - r_d alpha (unstretched working length W-G-L), c_l = EA / l_u, b_l = d_l / l_u, stretch
Delta_l = |G - W| + |L - G| - l_u. Rope force S = c_l max(Delta_l, 0) + damping part; eta = S / (m_L g) (eq. 4.1).
Cylinder: Delta_s = |AB| - l, force S_s = -(c_S Delta_s + b_S Delta_s') (compression positive),
eta_s = S_s / S_s_ref (eq. 4.2).

The load's coordinates are inertial, so its block of A_w is m_L I and uncoupled (eq. 2.17): the ground-contact
modes of section 2.4 only replace the load's three equations (see `cranectl.model.contact`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import casadi as ca

from cranectl.model.coordinates import INPUT_INDEX, INPUT_NAMES, OUTPUT_SHAPES, CoordinateLayout, input_indices
from cranectl.model.derived import DerivedCache
from cranectl.model.params import ParameterLayout, Structure

if TYPE_CHECKING:
    from cranectl.model import energies as en

# The names of `coordinates` are re-exported: the model's vocabulary with the model
__all__ = [
    "INPUT_INDEX",
    "INPUT_NAMES",
    "OUTPUT_SHAPES",
    "CoordinateLayout",
    "CraneModel",
    "build_model",
    "input_indices",
]


@dataclass(frozen=True)
class CraneModel:
    """The crane as named, pure CasADi Functions; parameters are the symbolic input p.

    Attributes
    ----------
    structure : Structure
    coords : CoordinateLayout
    params : ParameterLayout
    dynamics : ca.Function
        (q, qd, u, p) -> (A, F): mass matrix and right-hand side of A_w w'' = F.
    residual : ca.Function
        (q, qd, qdd, u, p) -> (r): A_w w'' - F for a given w'', without forming A_w (for the collocation).
    ode : ca.Function
        (x, u, p) -> (xdot): x = (w, w'), solved by a symbolic sparse LDL^T of A_w.
    outputs : ca.Function
        (x, u, p) -> the named outputs of `OUTPUT_SHAPES`; `support_forces` (3 x n_feet) on the chassis, N.
    build_s : float
        Wall time of the symbolic build, s.
    derived : DerivedCache
        What is built from this model and kept with it (compiled copies, solvers, integrators); a copy made by
        `dataclasses.replace` starts with an empty one.
    """

    structure: Structure
    coords: CoordinateLayout
    params: ParameterLayout = field(repr=False)
    dynamics: ca.Function = field(repr=False)
    residual: ca.Function = field(repr=False)
    ode: ca.Function = field(repr=False)
    outputs: ca.Function = field(repr=False)
    build_s: float = 0.0
    derived: DerivedCache = field(default_factory=DerivedCache, init=False, repr=False, compare=False)

    @property
    def n_states(self) -> int:
        return 2 * self.coords.n

    @property
    def n_inputs(self) -> int:
        return len(INPUT_NAMES)

    def named_outputs(self, x: Any, u: Any, p: Any) -> dict[str, Any]:
        """Every output of `outputs` at (x, u, p), by name (numbers as DM, or symbolic)."""
        return self.outputs(x=x, u=u, p=p)

    def output(self, name: str, x: Any, u: Any, p: Any) -> Any:
        """The output `name` (see `OUTPUT_SHAPES`; or "support_forces") at (x, u, p)."""
        return self.named_outputs(x, u, p)[name]


def build_model(structure: Structure) -> CraneModel:
    """Build the crane's Functions for one structure (feet, jib modes); every value stays in p.

    Parameters
    ----------
    structure : Structure

    Returns
    -------
    CraneModel
    """
    # the derivation's modules only here: a model loaded from the store (`cranectl.model.model_store`) needs none
    # of them (10-20 ms of every command's start-up)
    from cranectl.model import energies as en
    from cranectl.model.lagrange import equations_of_motion

    t_start = time.perf_counter()
    sym = en.Symbols.of(structure)
    q, qd, u = sym.q, sym.qd, sym.u
    frames = en.frames(sym)
    pivots = en.cylinder_pivots(sym, frames)
    inertia, j2, j3 = en.inertia(sym, frames, pivots)
    gravity = en.gravity(sym, frames, pivots, j2, j3)
    v_support, d_support, support_forces = en.supports(sym, frames)
    v_jib = en.jib_bending(sym)
    v_drives, d_drives = en.drives(sym)
    cyl = en.cylinder(sym, pivots)
    rope = en.rope(sym, frames)
    potential = gravity + v_support + v_jib + v_drives + cyl.potential + rope.potential
    dissipation = d_support + d_drives + cyl.dissipation
    eom = equations_of_motion(q, qd, inertia, potential, dissipation, rope.generalised_force, inputs=[u])

    dynamics = ca.Function(
        "crane_dynamics",
        [q, qd, u, sym.p],
        [eom.mass_matrix, eom.rhs],
        ["q", "qd", "u", "p"],
        ["A", "F"],
    )
    residual = ca.Function(
        "crane_residual",
        [q, qd, eom.qdd, u, sym.p],
        [eom.residual],
        ["q", "qd", "qdd", "u", "p"],
        ["r"],
    )
    outputs = _outputs_function(sym, rope, cyl, eom.kinetic, potential, support_forces)
    # A symbolic LDL^T on A_w's sparsity (AMD order; no pivoting needed, A_w is positive definite): the ODE is
    # straight-line SX code, cheaper in the VM and in C than a numeric factorisation called from MX
    diag, upper, order = ca.ldl(eom.mass_matrix, True)
    ode = ca.Function(
        "crane_ode",
        [ca.vertcat(q, qd), u, sym.p],
        [ca.vertcat(qd, ca.ldl_solve(eom.rhs, diag, upper, order))],
        ["x", "u", "p"],
        ["xdot"],
    )
    return CraneModel(
        structure=structure,
        coords=sym.coords,
        params=sym.layout,
        dynamics=dynamics,
        residual=residual,
        ode=ode,
        outputs=outputs,
        build_s=time.perf_counter() - t_start,
    )


def _outputs_function(
    sym: en.Symbols, rope: en.Rope, cyl: en.Cylinder, kinetic: ca.SX, potential: ca.SX, support_forces: list[ca.SX]
) -> ca.Function:
    """(x, u, p) -> the named outputs of `OUTPUT_SHAPES`, then `support_forces` (3 x n_feet)."""
    q, par = sym.q, sym.par
    r_load = q[sym.coords.load]
    # load_force: rope force on the load (N), what the contact modes need besides gravity
    unit = (r_load - rope.tip) / rope.l_gl
    out_exprs = {
        "load": r_load,
        "tip": rope.tip,
        "drum": rope.drum,
        "chassis_position": q[sym.coords.chassis_position],
        "chassis_angles": q[sym.coords.chassis_angles],
        "phi": sym.coordinate("phi"),
        "psi": sym.coordinate("psi"),
        "alpha": sym.coordinate("alpha"),
        "rope_length": rope.l_wg + rope.l_gl,
        "rope_free_length": rope.l_gl,
        "rope_unstretched": rope.l_u,
        "rope_stretch": rope.stretch,
        "rope_force": rope.force,
        "eta": rope.force / (par["m_L"] * par["g"]),
        "cylinder_length": cyl.length,
        "cylinder_force": cyl.force,
        "eta_s": cyl.force / par["S_s_ref"],
        "load_force": -rope.force * unit,
        "kinetic_energy": kinetic,
        "potential_energy": potential,
    }
    names = list(OUTPUT_SHAPES)
    exprs = [out_exprs[k] for k in names]
    exprs.append(ca.horzcat(*support_forces))
    x = ca.vertcat(q, sym.qd)
    return ca.Function("crane_outputs", [x, sym.u, sym.p], exprs, ["x", "u", "p"], [*names, "support_forces"])
