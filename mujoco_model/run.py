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

from mujoco_model import kernel
from mujoco_model.columns import EXTRA_COLUMNS, columns
from mujoco_model.settings import DEFAULT, MujocoSettings
from mujoco_model.simulation import Simulation
from robot.errors import UserError
from robot.params import LOG_RATE_HZ, Params
from robot.path import Path
from robot.results import Event, RunResult
from robot.runs import PROGRESS_EVERY_TICKS, VoltageFn, log_every, open_loop, result, stepping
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
        "mujoco": {"timestep_s": s.timestep,
                   **stepping(p, sim.nstep, every, sim.steps, wall, wall_settled - wall0)},
    }
    if not record:
        return RunResult(name, "mujoco", p, {"t_s": np.array([sim.t])}, [Event(sim.t, "end", end_detail)], extra)
    cols, events = columns(p, sim, path, raw, readings, voltages is None)
    return result(name, "mujoco", p, cols, events, extra, end_detail)


def _loop(p: Params, sim: Simulation, path: Path, voltages: VoltageFn | None, duration_s: float,
          x_stop: float | None, every: int, record: bool, progress=None):
    """The control loop: ticks 0 .. n (t = k dt_tick), inputs from the closed loop or `voltages`,
    a raw row every `every` ticks and at the end, compiled (`Simulation.advance`) in chunks of
    PROGRESS_EVERY_TICKS ticks (the open-loop voltages of a chunk are computed before it). Returns
    the raw rows (None if not `record`), the closed loop's sensor readings per row (Delta, sensor x,
    sensor y, lost) and how the run ended (None: `x_stop` not reached)."""
    n_ticks = int(math.ceil(duration_s / sim.dt_tick - 1e-9))
    buf = np.empty((n_ticks // every + 2, sim._nraw)) if record else None
    readings = np.zeros((n_ticks // every + 2, 4))
    end_detail = f"t = {duration_s:g} s reached" if x_stop is None else None
    dt_tick = sim.dt_tick
    sim.nrow = 0
    for k0 in range(0, n_ticks + 1, PROGRESS_EVERY_TICKS):
        k1 = min(k0 + PROGRESS_EVERY_TICKS, n_ticks + 1)
        if progress is not None:
            progress(k0 * dt_tick, duration_s, steps=sim.steps)
        U = None if voltages is None else np.array([open_loop(p, voltages, k * dt_tick) for k in range(k0, k1)])
        status, k = sim.advance(k0, k1, U, buf, readings, n_ticks=n_ticks, every=every, path=path, x_stop=x_stop)
        if status == kernel.X_STOP:
            end_detail = f"x of A = {sim.d.qpos[0]:.4f} m >= x_stop = {x_stop:g} m"
        if status != kernel.DONE:
            if record and (status == kernel.X_STOP or k % every == 0):
                sim.record(buf[sim.nrow], k * dt_tick)
                sim.nrow += 1
            break
    nrow = sim.nrow
    return (buf[:nrow] if record else None), (readings[:nrow] if voltages is None else None), end_detail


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
