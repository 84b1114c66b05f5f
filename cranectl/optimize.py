"""Optimal slewing drive profiles: build the collocation NLP once, solve it with Ipopt, verify by simulation.

A profile counts as a result only when Ipopt converged and the verification (the full model, CVODES, over the
whole simulated time) ran; otherwise `OptimizationResult.success` is False and its status says why.

Symbols
-------
Phi : target change of the slewing angle, rad; T : slewing time, s
c : B-spline coefficients of phi_w(t), rad; E_res : energy of the residual oscillation at T, J
A_pred : residual sway amplitude predicted from the NLP's state at T, sqrt(dr^2 + (v / omega)^2), m,
    with omega = sqrt(g / l_GL) of the pendulum at the final angle
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from scipy.interpolate import CubicSpline

from cranectl.collocation import CollocationOptions, SlewTranscription, SplineSpec, transcribe_slew
from cranectl.compiled import compiled_point_functions
from cranectl.crane import Crane, build_crane, manoeuvre_drives
from cranectl.drives import BSplineDrive, Cycloidal, Drive, InfeasibleProfileError
from cranectl.limits import check_limits
from cranectl.metrics import Metrics, compute_metrics
from cranectl.model import CraneModel
from cranectl.problem import Problem, with_values
from cranectl.simulate import DriveSet, SimulationOptions, simulate
from cranectl.statics import StaticState, static_equilibrium
from cranectl.trajectory import SimulationResult

__all__ = [
    "IpoptOptions",
    "NlpSolution",
    "OptimizationError",
    "OptimizationResult",
    "SlewOptimizer",
    "optimize_slew",
    "slew_optimizer",
]


_LIMIT_MARGIN = 1.0 - 1e-6


class OptimizationError(RuntimeError):
    """The NLP could not be solved (Ipopt failed) or its profile could not be verified."""


@dataclass(frozen=True)
class IpoptOptions:
    """Ipopt settings: iteration limit, tolerance, whether to print its progress."""

    max_iter: int = 200
    tol: float = 1e-8
    verbose: bool = False

    def as_dict(self) -> dict:
        return {
            "ipopt.max_iter": self.max_iter,
            "ipopt.tol": self.tol,
            "ipopt.print_level": 5 if self.verbose else 0,
            "ipopt.sb": "yes",
            "ipopt.linear_solver": "mumps",
            "ipopt.mumps_pivtol": 1e-4,
            "print_time": self.verbose,
        }


@dataclass(frozen=True)
class NlpSolution:
    """What one Ipopt solve returned.

    Attributes
    ----------
    success : Ipopt reported convergence
    status : Ipopt's return status
    iterations : Ipopt iterations
    solve_s : wall time of the solve, s
    drive : the optimised phi_w(t) on [0, T]
    objective : E_res + regulariser at the optimum, J
    residual_energy : E_res, J (energy of the residual oscillation at T, inertial frame)
    predicted_sway_m : A_pred, m
    w, lam_g, lam_x : the raw primal and dual solution
    """

    success: bool
    status: str
    iterations: int
    solve_s: float
    drive: BSplineDrive
    objective: float
    residual_energy: float
    predicted_sway_m: float
    w: np.ndarray = field(repr=False)
    lam_g: np.ndarray = field(repr=False)
    lam_x: np.ndarray = field(repr=False)


class SlewOptimizer:
    """The slewing NLP of one model structure and transcription, built once, solved for any parameter values.

    Parameters
    ----------
    model : CraneModel
        The model inside the NLP (full or reduced).
    spline : SplineSpec
    collocation : CollocationOptions
    jerk_weight : float
        Weight of the jerk regulariser, J s^5/rad^2.
    with_jerk_limit : bool
        Whether the NLP has jerk bounds.
    ipopt : IpoptOptions
    compiled : bool
        Evaluate the NLP's per-point derivatives as compiled C (cached on disk; the first build runs gcc for
        about a minute) instead of in the CasADi VM. Same Functions, so the same iterates to rounding.
    """

    def __init__(
        self,
        model: CraneModel,
        spline: SplineSpec,
        collocation: CollocationOptions,
        jerk_weight: float,
        with_jerk_limit: bool,
        ipopt: IpoptOptions,
        compiled: bool = False,
    ) -> None:
        t0 = time.perf_counter()
        self.model = model
        point = compiled_point_functions(model) if compiled else None
        self.tr: SlewTranscription = transcribe_slew(model, spline, collocation, jerk_weight, with_jerk_limit, point)
        self.solver = ca.nlpsol("slew", "ipopt", self.tr.nlp, {**ipopt.as_dict(), **self.tr.derivatives})
        self.with_jerk_limit = with_jerk_limit
        self.build_s = time.perf_counter() - t0

    def solve(
        self,
        static: StaticState,
        angle: float,
        duration: float,
        max_speed: float,
        max_acceleration: float,
        max_jerk: float | None = None,
        guess: Drive | NlpSolution | None = None,
    ) -> NlpSolution:
        """Optimal phi_w(t) for a slew by `angle` (rad) in `duration` (s) from the static state `static`.

        Parameters
        ----------
        guess : Drive or NlpSolution, optional
            Initial guess: a profile, or an earlier solution's profile (warm start), simulated with this
            call's parameters to initialise the states. Default: the cycloidal profile.

        Raises
        ------
        InfeasibleProfileError
            If no profile can meet the angle, the time and the limits (checked before solving).
        """
        _check_request(angle, duration, max_speed, max_acceleration)
        if max_jerk is not None and not self.with_jerk_limit:
            raise ValueError("this optimiser was built without jerk limits; build one with with_jerk_limit=True")
        tr, model = self.tr, self.model
        phi0 = float(static.u[0])
        target = _target_static(model, static, phi0 + angle)
        n = model.coords.n
        a_static = np.array(model.dynamics(static.x[:n], np.zeros(n), static.u, static.p)[0])
        scale = 1.0 / np.abs(np.diag(a_static))
        par = np.concatenate([static.p, [duration, static.l0, static.u[2], target[1]], scale])

        lbx, ubx = np.full(tr.n_w, -np.inf), np.full(tr.n_w, np.inf)
        lbx[tr.index_states[0]] = ubx[tr.index_states[0]] = static.x
        ends = np.r_[0:3, tr.n_c - 3 : tr.n_c]
        lbx[ends] = ubx[ends] = np.r_[[phi0] * 3, [phi0 + angle] * 3]
        lbg, ubg = np.zeros(tr.n_g), np.zeros(tr.n_g)
        for name, bound in (("speed", max_speed), ("acceleration", max_acceleration), ("jerk", max_jerk)):
            if name in tr.limit_rows:
                rows = tr.limit_rows[name]
                # a hair inside the limit: Ipopt meets bounds only to its tolerance, the 1 ms check is exact
                lbg[rows], ubg[rows] = -bound * _LIMIT_MARGIN, bound * _LIMIT_MARGIN

        # An earlier solution warm-starts through its profile: the states are re-simulated with this call's
        # parameters. Its raw variables, from another static state, sent Ipopt into minutes of restoration.
        drive = guess.drive if isinstance(guess, NlpSolution) else guess
        drive = drive or Cycloidal(amplitude=angle, duration=duration, start=phi0)
        x0 = self._initial_guess(static, drive, duration)
        args = {"p": par, "lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg, "x0": x0}
        t0 = time.perf_counter()
        sol = self.solver(**args)
        solve_s = time.perf_counter() - t0
        stats = self.solver.stats()
        w = np.array(sol["x"]).ravel()
        coefficients = w[tr.index_c]
        x_end = w[tr.index_states[-1]]
        return NlpSolution(
            success=bool(stats.get("success", False)),
            status=str(stats.get("return_status", "unknown")),
            iterations=int(stats.get("iter_count", -1)),
            solve_s=solve_s,
            drive=tr.spline.drive(coefficients, duration),
            objective=float(sol["f"]),
            residual_energy=float(tr.energy(x_end, target[2], static.p)) - target[1],
            predicted_sway_m=_predicted_sway(model, static, x_end, target[0]),
            w=w,
            lam_g=np.array(sol["lam_g"]).ravel(),
            lam_x=np.array(sol["lam_x"]).ravel(),
        )

    def _initial_guess(self, static: StaticState, drive: Drive, duration: float) -> np.ndarray:
        """States along a simulated profile at the collocation nodes (a cubic spline through a fine output)."""
        tr, model = self.tr, self.model
        n_int = tr.options.intervals
        sim = simulate(
            model,
            static,
            DriveSet(slew=drive, slew_end=duration),
            duration,
            SimulationOptions(output_step=duration / (8 * n_int), rtol=1e-8, atol=1e-10),
        )
        if not sim.success:
            raise OptimizationError(f"the initial-guess simulation failed: {sim.message}")
        w = np.zeros(tr.n_w)
        tau_fit = np.linspace(0.0, 1.0, 200)
        basis = tr.spline.basis(tau_fit)
        w[tr.index_c] = np.linalg.lstsq(basis, drive.evaluate(tau_fit * duration)[0], rcond=None)[0]
        states = CubicSpline(sim.t, sim.states)
        tau_nodes = np.concatenate([np.arange(n_int)[:, None] / n_int, tr.tau_points], axis=1)
        w[tr.index_nodes.reshape(-1, tr.n_x)] = states(tau_nodes.ravel() * duration)
        w[tr.index_states[-1]] = states(duration)
        return w


def _check_request(angle: float, duration: float, max_speed: float, max_acceleration: float) -> None:
    """Necessary conditions for any profile: the mean speed and the bang-bang acceleration bound."""
    if not (math.isfinite(angle) and angle != 0):
        raise ValueError(f"the slewing angle must be a nonzero number of radians, got {angle!r}")
    if not (math.isfinite(duration) and duration > 0):
        raise ValueError(f"the slewing time must be positive, got {duration!r}")
    t_min = abs(angle) / max_speed + max_speed / max_acceleration
    if abs(angle) < max_speed**2 / max_acceleration:
        t_min = 2 * math.sqrt(abs(angle) / max_acceleration)
    if duration < t_min * (1 - 1e-9):
        raise InfeasibleProfileError(
            f"a slew of {math.degrees(angle):.4g} deg in {duration:g} s is impossible within the drive limits "
            f"(speed {max_speed:g} rad/s, acceleration {max_acceleration:g} rad/s^2): no profile can do it in "
            f"less than {t_min:.3f} s (bang-bang bound)"
        )


def _target_static(model: CraneModel, static: StaticState, phi_w: float) -> tuple[np.ndarray, float, np.ndarray]:
    """Static state (x*), its potential energy and its inputs at the final commanded slewing angle."""
    c = model.coords
    q = static.x[: c.n].copy()
    turn = phi_w - static.u[0]
    axis = q[0:2] + _axis_offset(model, static)
    rel = q[c.load][:2] - axis
    rot = np.array([[math.cos(turn), -math.sin(turn)], [math.sin(turn), math.cos(turn)]])
    q[c.load.start : c.load.start + 2] = axis + rot @ rel
    q[c.index("phi")] += turn
    u = static.u.copy()
    u[0] = phi_w
    q_star = static_equilibrium(model, u, static.p, q)
    x_star = np.concatenate([q_star, np.zeros(c.n)])
    names = model.outputs.name_out()
    out = model.outputs(x_star, u, static.p)
    return x_star, float(out[names.index("potential_energy")]), u


def _axis_offset(model: CraneModel, static: StaticState) -> np.ndarray:
    return np.asarray(static.p[model.params.index("o_2")][:2], float)


def _predicted_sway(model: CraneModel, static: StaticState, x_end: np.ndarray, x_star: np.ndarray) -> float:
    c, n = model.coords, model.coords.n
    names = model.outputs.name_out()
    out = model.outputs(x_star, static.u, static.p)
    rope = float(out[names.index("rope_free_length")])
    g = float(static.p[model.params.index("g")][0])
    dr = x_end[c.load][:2] - x_star[c.load][:2]
    v = x_end[n + c.load.start : n + c.load.start + 2]
    return float(math.sqrt(dr @ dr + (v @ v) * rope / g))


_OPTIMIZERS: dict[tuple, SlewOptimizer] = {}


def slew_optimizer(
    model: CraneModel,
    spline: SplineSpec,
    collocation: CollocationOptions,
    jerk_weight: float,
    with_jerk_limit: bool,
    ipopt: IpoptOptions,
    compiled: bool = False,
) -> tuple[SlewOptimizer, bool]:
    """A cached `SlewOptimizer`, one NLP build per structure and transcription in a process; True if built now."""
    key = (model.structure, spline, collocation, jerk_weight, with_jerk_limit, ipopt, compiled)
    built_now = key not in _OPTIMIZERS
    if built_now:
        _OPTIMIZERS[key] = SlewOptimizer(model, spline, collocation, jerk_weight, with_jerk_limit, ipopt, compiled)
    return _OPTIMIZERS[key], built_now


@dataclass(frozen=True)
class OptimizationResult:
    """An optimised slewing profile with its verification.

    Attributes
    ----------
    success : Ipopt converged, the limits hold on a 1 ms grid, and the verification ran to t_end
    status : "ok", or why not ("ipopt: <status>", "verification: <status>", "limits: ...")
    nlp : the Ipopt solution (NLP prediction, timings)
    nlp_model : "full" or "reduced"
    build_s : NLP build time, s (0 when a cached build was used)
    verified : the full-model simulation of the profile (None if not run)
    metrics : metrics of the verified run (None if not run)
    """

    success: bool
    status: str
    nlp: NlpSolution
    nlp_model: str
    build_s: float
    verified: SimulationResult | None
    metrics: Metrics | None

    @property
    def drive(self) -> BSplineDrive:
        return self.nlp.drive


def nlp_problem(problem: Problem, model_choice: str | None = None) -> Problem:
    """The problem whose model the NLP uses: the full one, or the reduced one (rigid jib)."""
    choice = model_choice or problem.optimization.model
    if choice == "full":
        return problem
    if choice == "reduced":
        return with_values(problem, model__modes_y=0, model__modes_z=0)
    raise ValueError(f"the NLP model must be 'full' or 'reduced', got {choice!r}")


def optimize_slew(
    problem: Problem,
    *,
    model_choice: str | None = None,
    guess: Drive | NlpSolution | None = None,
    ipopt: IpoptOptions | None = None,
    crane: Crane | None = None,
    verify: bool = True,
    compiled: bool = False,
) -> OptimizationResult:
    """Optimise the slewing profile of a problem's manoeuvre and verify it with the full model.

    Parameters
    ----------
    problem : Problem
        Its [manoeuvre] (angle, T, t_end), [limits] and [optimization] tables define the NLP.
    model_choice : "full" or "reduced", optional
        Overrides [optimization].model.
    guess : Drive or NlpSolution, optional
        Initial guess or warm start.
    crane : Crane, optional
        The full-model crane of `problem`, if already built.
    verify : bool
        Simulate the optimum with the full model (required for success).
    compiled : bool
        Compiled per-point derivatives in the NLP (see `SlewOptimizer`).
    """
    opt, man, lim = problem.optimization, problem.manoeuvre, problem.limits
    _check_request(man.slew_angle, man.duration, lim.max_speed, lim.max_acceleration)  # before any build
    choice = model_choice or opt.model
    inner = nlp_problem(problem, choice)
    full = crane if crane is not None else build_crane(problem)
    # the full model's crane serves the NLP too; only the reduced NLP needs a crane of its own (modes, statics)
    nlp_crane = full if inner is problem else build_crane(inner)
    spline = SplineSpec(opt.n_coefficients, opt.spline_degree)
    colloc = CollocationOptions(intervals=opt.intervals, degree=opt.collocation_degree)
    ipopt = ipopt or IpoptOptions(max_iter=opt.max_iter)
    solver, built_now = slew_optimizer(
        nlp_crane.model, spline, colloc, opt.jerk_weight, lim.max_jerk is not None, ipopt, compiled
    )
    sol = solver.solve(
        nlp_crane.static, man.slew_angle, man.duration, lim.max_speed, lim.max_acceleration, lim.max_jerk, guess
    )
    build_s = solver.build_s if built_now else 0.0
    if not sol.success:
        return OptimizationResult(False, f"ipopt: {sol.status}", sol, choice, build_s, None, None)
    report = check_limits(sol.drive, man.duration, lim.max_speed, lim.max_acceleration, lim.max_jerk, dt=1e-3)
    if not report.ok:
        return OptimizationResult(False, "limits: " + "; ".join(report.violations), sol, choice, build_s, None, None)
    if not verify:
        return OptimizationResult(False, "not verified", sol, choice, build_s, None, None)
    sim_opts = problem.simulation
    verified = simulate(
        full.model,
        full.static,
        manoeuvre_drives(problem, sol.drive),
        man.t_end,
        SimulationOptions(method="cvodes", rtol=sim_opts.rtol, atol=sim_opts.atol, output_step=sim_opts.output_step),
    )
    if not verified.success:
        return OptimizationResult(False, f"verification: {verified.status}", sol, choice, build_s, verified, None)
    return OptimizationResult(True, "ok", sol, choice, build_s, verified, compute_metrics(verified))
