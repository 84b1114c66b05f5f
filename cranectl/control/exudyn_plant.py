"""The closed loop with the Exudyn model of `cranectl.verify` as the plant (``--plant exudyn``, extra ``[verify]``).

The controller meets genuinely different physics: geometrically exact beams for the jib, a reeving system for the
rope, Exudyn's own statics. The loop runs inside one Exudyn simulation: a pre-step user function calls the sensors,
the estimator and the NMPC at every control instant and sets the slewing command of the next period, which the
slewing drive's torque user function follows (phi_w(t) piecewise quadratic, as on the cranectl plant).

The luffing command l(t) (piecewise quadratic too) sets the cylinder's reference length and velocity offset before
every Exudyn step (`simulate_exudyn`'s ``cylinder``), so its force is cranectl's -(c_S (|AB| - l) + b_S (|AB|' - l')).

Wind: the drag F = 1/2 rho c_d A |v_rel| v_rel on the load as an Exudyn load force, from the load's velocity at the
start of every Exudyn step (held over the step, as the cylinder's command).

What this plant cannot do (refused, not approximated): an initial sway (it starts from its static state); the stroke and
drum sensors are not modelled (the EKF fuses the slewing encoder and the rope-angle sensor), and the record's
``cylinder_length`` is the commanded length (Exudyn's |AB| is not sensed). Plant-parameter errors of the scenario
apply as on the cranectl plant.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from cranectl.control.loop import (
    Controller,
    LoopResult,
    check_controller_model,
    clip_accelerations,
    controller_model,
    drive_limits,
    loop_metrics,
    loop_sensors,
    next_command,
    slew_target,
    timed_step,
)
from cranectl.control.metrics import RunRecord
from cranectl.control.plant import plant_problem
from cranectl.control.scenario import Scenario
from cranectl.drives.drive_set import DriveSet
from cranectl.model.crane import Crane, build_crane
from cranectl.problem.schema import Problem, ProblemError
from cranectl.verify.exudyn_model import ExudynOptions, simulate_exudyn

__all__ = ["run_exudyn_loop"]


class _CommandDrive:
    """phi_w(t) of the command segment in force: (t0, phi, rate, acceleration), extended past its end."""

    def __init__(self, phi0: float) -> None:
        self.segment = (0.0, phi0, 0.0, 0.0)
        self.history: list[tuple[float, float, float, float]] = []

    def set(self, t0: float, phi: float, rate: float, acc: float) -> None:
        self.segment = (t0, phi, rate, acc)
        self.history.append(self.segment)

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t0, phi, rate, acc = self.segment
        tau = np.asarray(t, float) - t0
        return phi + rate * tau + 0.5 * acc * tau**2, rate + acc * tau, np.full_like(tau, acc)

    @property
    def end_time(self) -> float:
        return 0.0

    def commands_at(self, t: np.ndarray) -> np.ndarray:
        """(k, 3) phi_w, rate, acceleration of the history at the times t."""
        starts = np.array([s[0] for s in self.history])
        idx = np.clip(np.searchsorted(starts, t + 1e-9) - 1, 0, len(self.history) - 1)
        seg = np.array(self.history)[idx]
        tau = t - seg[:, 0]
        return np.column_stack(
            [seg[:, 1] + seg[:, 2] * tau + 0.5 * seg[:, 3] * tau**2, seg[:, 2] + seg[:, 3] * tau, seg[:, 3]]
        )


def _slew_angle(read: Callable[[str], np.ndarray], phi0: float, previous: float) -> float:
    rc, ru = read("chassis_rot").reshape(3, 3), read("upper_rot").reshape(3, 3)
    rel = rc.T @ ru
    phi = math.atan2(rel[1, 0], rel[0, 0])
    return previous + math.remainder(phi - previous, 2 * math.pi)


def _drag(scenario: Scenario, t: float, v_load: np.ndarray) -> np.ndarray:
    """The wind's drag on the load, N: 1/2 rho c_d A |v_rel| v_rel, v_rel = v_wind - v_load, during the gust."""
    s = scenario
    if s.wind_end is None or not (s.wind_start <= t < s.wind_end):
        v_wind = np.zeros(3)
    else:
        v_wind = s.wind_speed * np.array([math.cos(s.wind_direction), math.sin(s.wind_direction), 0.0])
    v_rel = v_wind - np.asarray(v_load, float)
    return 0.5 * s.air_density * s.drag_area * float(np.linalg.norm(v_rel)) * v_rel


class _ExudynStepper:
    """The controller's side of the Exudyn run: at every control instant the sensors, the estimator and the NMPC
    (`pre_step`), the commands in force between them (`cylinder`, the slewing drive), and the run's record."""

    def __init__(self, problem: Problem, scenario: Scenario, crane: Crane, plant_crane: Crane, t_end: float, seed: int):
        self.problem, self.scenario, self.t_end = problem, scenario, t_end
        self.dt = problem.control.control_period
        self.sensors = loop_sensors(problem, scenario, seed, ("slew", "rope"))
        self.model = controller_model(problem, crane)
        check_controller_model(problem, self.model, "mpc")
        self.phi0, self.l0 = float(plant_crane.static.u[0]), float(plant_crane.static.l0)
        self.cmd = np.array([self.phi0, 0.0, self.l0, 0.0])
        self.ctrl = Controller(problem, crane, self.model, self.sensors, self.cmd)
        self.limits = drive_limits(problem)
        self.drive, self.luff = _CommandDrive(self.phi0), _CommandDrive(self.l0)
        self.accels = [np.zeros(2)]
        self.step_times: list[float] = []
        self.estimates: list[tuple[float, np.ndarray]] = []
        self.k, self.phi = 0, self.phi0

    def pre_step(self, t: float, read: Callable[[str], np.ndarray]) -> None:
        """At a control instant: sense, set the commands of the period, plan the next period's accelerations."""
        k, dt = self.k, self.dt
        if t < k * dt - 1e-9 or k * dt > self.t_end - 1e-9:
            return
        self.phi = _slew_angle(read, self.phi0, self.phi)
        outputs = {"phi": np.array([[self.phi]]), "load": read("load")[None, :3], "tip": read("tip")[None, :3]}
        self.sensors.record(np.array([k * dt]), outputs)
        c, a = self.cmd, self.accels[k]
        self.drive.set(k * dt, c[0], c[1], float(a[0]))
        self.luff.set(k * dt, c[2], c[3], float(a[1]))
        _, nxt = next_command(c, a, dt)
        target = (slew_target(self.problem, self.scenario, (k + 1) * dt), self.l0)
        u, estimate = timed_step(self.ctrl, k, self.accels, nxt, target, False, self.step_times)
        self.estimates.append((k * dt, estimate))
        self.accels.append(clip_accelerations(self.limits, nxt, u, dt))
        self.cmd, self.k = nxt, k + 1

    def cylinder(self, t: float) -> tuple[float, float]:
        """The commanded cylinder length (m) and rate (m/s) at t."""
        length, rate, _ = self.luff.evaluate(np.array([t]))
        return float(length[0]), float(rate[0])

    def record(self, t: np.ndarray, out: dict[str, np.ndarray]) -> RunRecord:
        """The run's record from the Exudyn outputs ``out`` at the times t, s."""
        command = np.column_stack([self.drive.commands_at(t), self.luff.commands_at(t)])
        est_t = np.array([e[0] for e in self.estimates])
        est_idx = np.clip(np.searchsorted(est_t, t + 1e-9) - 1, 0, len(est_t) - 1)
        zeros = np.zeros((t.size, 1))
        return RunRecord(
            t=t,
            command=command,
            outputs={
                "phi": np.asarray(out["phi"]).reshape(-1, 1),
                "psi": np.asarray(out["psi"]).reshape(-1, 1),
                "alpha": zeros,
                "cylinder_length": command[:, 3:4],  # commanded: Exudyn's |AB| is not sensed
                "load": out["load"],
                "tip": out["tip"],
                "rope_force": np.asarray(out["rope_force"]).reshape(-1, 1),
            },
            estimates=np.array([e[1] for e in self.estimates])[est_idx],
            state_names=self.model.state_names,
            step_times=np.array(self.step_times),
            deadline_misses=self.ctrl.misses,
            failed_steps=self.ctrl.failures,
            target=np.array([slew_target(self.problem, self.scenario, x) for x in t]),
        )


def run_exudyn_loop(
    problem: Problem, scenario: Scenario, *, crane: Crane | None = None, t_end: float | None = None, seed: int = 0
) -> LoopResult:
    """The NMPC closed loop on the Exudyn plant of a scenario (see the module docstring)."""
    wall0 = time.perf_counter()
    crane = crane or build_crane(problem)
    plant = plant_problem(problem, crane, scenario)
    plant_crane = crane if plant is problem else build_crane(plant)
    if scenario.initial_sway:
        raise ProblemError(scenario.source, "scenario.initial_sway", "the Exudyn plant starts from its static state")
    t_end = problem.manoeuvre.t_end if t_end is None else t_end
    stepper = _ExudynStepper(problem, scenario, crane, plant_crane, t_end, seed)

    def wind(t: float, v_load: np.ndarray) -> np.ndarray:
        return _drag(scenario, t, v_load)

    run = simulate_exudyn(
        plant,
        DriveSet(slew=stepper.drive),
        stepper.l0,
        plant_crane.static.l_u0,
        t_end,
        ExudynOptions(output_step=problem.simulation.output_step),
        stepper.pre_step,
        stepper.cylinder,
        wind if scenario.wind_end is not None else None,
    )
    if not run.result.success:
        raise RuntimeError("the Exudyn plant's run did not reach its end")
    record = stepper.record(run.result.t, run.result.outputs)
    metrics = loop_metrics(record, problem, scenario, "mpc", "exudyn")
    return LoopResult(record=record, metrics=metrics, wall_s=time.perf_counter() - wall0)
