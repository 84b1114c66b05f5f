"""Simulation of the crane model: fixed-step RK4 (the paper's method) and adaptive CVODES.

Both integrate the same model Functions from the static state over a uniform output grid, in chunks (for progress
reports and early detection of divergence), with the load's ground contact as a hybrid system: the events of
`cranectl.model.contact` are watched on the output grid, located between samples and the mode switched there
(`cranectl.simulation.events`). The integration of one mode is `cranectl.simulation.stepper`.

Symbols
-------
x = (w, w') : state; u(t) : drive inputs (phi_w, phi_w', alpha_w, alpha_w', l, l'); p : parameters
dt : output step, s; h : RK4 step, s (dt is a whole multiple of h)
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from cranectl.drives.drive_set import DriveSet
from cranectl.model.contact import SLIDE
from cranectl.model.contact import initial_mode as _initial_mode
from cranectl.model.crane_model import CraneModel
from cranectl.model.statics import StaticState
from cranectl.problem.options import MAX_OUTPUT_SAMPLES, MAX_RK4_SUBSTEPS, METHODS, SimulationOptions
from cranectl.simulation.compiled_model import fast_model
from cranectl.simulation.events import ContactWatch, first_crossing, watched_crossing
from cranectl.simulation.grid_outputs import grid_outputs
from cranectl.simulation.result import ContactEvent, SimulationResult
from cranectl.simulation.stepper import Stepper

__all__ = ["METHODS", "SimulationOptions", "simulate"]

# A state above this (in any coordinate or velocity) counts as diverged
_DIVERGED = 1e8


def simulate(
    model: CraneModel,
    static: StaticState,
    drives: DriveSet,
    t_end: float,
    options: SimulationOptions | None = None,
    progress: Callable[[float], None] | None = None,
    initial_state: np.ndarray | None = None,
) -> SimulationResult:
    """Simulate the crane from its static state under the given drive functions.

    Parameters
    ----------
    model : CraneModel
    static : StaticState
        Initial state (static equilibrium) and parameters.
    drives : DriveSet
    t_end : float
        End of the simulated time, s.
    options : SimulationOptions
    progress : callable, optional
        Called with the fraction of t_end done after each chunk.
    initial_state : (2n,) array, optional
        Start here instead of the static state (its parameters and l0 are still used).

    Returns
    -------
    SimulationResult
        `success` is False (with `status` and `message`) when the integrator fails or the state diverges; the
        result then holds the motion up to the last good sample.
    """
    opts = options or SimulationOptions()
    _check_start(model, static, drives, t_end, opts)
    n_out, dt = _output_grid(t_end, opts)
    t_compile = time.perf_counter()
    fast = fast_model(model, opts.compiled, jacobian=opts.method == "cvodes")
    t_compile = time.perf_counter() - t_compile
    stepper = Stepper(model, fast.contact, drives, static.l0, opts)
    p = np.asarray(static.p, float)
    z_g = float(p[model.params.index("z_g")][0])
    watch = ContactWatch(stepper, fast.contact, drives, static.l0, p, z_g, model.coords.n, model.coords.load)
    run = _Run.start(watch, static, n_out, dt, initial_state)
    wall0 = time.perf_counter()
    run.integrate(max(1, min(n_out, round(opts.chunk / dt))), progress)
    wall = time.perf_counter() - wall0 - stepper.build_s
    keep = run.i + 1
    outputs = grid_outputs(fast.model, run.states[:keep], run.u_grid[:keep], p)
    return _result(run, model, fast.compiled, outputs, opts, t_end, wall, t_compile)


def _check_start(
    model: CraneModel, static: StaticState, drives: DriveSet, t_end: float, opts: SimulationOptions
) -> None:
    """A simulated time, a static state and drives that fit together, and not too many output samples."""
    if not (math.isfinite(t_end) and t_end > 0):
        raise ValueError(f"t_end must be a positive number of seconds, got {t_end}")
    phi_w0 = float(drives.slew.evaluate(np.array([0.0]))[0][0])
    phi_static = static.input("phi_w")
    if abs(phi_w0 - phi_static) > 1e-9:
        raise ValueError(
            f"the slew drive starts at {phi_w0:.6g} rad but the static state has phi_w = {phi_static:.6g} rad"
        )
    if not all(np.all(np.isfinite(v)) for v in (static.x, static.u, static.p)):
        raise ValueError("the static state is not finite (NaN or inf): the crane has no static equilibrium")
    if not t_end / opts.output_step <= MAX_OUTPUT_SAMPLES:
        raise ValueError(
            f"t_end / output_step = {t_end:g} s / {opts.output_step:g} s is more than {MAX_OUTPUT_SAMPLES} output "
            "samples; raise simulation.output_step or shorten the simulated time"
        )


def _output_grid(t_end: float, opts: SimulationOptions) -> tuple[int, float]:
    """Number of output intervals and their length dt (s): dt divides t_end, and for RK4 it is a whole number of
    steps h (h itself rounded to fit where needed)."""
    n_out = max(1, round(t_end / opts.output_step))
    dt = t_end / n_out
    if opts.method == "rk4":
        if not dt / opts.step <= MAX_RK4_SUBSTEPS:
            raise ValueError(
                f"output_step / step = {dt:g} s / {opts.step:g} s is more than {MAX_RK4_SUBSTEPS} RK4 steps per output "
                "interval; raise simulation.step or lower simulation.output_step"
            )
        k_sub = max(1, round(dt / opts.step))
        dt = k_sub * opts.step if abs(k_sub * opts.step - dt) > 1e-12 * dt else dt
        n_out = max(1, round(t_end / dt))
        dt = t_end / n_out
    return n_out, dt


@dataclass
class _Run:
    """The state of one simulation run on the output grid: samples 0..i are done, in the contact mode `mode`."""

    watch: ContactWatch
    t_grid: np.ndarray
    u_grid: np.ndarray
    states: np.ndarray
    modes: np.ndarray
    mode: int
    dt: float
    events: list[ContactEvent] = field(default_factory=list)
    i: int = 0
    status: str = "ok"
    message: str = ""

    @staticmethod
    def start(
        watch: ContactWatch, static: StaticState, n_out: int, dt: float, initial_state: np.ndarray | None
    ) -> _Run:
        """A run at sample 0: the static state (or `initial_state`) in the contact mode its events give."""
        n = watch.n
        states = np.empty((n_out + 1, 2 * n))
        x_init = static.x if initial_state is None else np.asarray(initial_state, float)
        if x_init.shape != (2 * n,) or not np.all(np.isfinite(x_init)):
            raise ValueError(f"initial_state must be {2 * n} finite numbers")
        states[0] = x_init
        t_grid = np.arange(n_out + 1) * dt
        u_grid = watch.drives.evaluate(t_grid, static.l0)
        mode = _initial_mode(watch.values(states[0], u_grid[0]))
        modes = np.zeros(n_out + 1, dtype=np.int8)
        modes[0] = mode
        return _Run(watch, t_grid, u_grid, states, modes, mode, dt)

    @property
    def n_out(self) -> int:
        return self.t_grid.size - 1

    def integrate(self, per_chunk: int, progress: Callable[[float], None] | None) -> None:
        """Run to the end of the grid, or to the first failure (then `status` and `message` say why)."""
        while self.i < self.n_out:
            count = min(per_chunk, self.n_out - self.i)
            if self.mode == SLIDE:
                # A sliding load cannot stop sooner than speed / (largest deceleration): sample-wise event watching
                # is safe for half of that; closer to the stop, step in shrinking spans (friction stops it in ms).
                count = min(count, self.watch.slide_samples(self.states[self.i], self.u_grid[self.i], self.dt))
                count = 2 ** int(math.log2(count)) if count >= 2 else count  # few distinct integrators to build
            try:
                if self.mode == SLIDE and count < 2:
                    self._advance_interval(None)
                elif not self._chunk(count):
                    break
            except RuntimeError as err:
                self.status, self.message = _failure(err, self.t_grid[self.i])
                break
            if progress is not None:
                progress(self.i / self.n_out)

    def _accept(self, block: np.ndarray) -> None:
        """Take the samples `block` (k, 2n) after sample i, in the current mode."""
        k = block.shape[0]
        self.states[self.i + 1 : self.i + 1 + k] = block
        self.modes[self.i + 1 : self.i + 1 + k] = self.mode
        self.i += k

    def _advance_interval(self, crossing: tuple[str, float] | None) -> None:
        """Sample i + 1 through every event in the interval (`crossing`: one known to be crossed in it)."""
        i, watch = self.i, self.watch
        self.mode, self.states[i + 1] = watch.advance(
            self.mode, self.states[i], self.t_grid[i], self.t_grid[i + 1], self.events, crossing
        )
        self.modes[i + 1] = self.mode
        self.i += 1

    def _chunk(self, count: int) -> bool:
        """Integrate `count` samples in the current mode, up to the first event crossed (then through it). False
        if the state diverged."""
        i, watch, mode = self.i, self.watch, self.mode
        block = watch.stepper.chunk(mode, self.states[i], self.t_grid[i], watch.p, count, self.dt).T
        finite = np.all(np.isfinite(block), axis=1) & (np.max(np.abs(block), axis=1) < _DIVERGED)
        if not np.all(finite):
            self._accept(block[: int(np.argmin(finite))])
            self.status = "diverged"
            self.message = f"the state became non-finite or unbounded near t = {self.t_grid[self.i] + self.dt:.3f} s"
            return False
        ev = watch.stepper.events(block, self.u_grid[i + 1 : i + 1 + count], watch.p, mode)
        prev = np.vstack([watch.values(self.states[i], self.u_grid[i]), ev[:-1]])
        hit = first_crossing(prev, ev, mode)
        if hit is None:
            self._accept(block)
            return True
        self._accept(block[:hit])
        # a sliding load, and a load left in the air on the ground, need watching to the next grid time
        self._advance_interval((watched_crossing(prev[hit], ev[hit], mode)[0], self.dt))
        return True


def _result(
    run: _Run,
    model: CraneModel,
    compiled: bool,
    outputs: dict[str, np.ndarray],
    opts: SimulationOptions,
    t_end: float,
    wall: float,
    t_compile: float,
) -> SimulationResult:
    """The result of a run, up to its last good sample (`compiled`: the ODE ran as compiled C)."""
    stepper = run.watch.stepper
    keep = run.i + 1
    return SimulationResult(
        t=run.t_grid[:keep],
        states=run.states[:keep],
        inputs=run.u_grid[:keep],
        outputs=outputs,
        coordinate_names=model.coords.names,
        modes=run.modes[:keep],
        events=tuple(run.events),
        slew_end=run.watch.drives.end,
        method=opts.method,
        success=run.status == "ok",
        status=run.status,
        message=run.message,
        wall_s=wall,
        build_s=stepper.build_s + t_compile,  # the compile time is in build_s, never in wall_s
        n_steps=stepper.n_steps,
        meta={
            "t_end": t_end,
            "output_step": run.dt,
            "step": opts.step,
            "rtol": opts.rtol,
            "atol": opts.atol,
            "compiled": stepper.rk4_compiled if opts.method == "rk4" else compiled,
            "compile_s": stepper.compile_s + t_compile,
        },
    )


def _failure(err: RuntimeError, t: float) -> tuple[str, str]:
    text = str(err)
    if "TOO_MUCH_WORK" in text or "too much work" in text.lower() or "mxstep" in text.lower():
        return "too many steps", f"the integrator needed too many steps after t = {t:.3f} s"
    return "solver error", f"the integrator failed after t = {t:.3f} s: {text.splitlines()[-1][:200]}"
