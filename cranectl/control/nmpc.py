"""The NMPC: a multiple-shooting OCP on the controller's model, re-solved every control period.

Decision variables w = (x_0, u_0, x_1, u_1, ..., x_N) in the stage order that structure-exploiting solvers
(HPIPM, fatrop) detect: N shooting intervals of length h = horizon / N, on each the commanded accelerations u
held (RK4 of the model), the commanded angle, length and their rates states. The drive limits are simple bounds:
|u| <= the acceleration limits, and the rates at every node within the speed limits (with constant
acceleration in an interval the rate is linear in time, so the bounds hold in between too). The initial state
is fixed by equal bounds on x_0.

Cost, in metres so that the terms compare (R: the tip's slewing radius, w_0: the pendulum's angular frequency):

    sum_k h [ (R e_k)^2 + Q_SWAY (|d_k|^2 + |d'_k|^2 / w_0^2) + Q_ACC (R phi''_k)^2 + ... ] + terminal,

e = phi - phi_target, d the load's offset from the tip; the terminal term weighs the same quantities by
Q_TERMINAL and the commanded rates too: the load must be at rest under the tip at the target at the horizon's
end. The cost is quadratic in w, so its Hessian is constant: the Gauss-Newton SQP step needs no second
derivative of the dynamics.

Solvers (``[control].solver``):
- ``rti-<qp>``: the real-time iteration, one Gauss-Newton SQP step per control period from the shifted previous
  solution, the QP solved by CasADi's conic interface to HPIPM, qpOASES or DAQP;
- ``sqp-<qp>``: CasADi's sqpmethod (exact Hessian, convexified) with that QP solver, a few iterations;
- ``fatrop``, ``ipopt``: the NLP solved to convergence, warm-started.

A solve that fails or takes longer than the deadline is not used: the loop keeps the previous plan and counts it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from cranectl.control.control_model import ControlModel

__all__ = ["Nmpc", "NmpcLimits", "Plan", "min_time_to_rest"]

Q_SWAY = 10.0  # weight of the load's swing against the tip's distance to the target, -
Q_ACC = 0.5  # weight of the commanded acceleration, -
Q_JERK = 1.0  # weight of its change, s^2
Q_TERMINAL = 1000.0  # terminal weight, -
Q_ANGLE_BEFORE = 0.001  # weight of the arrival terms (angle, sway) before the planned arrival time, -
Q_ANGLE = 3.0  # weight of the angle error in the stages, -
LUFF_BAND = 0.02  # m: the cylinder may leave its target by this much (0.27 m of tip radius) to damp the sway
SQP_ITERATIONS = 3  # iterations of sqpmethod per control period
TERMINAL_CONSTRAINT = True  # the plan ends at the target at rest (equal bounds on the last node)
REGULARISATION = 1e-6  # weight of |w|^2, -
OVERSHOOT = 4e-4  # rad: the angle may pass the target by this much (half the default arrival tolerance)
# the terminal set from the planned arrival on: the commanded angle within OVERSHOOT of the target and its rate
# within SETTLE_RATE; without it the arrival weights alone let the last 0.01 rad creep for 2-3 s (measured: nominal
# arrival 17.6 s for T = 15 s)
# rad: the angle's band, as wide as the default arrival tolerance allows (room to damp the sway); held from the
# planned arrival, or from SETTLE_MARGIN ahead once that has passed: the plan's first intervals may leave it to damp
# the sway (holding it from the next node on, tried: rope +10 % 44 mm instead of 9 mm)
SETTLE_BAND = 8e-4
SETTLE_RATE = 8e-4  # rad/s (just within the default arrival tolerance per second)
# the terminal set starts no earlier than the minimum time to the target at rest (bang-bang within the limits) plus
# this margin, so that it stays reachable on the shooting grid (after a retarget or late in the slew)
SETTLE_MARGIN = 1.0  # s (two shooting intervals: on a coarser margin the set was infeasible on the grid, measured)
# the sway is weighed fully from this long before the planned arrival on (the load comes to rest as the slew ends)
SWAY_LEAD = 2.0  # s
# states of the model that are constant in its prediction (estimated wind acceleration, rope length): parameters of
# the OCP, not variables
CONSTANT_STATES = ("a_wx", "a_wy", "rope")
# QP solver options: HPIPM's speed mode with tolerances of 1e-6 converges in ~10 iterations (its defaults ran into
# the 100-iteration limit on the same QP at the same optimum: measured)
QP_OPTIONS: dict[str, dict] = {
    "hpipm": {
        # HPIPM takes an infinite bound as this number; at its 1e8 default the interior point stalls (measured):
        # no step of this QP (m, rad, m/s, rad/s) comes anywhere near 1000
        "inf": 1e3,
        "hpipm": {
            "mode": "speed",
            "iter_max": 200,
            "res_g_max": 1e-6,
            "res_b_max": 1e-6,
            "res_d_max": 1e-6,
            "res_m_max": 1e-6,
        },
    },
    "qpoases": {"printLevel": "none", "sparse": True},
}


@dataclass(frozen=True)
class NmpcLimits:
    """Bounds of the commands: rates (rad/s, m/s) and accelerations (rad/s^2, m/s^2); luff None: held."""

    max_speed: float
    max_acceleration: float
    max_luff_speed: float | None = None
    max_luff_acceleration: float | None = None


def min_time_to_rest(distance: float, rate: float, max_speed: float, max_acceleration: float) -> float:
    """The shortest time (s) to move a double integrator by `distance` and stop, from `rate`, within the limits.

    Bang-bang (with a cruise at `max_speed` if it is reached): brake first if moving away from the target or too
    fast to stop in time, then the symmetric profile over what remains.
    """
    a, v_max = max_acceleration, max_speed
    if distance < 0.0:
        distance, rate = -distance, -rate
    t = 0.0
    if rate < 0.0 or rate**2 / (2.0 * a) > distance:
        # brake to rest first (away from the target, or past it), then come back
        t += abs(rate) / a
        distance -= rate * abs(rate) / (2.0 * a)
        rate = 0.0
        distance = abs(distance)
    # from rate >= 0 towards the target: the time of the fastest profile v -> peak -> 0
    peak = math.sqrt(a * distance + rate**2 / 2.0)
    if peak <= v_max:
        return t + (peak - rate) / a + peak / a
    up, down = (v_max - rate) / a, v_max / a
    cruise = distance - (v_max**2 - rate**2) / (2.0 * a) - v_max**2 / (2.0 * a)
    return t + up + down + cruise / v_max


@dataclass(frozen=True)
class Plan:
    """One solved plan: node states (N + 1, n_x) and controls (N, n_u) from `t0` on a grid of `h`."""

    t0: float
    h: float
    states: np.ndarray
    controls: np.ndarray

    def control_at(self, t: float) -> np.ndarray | None:
        """The planned commanded accelerations at time t (None past the horizon)."""
        k = math.floor((t - self.t0) / self.h + 1e-9)
        if k < 0 or k >= self.controls.shape[0]:
            return None
        return self.controls[k]


class Nmpc:
    """The OCP and its solver for one controller model.

    Parameters
    ----------
    model : ControlModel
    horizon : float
        s; at least one sway period.
    intervals : int
        Shooting intervals N.
    limits : NmpcLimits
    radius : float
        Slewing radius R of the tip, m (scales the angle error).
    luff_radius : float
        |dG/dl|, the tip's motion per metre of cylinder stroke, - (scales the stroke's terms).
    solver : str
        One of `cranectl.problem.options.CONTROL_SOLVERS`.
    """

    def __init__(
        self,
        model: ControlModel,
        horizon: float,
        intervals: int,
        limits: NmpcLimits,
        radius: float,
        solver: str,
        luff_radius: float = 1.0,
    ):
        self.model, self.n, self.h, self.solver_name = model, intervals, horizon / intervals, solver
        self.limits, self.radius, self.luff_radius = limits, radius, luff_radius
        self.constant = [model.index(k) for k in CONSTANT_STATES]
        self.moving = [i for i in range(model.n_x) if i not in self.constant]
        self.n_xo = len(self.moving) + model.n_u  # the model's moving states and the previous accelerations
        self.n_w = (self.n + 1) * self.n_xo + self.n * model.n_u
        # parameters: phi_target, l_target, the angle weight of every stage, then the model's constant states
        self.n_fixed = 2 + 2 * self.n
        self._build_nlp()
        self._build_solver()
        self.previous: np.ndarray | None = None
        self.previous_t: float | None = None
        self.last_iterations = 0

    # -- the NLP --------------------------------------------------------------------------------------------
    def _slices(self) -> tuple[list[slice], list[slice]]:
        n_x, n_u = self.n_xo, self.model.n_u
        xs = [slice(k * (n_x + n_u), k * (n_x + n_u) + n_x) for k in range(self.n + 1)]
        us = [slice(k * (n_x + n_u) + n_x, (k + 1) * (n_x + n_u)) for k in range(self.n)]
        return xs, us

    def _build_nlp(self) -> None:
        m = self.model
        n_xo, n_c = self.n_xo, len(self.constant)
        # p = (phi_target, l_target, the model's constant states: wind acceleration, rope length)
        w, p = ca.MX.sym("w", self.n_w), ca.MX.sym("p", self.n_fixed + n_c)
        xs, us = self._slices()
        step = m.expanded_discrete(self.h, "F_interval")
        omega2 = 9.81 / m.x0[m.index("rope")]
        names = [m.state_names[i] for i in self.moving]
        i_phi, i_v, i_l, i_lv = (names.index(k) for k in ("phi", "phi_dot", "l", "l_dot"))
        i_d, i_dd = [names.index("dx"), names.index("dy")], [names.index("dx_dot"), names.index("dy_dot")]
        r, rl = self.radius, self.luff_radius

        def full(x: ca.MX) -> ca.MX:
            out = [None] * m.n_x
            for j, i in enumerate(self.moving):
                out[i] = x[j]
            for j, i in enumerate(self.constant):
                out[i] = p[self.n_fixed + j]
            return ca.vertcat(*out)

        def stage(x: ca.MX, weight: float, rates: bool, phase: ca.MX | float = 1.0, sway: ca.MX | float = 1.0) -> ca.MX:
            # phase, sway: the weights of the angle error and of the sway at this node, light before the planned
            # arrival time and full from it on
            cost = phase * (r * (x[i_phi] - p[0])) ** 2 + (rl * (x[i_l] - p[1])) ** 2
            cost += sway * Q_SWAY * (ca.sumsqr(x[i_d]) + ca.sumsqr(x[i_dd]) / omega2)
            if rates:
                cost += (r * x[i_v]) ** 2 + (rl * x[i_lv]) ** 2
            return weight * cost

        f = 0
        gaps = []
        for k in range(self.n):
            x, u = w[xs[k]], w[us[k]]
            f += self.h * (
                stage(x, 1.0, False, p[2 + k], p[2 + self.n + k]) + Q_ACC * ((r * u[0]) ** 2 + (rl * u[1]) ** 2)
            )
            # the change of the commanded acceleration (from the one sent before the plan starts): a jerk penalty
            # the change of the commanded acceleration from the one before (a state: the QP keeps its stage
            # structure); the first "before" is the acceleration sent while the plan is computed
            u_before = x[n_xo - 2 :]
            f += Q_JERK * ((r * (u[0] - u_before[0])) ** 2 + (rl * (u[1] - u_before[1])) ** 2) / self.h
            gaps.append(ca.vertcat(step(full(x), u)[self.moving], u) - w[xs[k + 1]])
        f += stage(w[xs[-1]], Q_TERMINAL, True)
        # a small weight on every variable keeps the QP strictly convex (interior-point QPs need it)
        f += REGULARISATION * ca.sumsqr(w)
        self.nlp = {"x": w, "p": p, "f": f, "g": ca.vertcat(*gaps)}
        self.n_g = n_xo * self.n
        # bounds: rates at every node, accelerations of every control; x_0 fixed per solve
        lb, ub = np.full(self.n_w, -np.inf), np.full(self.n_w, np.inf)
        lim = self.limits
        luff_v = lim.max_luff_speed if lim.max_luff_acceleration is not None else None
        for sl in xs:
            idx = np.arange(self.n_w)[sl]
            lb[idx[i_v]], ub[idx[i_v]] = -lim.max_speed, lim.max_speed
            if luff_v is not None:
                lb[idx[i_lv]], ub[idx[i_lv]] = -luff_v, luff_v
        for sl in us:
            idx = np.arange(self.n_w)[sl]
            lb[idx[0]], ub[idx[0]] = -lim.max_acceleration, lim.max_acceleration
            a_l = lim.max_luff_acceleration if luff_v is not None else 0.0
            lb[idx[1]], ub[idx[1]] = -a_l, a_l
        self.lbw, self.ubw = lb, ub
        self._xs, self._us = xs, us
        self._i_phi, self._i_v, self._i_l, self._i_lv = i_phi, i_v, i_l, i_lv
        self._i_phi_full, self._i_v_full = m.index("phi"), m.index("phi_dot")
        self._luff = luff_v is not None
        self._full, self._step = full, step
        wf = ca.Function("nlp_f", [w, p], [f]).expand()
        ws, ps = ca.SX.sym("w", self.n_w), ca.SX.sym("p", self.n_fixed + n_c)
        self._grad_f = ca.Function("grad_f", [ws, ps], [ca.gradient(wf(ws, ps), ws)])
        self._hess_f = ca.Function("hess_f", [ws, ps], [ca.hessian(wf(ws, ps), ws)[0]])

    def _build_linearisation(self) -> None:
        """The gaps and their Jacobian for the RTI: one compiled Function of one interval, mapped over N.

        Expanding the whole NLP's Jacobian into SX gives 1.1 million VM instructions (25 ms per evaluation); the
        interval's state and Jacobian as generated C (cached by `cranectl.compile_cache`), mapped over the N
        intervals, and a constant scatter into the QP's sparse matrix, cost well under a millisecond.
        """
        m, n_xo, n_u = self.model, self.n_xo, self.model.n_u
        label = f"ctl_interval_{m.name}_{n_xo}_{round(self.h * 1e6)}"
        interval = m.interval_linearisation(self.h, self.moving, self.constant, label)
        self._interval = interval.map(self.n)
        # the scatter of the N dense blocks (n_xo x (n_xo + n_u)) and the -I blocks into the gap Jacobian
        blocks = ca.SX.sym("J", n_xo, self.n * (n_xo + n_u))
        a = ca.SX(self.n_g, self.n_w)
        for k in range(self.n):
            rows = slice(k * n_xo, (k + 1) * n_xo)
            a[rows, k * (n_xo + n_u) : (k + 1) * (n_xo + n_u)] = blocks[:, k * (n_xo + n_u) : (k + 1) * (n_xo + n_u)]
            a[rows, self._xs[k + 1]] = -ca.SX.eye(n_xo)
        self._scatter = ca.Function("ctl_scatter", [blocks], [a])
        self._jac_sparsity = self._scatter.sparsity_out(0)

    def _gaps(self, w: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, ca.DM]:
        states = np.array([w[sl] for sl in self._xs]).T
        controls = np.array([w[sl] for sl in self._us]).T
        pc = np.repeat(p[self.n_fixed :, None], self.n, axis=1)
        xf, jac = self._interval(states[:, :-1], controls, pc)
        gaps = (np.array(xf) - states[:, 1:]).ravel(order="F")
        return gaps, self._scatter(jac)

    def _build_solver(self) -> None:
        name = self.solver_name
        if name.startswith("rti-"):
            self._build_linearisation()
            self._hess = ca.DM(self._hess_f(np.zeros(self.n_w), np.ones(self.n_fixed + len(self.constant))))
            opts: dict = {"error_on_fail": False}
            qp = name.split("-", 1)[1]
            opts.update(self.model.qp_options(qp, QP_OPTIONS.get(qp, {})))
            self._qp = ca.conic("rti_qp", qp, {"h": self._hess.sparsity(), "a": self._jac_sparsity}, opts)
            return
        # the NLP expanded to SX: CasADi's MX derivatives of the RK4 intervals cost seconds per solve (measured)
        common = {"print_time": False, "error_on_fail": False, "expand": True}
        if name == "ipopt":
            opts = {
                **common,
                "ipopt": {"print_level": 0, "max_iter": 100, "tol": 1e-6, "sb": "yes", "warm_start_init_point": "yes"},
            }
            self._nlpsol = ca.nlpsol("nmpc", "ipopt", self.nlp, opts)
        elif name == "fatrop":
            opts = {
                **common,
                "structure_detection": "auto",
                "equality": [True] * self.n_g,
                "fatrop": {"print_level": 0, "max_iter": 100},
            }
            self._nlpsol = ca.nlpsol("nmpc", "fatrop", self.nlp, opts)
        else:
            qp = name.split("-", 1)[1]
            qp_opts: dict = {"error_on_fail": False}
            if qp == "qpoases":
                qp_opts.update({"printLevel": "none", "sparse": True})
            opts = {
                **common,
                "qpsol": qp,
                "qpsol_options": qp_opts,
                "max_iter": SQP_ITERATIONS,
                "print_header": False,
                "print_iteration": False,
                "print_status": False,
                "convexify_strategy": "regularize",
            }
            self._nlpsol = ca.nlpsol("nmpc", "sqpmethod", self.nlp, opts)

    # -- solving --------------------------------------------------------------------------------------------
    def _guess(self, x0: np.ndarray, shift: float) -> np.ndarray:
        """The previous solution shifted by `shift` (s) on the shooting grid, x_0 replaced; or a rest guess."""
        w = np.empty(self.n_w)
        if self.previous is None:
            for sl in self._xs:
                w[sl] = x0
            for sl in self._us:
                w[sl] = 0.0
            return w
        prev = self.previous
        states = np.array([prev[sl] for sl in self._xs])
        controls = np.array([prev[sl] for sl in self._us])
        node_t = np.arange(self.n + 1) * self.h
        for k, sl in enumerate(self._xs):
            t = min(k * self.h + shift, node_t[-1])
            w[sl] = [np.interp(t, node_t, states[:, j]) for j in range(states.shape[1])]
        for k, sl in enumerate(self._us):
            j = min(int((k * self.h + shift) / self.h + 1e-9), self.n - 1)
            w[sl] = controls[j]
        w[self._xs[0]] = x0
        return w

    def solve(
        self,
        x0: np.ndarray,
        target: tuple[float, float],
        t_start: float,
        u_before: np.ndarray | None = None,
        arrival: float = 0.0,
    ) -> tuple[np.ndarray | None, dict]:
        """Solve from x0, the state at `t_start` (s) where the plan starts, for the target (phi, l).

        The guess is the last solution shifted by the time since its start (more than one period after failures).

        Returns
        -------
        w : the solution (None if the solver failed)
        info : ``iterations``, ``status``
        """
        x0 = np.asarray(x0, float)
        u_before = np.zeros(self.model.n_u) if u_before is None else np.asarray(u_before, float)
        node_t = t_start + np.arange(self.n + 1) * self.h
        lim = self.limits
        reach = min_time_to_rest(
            float(target[0] - x0[self._i_phi_full]), float(x0[self._i_v_full]), lim.max_speed, lim.max_acceleration
        )
        settle = max(arrival, t_start + reach + SETTLE_MARGIN)
        weights = np.where(node_t[:-1] >= settle - 1e-9, Q_ANGLE, Q_ANGLE_BEFORE)
        sway = np.where(node_t[:-1] >= settle - SWAY_LEAD - 1e-9, Q_ANGLE, Q_ANGLE_BEFORE)
        p = np.concatenate([np.asarray(target, float), weights, sway, x0[self.constant]])
        x0 = np.concatenate([x0[self.moving], u_before])
        shift = 0.0 if self.previous_t is None else t_start - self.previous_t
        w0 = self._guess(x0, shift)
        lb, ub = self.lbw.copy(), self.ubw.copy()
        lb[self._xs[0]] = x0
        ub[self._xs[0]] = x0
        # no overshoot: the angle stays between where it is and the target (a cheaper integral of the angle error
        # through an overshoot would otherwise swing the load past the target)
        low, high = sorted((float(x0[self._i_phi]), float(target[0])))
        for sl in self._xs[1:]:
            idx = np.arange(self.n_w)[sl]
            lb[idx[self._i_phi]], ub[idx[self._i_phi]] = low - OVERSHOOT, high + OVERSHOOT
        # every node from the last one at or before `settle` on: the plan arrives by then, not up to h later
        for k in np.flatnonzero(node_t > settle - self.h + 1e-9):
            if k == 0:
                continue
            idx = np.arange(self.n_w)[self._xs[k]]
            lb[idx[self._i_phi]] = target[0] - SETTLE_BAND
            ub[idx[self._i_phi]] = target[0] + SETTLE_BAND
            lb[idx[self._i_v]], ub[idx[self._i_v]] = -SETTLE_RATE, SETTLE_RATE
        if TERMINAL_CONSTRAINT:
            # the plan ends at the target at rest: equal bounds on the last node's angle and rate
            end = np.arange(self.n_w)[self._xs[-1]]
            lb[end[self._i_phi]] = ub[end[self._i_phi]] = target[0]
            lb[end[self._i_v]] = ub[end[self._i_v]] = 0.0
            if self._luff:
                lb[end[self._i_l]] = ub[end[self._i_l]] = target[1]
                lb[end[self._i_lv]] = ub[end[self._i_lv]] = 0.0
        if self._luff:
            low, high = sorted((float(x0[self._i_l]), float(target[1])))
            for sl in self._xs[1:-1]:
                idx = np.arange(self.n_w)[sl]
                lb[idx[self._i_l]], ub[idx[self._i_l]] = low - LUFF_BAND, high + LUFF_BAND
        if self.solver_name.startswith("rti-"):
            w, status = self._rti(w0, lb, ub, p)
            iterations = 1
        else:
            sol = self._nlpsol(x0=w0, p=p, lbx=lb, ubx=ub, lbg=0, ubg=0)
            stats = self._nlpsol.stats()
            status = stats.get("return_status", "")
            w = np.array(sol["x"]).ravel() if stats.get("success", False) else None
            if self.solver_name.startswith("sqp-") and w is None and stats.get("iter_count", 0) >= SQP_ITERATIONS:
                w = np.array(sol["x"]).ravel()  # a few-iteration SQP stops by design at its iteration limit
            iterations = int(stats.get("iter_count", 0))
        if w is not None and not np.all(np.isfinite(w)):
            w, status = None, "non-finite"
        if w is not None:
            self.previous, self.previous_t = w, t_start
        self.last_iterations = iterations
        return w, {"iterations": iterations, "status": status}

    def _rti(self, w0: np.ndarray, lb: np.ndarray, ub: np.ndarray, p: np.ndarray) -> tuple[np.ndarray | None, str]:
        g, jac = self._gaps(w0, p)
        grad = self._grad_f(w0, p)
        hess = self._hess_f(w0, p)  # the angle weights change the (constant in w) Hessian's values
        sol = self._qp(h=hess, g=grad, a=jac, lba=-g, uba=-g, lbx=lb - w0, ubx=ub - w0)
        stats = self._qp.stats()
        if not stats.get("success", False):
            return None, str(stats.get("return_status", "qp failed"))
        return w0 + np.array(sol["x"]).ravel(), "ok"

    def plan(self, w: np.ndarray, t0: float) -> Plan:
        return Plan(
            t0=t0,
            h=self.h,
            states=np.array([w[sl] for sl in self._xs]),
            controls=np.array([w[sl] for sl in self._us]),
        )


def timed_solve(nmpc: Nmpc, x0: np.ndarray, target: tuple[float, float], t_start: float) -> tuple:
    """`Nmpc.solve` with its wall time, s."""
    t = time.perf_counter()
    w, info = nmpc.solve(x0, target, t_start)
    return w, info, time.perf_counter() - t
