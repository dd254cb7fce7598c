"""Run the MuJoCo contact model: scenarios, custom open-loop inputs, custom paths.

The controller is the shared one (``robot.sensor`` + eq. (9) of ``robot.controller``),
sampled at ``p.control_rate`` Hz and held between samples (zero-order hold); between two control
ticks MuJoCo advances ``nstep = 1 / (control_rate * timestep)`` steps in one ``mj_step`` call.
The robot and its stepping are ``mujoco_model.simulation`` (rolling resistance is explained
there); the raw log rows become columns in ``mujoco_model.columns``.

A run fails loudly (``UserError`` naming the time and MuJoCo's warning) on any MuJoCo warning, a
NaN or an exploding state; it never returns a result that looks valid.
"""

from __future__ import annotations

import math
import time as _time

import numpy as np
from numba import boolean, float64, njit, types

from mujoco_model.columns import EXTRA_COLUMNS, columns
from mujoco_model.settings import DEFAULT, MujocoSettings
from mujoco_model.simulation import Simulation
from robot import controller, onsets, sensor
from robot.errors import UserError
from robot.params import LOG_RATE_HZ, Params
from robot.path import TABLES, Path
from robot.results import Event, RunResult
from robot.runs import PROGRESS_EVERY_TICKS, VoltageFn, log_every, open_loop
from robot.scenarios import Scenario

__all__ = ["EXTRA_COLUMNS", "Simulation", "run", "run_scenario"]  # EXTRA_COLUMNS, Simulation: re-exported


def run(p: Params, path: Path, *, voltages: VoltageFn | None = None, duration_s: float,
        x_stop: float | None = None, start: tuple[float, float, float] | None = None,
        settings: MujocoSettings | None = None, log_rate_hz: float = LOG_RATE_HZ,
        initial_velocity: tuple[float, float] = (0.0, 0.0), actuation: bool = True,
        name: str = "custom", record: bool = True, progress=None) -> RunResult:
    """Run the MuJoCo model on `path` (the pure function API used by scenarios and sweeps).

    voltages: ``(p, t) -> (U1, U2)`` open-loop inputs, or None for the closed loop of eq. (9)
    (line sensor + controller, at ``p.control_rate``). x_stop: stop when A's x >= x_stop (an
    error if `duration_s` runs out first). initial_velocity: (V, Omega) of a rolling start.
    actuation=False disconnects the motors (open circuit: no current, no back-EMF braking).
    record=False skips logging (only for measuring the cost of logging).
    """
    every = log_every(p, duration_s, log_rate_hz)
    s = settings or DEFAULT
    wall0 = _time.perf_counter()
    sim = Simulation(p, path, s, start)
    if not actuation:  # motors disconnected: no transmission, so neither torque nor back-EMF
        sim.m.actuator_gear[:2, 0] = 0.0
    if initial_velocity != (0.0, 0.0):
        sim.place(sim.start, *initial_velocity)
    wall_settled = _time.perf_counter()
    raw, readings, end_detail = _loop(p, sim, path, voltages, duration_s, x_stop, every, record, progress=progress)
    sim.check()  # the ticks since the last periodic check
    if end_detail is None:
        raise UserError(f"MuJoCo run {name!r}: duration {duration_s:g} s ran out before x of A reached "
                        f"x_stop = {x_stop:g} m (x = {sim.d.qpos[0]:.4f} m)")
    wall = _time.perf_counter() - wall_settled
    extra = {
        "mujoco_settings": s.to_dict(),
        "mujoco": {
            "timestep_s": s.timestep, "steps_per_control_tick": sim.nstep, "control_rate_hz": p.control_rate,
            "log_rate_hz": p.control_rate / every, "steps": sim.steps, "wall_s": wall,
            "build_and_settle_wall_s": wall_settled - wall0,
            "steps_per_second": sim.steps / wall if wall > 0 else None,
        },
    }
    if not record:
        return RunResult(name, "mujoco", p, {"t_s": np.array([sim.t])}, [Event(sim.t, "end", end_detail)], extra)
    cols, events = columns(p, sim, path, raw, readings, voltages is None)
    events += onsets.attach(p, cols, extra)  # lift-off, saturation, sliding: the shared definitions
    events.append(Event(float(cols["t_s"][-1]), "end", end_detail))
    events.sort(key=lambda e: e.t_s)
    return RunResult(name, "mujoco", p, cols, events, extra)


def _loop(p: Params, sim: Simulation, path: Path, voltages: VoltageFn | None, duration_s: float,
          x_stop: float | None, every: int, record: bool, progress=None):
    """The control loop: ticks 0 .. n (t = k dt_tick), inputs from the closed loop or `voltages`,
    a raw row every `every` ticks and at the end. Returns the raw rows (None if not `record`), the
    closed loop's sensor readings per row and how the run ended (None: `x_stop` not reached)."""
    n_ticks = int(math.ceil(duration_s / sim.dt_tick - 1e-9))
    buf = np.empty((n_ticks // every + 2, sim._nraw)) if record else None
    nrow = 0
    readings = []
    last_sign = 1.0
    end_detail = f"t = {duration_s:g} s reached" if x_stop is None else None
    d = sim.d
    qpos = d.qpos
    dt_tick = sim.dt_tick
    for k in range(n_ticks + 1):
        t = k * dt_tick  # exact tick times for the inputs (voltage steps land on their tick)
        if progress is not None and k % PROGRESS_EVERY_TICKS == 0:
            progress(t, duration_s, steps=sim.steps)
        if x_stop is not None and qpos[0] >= x_stop:
            end_detail = f"x of A = {d.qpos[0]:.4f} m >= x_stop = {x_stop:g} m"
            if record:
                sim.record(buf[nrow], t)
                nrow += 1
                readings.append(_reading_row(p, path, qpos, last_sign) if voltages is None else None)
            break
        if voltages is None:
            rd = _reading_row(p, path, qpos, last_sign)
            Delta = rd[0]
            if Delta != 0:
                last_sign = math.copysign(1.0, Delta)
            U1, U2 = controller.voltages(p, Delta)  # eq. (9), its float path
        else:
            rd = None
            U1, U2 = open_loop(p, voltages, t)
        log_row = record and k % every == 0
        if log_row:
            readings.append(rd)
        if k == n_ticks:
            if log_row:
                d.ctrl[0], d.ctrl[1] = U1, U2
                sim.record(buf[nrow], t)
                nrow += 1
            break
        if log_row:
            sim.tick(U1, U2, buf[nrow], t)
            nrow += 1
        else:
            sim.tick(U1, U2)
    return (buf[:nrow] if record else None), readings, end_detail


def _reading_row(p: Params, path: Path, qpos: np.ndarray, last_sign: float) -> tuple:
    """The sensor reading at the pose in `qpos` (MuJoCo's, free joint first): (Delta, sensor x,
    sensor y, line lost); one compiled call per control tick."""
    lines, arcs = path._scalar_pieces
    return _reading_kernel(qpos, lines, arcs, p.sensor_distance, p.sensor_halfwidth, last_sign)


@njit(types.Tuple((float64, float64, float64, boolean))(float64[::1], *TABLES, float64, float64, float64), cache=True)
def _reading_kernel(qpos, lines, arcs, distance, halfwidth, last_sign):
    """`sensor.read_kernel` at A's pose in MuJoCo's qpos (x, y, z, quaternion w x y z)."""
    w, x, y, z = qpos[3], qpos[4], qpos[5], qpos[6]
    psi = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))  # the yaw of `simulation.quat_to_rpy`
    Delta, raw, sx, sy = sensor.read_kernel(lines, arcs, qpos[0], qpos[1], psi, distance, halfwidth, last_sign)
    return Delta, sx, sy, not abs(raw) <= abs(Delta) + 1e-12  # sensor.lost_scalar


def run_scenario(p: Params, scenario: Scenario, duration_s: float | None = None,
                 settings: MujocoSettings | None = None, log_rate_hz: float = LOG_RATE_HZ, progress=None) -> RunResult:
    """Run one of ``robot.scenarios.SCENARIOS`` (or any `Scenario`) on the MuJoCo model.

    Uses the scenario's path, open-loop voltages (or the closed loop), start pose, rolling start
    (``initial_velocity``), duration and ``x_stop``. Its ``breaks`` (voltage jumps) need no
    special treatment: inputs are sampled at the control ticks, and a jump at a tick time takes
    effect at that tick."""
    if not isinstance(scenario, Scenario):
        raise UserError(f"run_scenario needs a Scenario, got {type(scenario).__name__}")
    return run(p, scenario.path, voltages=scenario.open_loop,
               duration_s=scenario.duration_s if duration_s is None else duration_s,
               x_stop=scenario.x_stop, start=scenario.start, settings=settings,
               log_rate_hz=log_rate_hz, name=scenario.name,
               initial_velocity=tuple(getattr(scenario, "initial_velocity", (0.0, 0.0))), progress=progress)
