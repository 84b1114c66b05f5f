"""Direct collocation of the crane's slewing motion with a B-spline drive function as the control.

Time is normalised, t = T tau with tau in [0, 1], so the slewing time T is a parameter of the NLP and a new T,
load or rope length re-solves the same NLP. The dynamics enter in implicit form: at every collocation point the
accelerations a are variables with A_w(q) a = F(q, v, u), so no linear solve of A_w appears in the NLP.

Symbols
-------
N, d : collocation intervals and points per interval (Radau or Legendre)
c (n_c) : B-spline coefficients of phi_w(tau), rad; phi_w' = B'(tau) c / T
X_k = (q, v) : state at the start of interval k; (q_kj, v_kj, a_kj) at its collocation points
C (d+1 x d), D (d+1) : derivative and end-value weights of the Lagrange basis on [0, 1]
P = (p, T, l0, alpha_w, V_ref) : NLP parameters: model parameters, slewing time (s), cylinder command (m),
    drum command (rad), reference energy (J)
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from cranectl.drives import BSplineDrive
from cranectl.model import CraneModel

__all__ = ["CollocationOptions", "SlewTranscription", "SplineSpec", "collocation_weights", "transcribe_slew"]

SCHEMES = ("radau", "legendre")


@dataclass(frozen=True)
class CollocationOptions:
    """Transcription settings: intervals N, points per interval d, and the collocation scheme."""

    intervals: int = 100
    degree: int = 3
    scheme: str = "radau"

    def __post_init__(self) -> None:
        if self.scheme not in SCHEMES:
            raise ValueError(f"collocation scheme must be one of {SCHEMES}, got {self.scheme!r}")
        if self.intervals < 1 or not 1 <= self.degree <= 9:
            raise ValueError("collocation needs intervals >= 1 and 1 <= degree <= 9")


@dataclass(frozen=True)
class SplineSpec:
    """A clamped B-spline on the normalised time tau in [0, 1]."""

    n_coefficients: int
    degree: int

    @property
    def knots(self) -> np.ndarray:
        return np.array(BSplineDrive.clamped_knots(0.0, 1.0, self.n_coefficients, self.degree))

    def basis(self, tau: np.ndarray, derivative: int = 0) -> np.ndarray:
        return BSplineDrive.basis(self.knots, self.degree, tau, derivative)

    def derivative_coefficients(self, order: int) -> np.ndarray:
        """Matrix M: M @ c are the coefficients of d^order phi / d tau^order (bounds on them hold everywhere)."""
        return BSplineDrive.derivative_matrix(self.knots, self.degree, order)[0]

    def jerk_gram(self) -> np.ndarray:
        """Q with c^T Q c = int_0^1 (d^3 phi / d tau^3)^2 d tau (Gauss-Legendre per knot span, exact)."""
        breaks = np.unique(self.knots)
        nodes, weights = np.polynomial.legendre.leggauss(max(2, self.degree))
        q = np.zeros((self.n_coefficients, self.n_coefficients))
        for a, b in itertools.pairwise(breaks):
            tau = 0.5 * (b - a) * nodes + 0.5 * (a + b)
            m = self.basis(tau, 3)
            q += m.T @ (m * (0.5 * (b - a) * weights)[:, None])
        return q

    def drive(self, coefficients: np.ndarray, duration: float) -> BSplineDrive:
        """The drive phi_w(t) on [0, T] in physical time (s)."""
        knots = BSplineDrive.clamped_knots(0.0, duration, self.n_coefficients, self.degree)
        return BSplineDrive(knots=knots, coefficients=tuple(float(c) for c in coefficients), degree=self.degree)


def collocation_weights(degree: int, scheme: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points tau_j (d), derivative weights C (d+1 x d) and end weights D (d+1) on [0, 1]."""
    tau = np.array([0.0, *ca.collocation_points(degree, scheme)])
    c_mat = np.zeros((degree + 1, degree))
    d_vec = np.zeros(degree + 1)
    for j in range(degree + 1):
        poly = np.poly1d([1.0])
        for r in range(degree + 1):
            if r != j:
                poly *= np.poly1d([1.0, -tau[r]]) / (tau[j] - tau[r])
        d_vec[j] = poly(1.0)
        dpoly = np.polyder(poly)
        for k in range(1, degree + 1):
            c_mat[j, k - 1] = dpoly(tau[k])
    return tau[1:], c_mat, d_vec


@dataclass(frozen=True)
class SlewTranscription:
    """The NLP of a slewing motion and how to read its variables.

    Attributes
    ----------
    nlp : dict with 'x', 'p', 'f', 'g' (MX) for ca.nlpsol
    n_x, n_q : state and coordinate counts; n_c : spline coefficients
    n_w : size of the decision vector; n_g : constraints, of which the first n_dyn are dynamics (= 0)
    index_c : slice of the coefficients; index_states : (N+1, 2n) indices of the interval start states
    index_points : (N, d, 3n) indices of (q, v, a) at the collocation points
    tau_points : (N, d) normalised times of the collocation points
    limit_rows : slices of g holding the speed, acceleration and jerk coefficient bounds
    """

    nlp: dict
    spline: SplineSpec
    options: CollocationOptions
    n_x: int
    n_q: int
    n_c: int
    n_w: int
    n_g: int
    n_dyn: int
    index_c: slice
    index_states: np.ndarray
    index_points: np.ndarray
    tau_points: np.ndarray
    limit_rows: dict
    energy: ca.Function  # (x, u, p) -> E + V, J


def transcribe_slew(
    model: CraneModel,
    spline: SplineSpec,
    options: CollocationOptions,
    jerk_weight: float,
    with_jerk_limit: bool,
) -> SlewTranscription:
    """Transcribe the slewing problem: minimise the mechanical energy above the target static state at T.

    The objective is E(x_T) + V(x_T, u_T) - V_ref (J) plus jerk_weight * int phi_w'''^2 dt. V_ref is the
    potential energy of the static state at the final angle, so the objective is the energy of the residual
    oscillation of the whole crane, measured in the inertial frame.
    """
    n = model.coords.n
    nx, d, big_n = 2 * n, options.degree, options.intervals
    n_c = spline.n_coefficients
    tau_j, c_mat, d_vec = collocation_weights(d, options.scheme)

    # One interval as an SX function: collocation, implicit dynamics, continuity
    xs, xe = ca.SX.sym("xs", nx), ca.SX.sym("xe", nx)
    pts = ca.SX.sym("pts", 3 * n, d)
    uu = ca.SX.sym("u", model.n_inputs, d)
    h = ca.SX.sym("h")
    p = ca.SX.sym("p", model.params.size)
    states = [xs] + [pts[: 2 * n, j] for j in range(d)]
    res = []
    for j in range(d):
        q_j, v_j, a_j = pts[:n, j], pts[n : 2 * n, j], pts[2 * n :, j]
        slope = sum(c_mat[r, j] * states[r] for r in range(d + 1))
        res.append(slope - h * ca.vertcat(v_j, a_j))
        a_w, f_w = model.dynamics(q_j, v_j, uu[:, j], p)
        res.append(a_w @ a_j - f_w)
    res.append(xe - sum(d_vec[r] * states[r] for r in range(d + 1)))
    interval = ca.Function("interval", [xs, pts, xe, uu, h, p], [ca.vertcat(*res)])
    mapped = interval.map(big_n, "serial")

    # Decision vector: c, then per interval its start state and points, then the final state
    w_c = ca.MX.sym("c", n_c)
    w_x = ca.MX.sym("X", nx, big_n + 1)
    w_pts = ca.MX.sym("Z", 3 * n, d * big_n)
    w = ca.vertcat(w_c, ca.vec(w_x), ca.vec(w_pts))
    n_w = w.numel()
    idx = np.arange(n_w)
    index_c = slice(0, n_c)
    index_states = idx[n_c : n_c + nx * (big_n + 1)].reshape(big_n + 1, nx)
    index_points = idx[n_c + nx * (big_n + 1) :].reshape(d * big_n, 3 * n).reshape(big_n, d, 3 * n)

    n_p = model.params.size
    par = ca.MX.sym("P", n_p + 4)
    p_mx, duration, l0, alpha_w, v_ref = par[:n_p], par[n_p], par[n_p + 1], par[n_p + 2], par[n_p + 3]

    tau_points = (np.arange(big_n)[:, None] + tau_j[None, :]) / big_n
    b0 = spline.basis(tau_points.ravel(), 0)
    b1 = spline.basis(tau_points.ravel(), 1)
    phi_w = ca.mtimes(ca.DM(b0), w_c)
    phi_w_dot = ca.mtimes(ca.DM(b1), w_c) / duration
    ones = ca.DM.ones(1, big_n * d)
    u_all = ca.vertcat(phi_w.T, phi_w_dot.T, alpha_w * ones, 0 * ones, l0 * ones, 0 * ones)

    # map hands interval k the columns k d .. k d + d - 1 of the points and inputs
    g_dyn = ca.vec(mapped(w_x[:, :-1], w_pts, w_x[:, 1:], u_all, duration / big_n, p_mx))

    # Drive limits on the derivative coefficients: they bound the derivative over the whole of [0, T]
    m1, m2 = spline.derivative_coefficients(1), spline.derivative_coefficients(2)
    g_lim = [ca.mtimes(ca.DM(m1), w_c) / duration, ca.mtimes(ca.DM(m2), w_c) / duration**2]
    rows, k = {}, g_dyn.numel()
    for name, expr in zip(("speed", "acceleration"), g_lim, strict=True):
        rows[name] = slice(k, k + expr.numel())
        k += expr.numel()
    if with_jerk_limit:
        m3 = spline.derivative_coefficients(3)
        g_lim.append(ca.mtimes(ca.DM(m3), w_c) / duration**3)
        rows["jerk"] = slice(k, k + m3.shape[0])
        k += m3.shape[0]
    g = ca.vertcat(g_dyn, *g_lim)

    # Objective: residual energy at T (inertial frame) and the jerk regulariser
    xs_e, us_e, ps_e = ca.SX.sym("x", nx), ca.SX.sym("u", model.n_inputs), ca.SX.sym("p", n_p)
    out = model.outputs(xs_e, us_e, ps_e)
    names = model.outputs.name_out()
    total = out[names.index("kinetic_energy")] + out[names.index("potential_energy")]
    energy = ca.Function("energy", [xs_e, us_e, ps_e], [total], ["x", "u", "p"], ["energy"])
    u_end = ca.vertcat(w_c[-1], 0, alpha_w, 0, l0, 0)
    jerk = ca.bilin(ca.DM(spline.jerk_gram()), w_c, w_c) / duration**5
    f = energy(w_x[:, -1], u_end, p_mx) - v_ref + jerk_weight * jerk

    return SlewTranscription(
        nlp={"x": w, "p": par, "f": f, "g": g},
        spline=spline,
        options=options,
        n_x=nx,
        n_q=n,
        n_c=n_c,
        n_w=n_w,
        n_g=g.numel(),
        n_dyn=g_dyn.numel(),
        index_c=index_c,
        index_states=index_states,
        index_points=index_points,
        tau_points=tau_points,
        limit_rows=rows,
        energy=energy,
    )

