"""Direct collocation of the crane's slewing motion with a B-spline drive function as the control.

Time is normalised, t = T tau with tau in [0, 1], so the slewing time T is a parameter of the NLP and a new T,
load or rope length re-solves the same NLP. The dynamics enter in implicit form, A_w(q) a = F(q, v, u) at every
collocation point with a the derivative of the collocation polynomial of v, so no linear solve of A_w appears in
the NLP. The states at the nodes are the variables (Radau: the last point is the next interval's start).

Symbols
-------
N, d : collocation intervals and points per interval (Radau or Legendre)
c (n_c) : B-spline coefficients of phi_w(tau), rad; phi_w' = B'(tau) c / T
X_k = (q, v) : state at the start of interval k; (q_kj, v_kj) at its collocation points
C (d+1 x d), D (d+1) : derivative and end-value weights of the Lagrange basis on [0, 1]
P = (p, T, l0, alpha_w, V_ref, s) : NLP parameters: model parameters, slewing time (s), cylinder command (m),
    drum command (rad), reference energy (J), row scales of the dynamics residual (1/kg, 1/(kg m^2))
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from cranectl.drives import BSplineDrive
from cranectl.model import CraneModel

__all__ = [
    "CollocationOptions",
    "PointFunctions",
    "SlewTranscription",
    "SplineSpec",
    "collocation_weights",
    "transcribe_slew",
]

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


def _sparse(rows: list, cols: list, vals: list, n_rows: int, n_cols: int) -> ca.DM:
    r, c, v = (np.concatenate(a) for a in (rows, cols, vals))
    keep = v != 0
    return ca.DM.triplet(r[keep].tolist(), c[keep].tolist(), v[keep].tolist(), n_rows, n_cols)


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
class PointFunctions:
    """The only nonlinear part of the NLP: the scaled dynamics residual at one collocation point.

    With z = (q, v, v^tau, phi_w, phi_w^tau) (^tau: derivative in the normalised time tau = t / T) and
    P = (p, T, alpha_w, l0, s), the residual is r = s * (A_w(q) v^tau / T - F(q, v, u)) with
    u = (phi_w, phi_w^tau / T, alpha_w, 0, l0, 0); s (n) scales each row to acceleration units. Everything else
    in the NLP is linear in its variables, so these three Functions (or compiled copies with the same
    signatures) give its whole Jacobian and Hessian.
    """

    residual: ca.Function  # (z, P) -> r
    jacobian: ca.Function  # (z, P) -> dr/dz (n x nz)
    hessian: ca.Function  # (z, P, lam) -> d^2 (lam . r) / dz^2 (nz x nz, symmetric)

    @staticmethod
    def of(model: CraneModel) -> PointFunctions:
        n, n_p = model.coords.n, model.params.size
        z, par, lam = ca.SX.sym("z", 3 * n + 2), ca.SX.sym("P", n_p + 3 + n), ca.SX.sym("lam", n)
        p, duration, alpha_w, l0, scale = par[:n_p], par[n_p], par[n_p + 1], par[n_p + 2], par[n_p + 3 :]
        q, v, a = z[:n], z[n : 2 * n], z[2 * n : 3 * n] / duration
        u = ca.vertcat(z[3 * n], z[3 * n + 1] / duration, alpha_w, 0, l0, 0)
        a_w, f_w = model.dynamics(q, v, u, p)
        r = scale * (a_w @ a - f_w)
        hess = ca.hessian(ca.dot(lam, r), z)[0]
        return PointFunctions(
            residual=ca.Function("colloc_residual", [z, par], [r], ["z", "P"], ["r"]),
            jacobian=ca.Function("colloc_jacobian", [z, par], [ca.jacobian(r, z)], ["z", "P"], ["J"]),
            hessian=ca.Function("colloc_hessian", [z, par, lam], [hess], ["z", "P", "lam"], ["H"]),
        )


@dataclass(frozen=True)
class SlewTranscription:
    """The NLP of a slewing motion and how to read its variables.

    Attributes
    ----------
    nlp : dict with 'x', 'p', 'f', 'g' (MX) for ca.nlpsol
    derivatives : nlpsol options 'jac_g' and 'hess_lag': the exact Jacobian and Hessian assembled from the
        per-point Functions (an order of magnitude cheaper than AD through the whole NLP graph)
    n_x, n_q : state and coordinate counts; n_c : spline coefficients
    n_w : size of the decision vector; n_g : constraints, of which the first n_eq are equalities (= 0)
    index_c : slice of the coefficients; index_states : (N+1, 2n) indices of the interval start states
    index_nodes : (N, d + 1, 2n) indices of the states at each interval's start and collocation points
    tau_points : (N, d) normalised times of the collocation points
    limit_rows : slices of g holding the speed, acceleration and jerk coefficient bounds
    n_params : size of the model's p; the NLP's parameters are P = (p, T, l0, alpha_w, V_ref, s)
    """

    nlp: dict
    derivatives: dict
    spline: SplineSpec
    options: CollocationOptions
    n_x: int
    n_q: int
    n_c: int
    n_w: int
    n_g: int
    n_eq: int
    index_c: slice
    index_states: np.ndarray
    index_nodes: np.ndarray
    tau_points: np.ndarray
    limit_rows: dict
    energy: ca.Function  # (x, u, p) -> E + V, J
    n_params: int


def transcribe_slew(
    model: CraneModel,
    spline: SplineSpec,
    options: CollocationOptions,
    jerk_weight: float,
    with_jerk_limit: bool,
    point: PointFunctions | None = None,
) -> SlewTranscription:
    """Transcribe the slewing problem: minimise the mechanical energy above the target static state at T.

    The objective is E(x_T) + V(x_T, u_T) - V_ref (J) plus jerk_weight * int (d^3 phi_w / dt^3)^2 dt. V_ref is
    the potential energy of the static state at the final angle, so the objective is the energy of the residual
    oscillation of the whole crane, measured in the inertial frame.

    Parameters
    ----------
    point : PointFunctions, optional
        The per-point residual and its derivatives (e.g. compiled); default `PointFunctions.of(model)`.
    """
    point = point or PointFunctions.of(model)
    n = model.coords.n
    nx, d, big_n = 2 * n, options.degree, options.intervals
    n_pts, nz = big_n * d, 3 * n + 2
    n_c = spline.n_coefficients
    tau_j, c_mat, d_vec = collocation_weights(d, options.scheme)

    # Decision vector: c, the interval start states X_k, the states at the collocation points inside each
    # interval. Radau's last point is the interval's end, so there it is X_{k+1} and no continuity row is needed.
    radau = options.scheme == "radau"
    inner = d - 1 if radau else d
    w_c = ca.MX.sym("c", n_c)
    w_x = ca.MX.sym("X", nx, big_n + 1)
    w_pts = ca.MX.sym("Z", nx, big_n * inner)
    w = ca.vertcat(w_c, ca.vec(w_x), ca.vec(w_pts))
    n_w = w.numel()
    idx = np.arange(n_w)
    index_c = slice(0, n_c)
    index_states = idx[n_c : n_c + nx * (big_n + 1)].reshape(big_n + 1, nx)
    inner_idx = idx[n_c + nx * (big_n + 1) :].reshape(big_n, inner, nx)
    # index_nodes (N, d + 1, 2n): the states at each interval's start and at its d collocation points
    index_nodes = np.concatenate([index_states[:-1, None, :], inner_idx], axis=1)
    if radau:
        index_nodes = np.concatenate([index_nodes, index_states[1:, None, :]], axis=1)

    n_p = model.params.size
    par = ca.MX.sym("P", n_p + 4 + n)
    p_mx, duration, l0, alpha_w, v_ref = par[:n_p], par[n_p], par[n_p + 1], par[n_p + 2], par[n_p + 3]
    point_par = ca.vertcat(p_mx, duration, alpha_w, l0, par[n_p + 4 :])

    # Every node quantity is linear in w: node states by selection, the tau-derivative of the collocation
    # polynomial by C, the drive and its tau-derivative by the spline basis: z_k = E_k w; the slopes of q: K w
    tau_points = (np.arange(big_n)[:, None] + tau_j[None, :]) / big_n
    b0 = spline.basis(tau_points.ravel(), 0)
    b1 = spline.basis(tau_points.ravel(), 1)
    rows_e: list[np.ndarray] = []
    cols_e: list[np.ndarray] = []
    vals_e: list[np.ndarray] = []
    rows_k: list[np.ndarray] = []
    cols_k: list[np.ndarray] = []
    vals_k: list[np.ndarray] = []
    spline_cols = np.arange(n_c)
    for k in range(big_n):
        nodes = index_nodes[k]
        for j in range(d):
            pt, row = k * d + j, (k * d + j) * nz
            rows_e += [row + np.arange(nx), np.full(n_c, row + 3 * n), np.full(n_c, row + 3 * n + 1)]
            cols_e += [nodes[j + 1], spline_cols, spline_cols]
            vals_e += [np.ones(nx), b0[pt], b1[pt]]
            for r in range(d + 1):  # a^tau = N sum_r C_rj v_r ; slope of q: N sum_r C_rj q_r
                rows_e.append(row + nx + np.arange(n))
                cols_e.append(nodes[r][n:])
                vals_e.append(np.full(n, big_n * c_mat[r, j]))
                rows_k.append(pt * n + np.arange(n))
                cols_k.append(nodes[r][:n])
                vals_k.append(np.full(n, big_n * c_mat[r, j]))
    selection = _sparse(rows_e, cols_e, vals_e, nz * n_pts, n_w)
    slopes = _sparse(rows_k, cols_k, vals_k, n * n_pts, n_w)
    v_points = np.concatenate([index_nodes[k, j + 1, n:] for k in range(big_n) for j in range(d)])

    # Linear equations: kinematics q' = v at the points (slope / T - v), and continuity for Legendre
    g_lin = [ca.mtimes(slopes, w) / duration - w[v_points]]
    if not radau:
        for k in range(big_n):
            g_lin.append(w_x[:, k + 1] - sum(d_vec[r] * w[index_nodes[k, r]] for r in range(d + 1)))
    g_lin = ca.vertcat(*g_lin)

    # Nonlinear equations: the dynamics at every point
    z_all = ca.reshape(ca.mtimes(selection, w), nz, n_pts)
    g_dyn = ca.vec(point.residual.map(n_pts)(z_all, point_par))

    # Drive limits on the derivative coefficients: they bound the derivative over the whole of [0, T]
    m1, m2 = spline.derivative_coefficients(1), spline.derivative_coefficients(2)
    g_lim = [ca.mtimes(ca.DM(m1), w_c) / duration, ca.mtimes(ca.DM(m2), w_c) / duration**2]
    n_eq = g_lin.numel() + g_dyn.numel()
    rows, k = {}, n_eq
    for name, expr in zip(("speed", "acceleration"), g_lim, strict=True):
        rows[name] = slice(k, k + expr.numel())
        k += expr.numel()
    if with_jerk_limit:
        m3 = spline.derivative_coefficients(3)
        g_lim.append(ca.mtimes(ca.DM(m3), w_c) / duration**3)
        rows["jerk"] = slice(k, k + m3.shape[0])
        k += m3.shape[0]
    g_rest = ca.vertcat(*g_lim)
    g = ca.vertcat(g_lin, g_dyn, g_rest)

    # Objective: residual energy at T (inertial frame) and the jerk regulariser
    xs_e, us_e, ps_e = ca.SX.sym("x", nx), ca.SX.sym("u", model.n_inputs), ca.SX.sym("p", n_p)
    out = model.outputs(xs_e, us_e, ps_e)
    names = model.outputs.name_out()
    total = out[names.index("kinetic_energy")] + out[names.index("potential_energy")]
    energy = ca.Function("energy", [xs_e, us_e, ps_e], [total], ["x", "u", "p"], ["energy"])
    u_end = ca.vertcat(w_c[-1], 0, alpha_w, 0, l0, 0)
    jerk = ca.bilin(ca.DM(spline.jerk_gram()), w_c, w_c) / duration**5
    f = energy(w_x[:, -1], u_end, p_mx) - v_ref + jerk_weight * jerk

    # Exact derivatives: the linear parts by AD, the dynamics point by point: J = diag(J_k) E, H = E^T diag(H_k) E
    jac_blocks = ca.horzsplit(point.jacobian.map(n_pts)(z_all, point_par), nz)
    jac_g = ca.vertcat(ca.jacobian(g_lin, w), ca.mtimes(ca.diagcat(*jac_blocks), selection), ca.jacobian(g_rest, w))
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", g.numel())
    lam_dyn = ca.reshape(lam_g[g_lin.numel() : n_eq], n, n_pts)
    hess_blocks = ca.horzsplit(point.hessian.map(n_pts)(z_all, point_par, lam_dyn), nz)
    hess_dyn = ca.mtimes(selection.T, ca.mtimes(ca.diagcat(*hess_blocks), selection))
    hess = ca.triu(lam_f * ca.hessian(f, w)[0] + hess_dyn)
    derivatives = {
        "jac_g": ca.Function("slew_jac_g", [w, par], [g, jac_g], ["x", "p"], ["g", "jac_g_x"]),
        "hess_lag": ca.Function(
            "slew_hess_lag", [w, par, lam_f, lam_g], [hess], ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]
        ),
    }

    return SlewTranscription(
        nlp={"x": w, "p": par, "f": f, "g": g},
        derivatives=derivatives,
        spline=spline,
        options=options,
        n_x=nx,
        n_q=n,
        n_c=n_c,
        n_w=n_w,
        n_g=g.numel(),
        n_eq=n_eq,
        index_c=index_c,
        index_states=index_states,
        index_nodes=index_nodes,
        tau_points=tau_points,
        limit_rows=rows,
        energy=energy,
        n_params=n_p,
    )
