"""Run the Drake contact model: scenarios, custom open-loop inputs, custom paths.

The same work as ``mujoco_model.run``: the shared controller (``robot.sensor`` + eq. (9) of
``robot.controller``) sampled at ``p.control_rate`` and held for the control period, or
open-loop voltages ``voltages(p, t)`` sampled at the same ticks. Between two ticks the Drake
`Simulator` advances one control period (``nstep`` plant steps) with every input held. The robot,
its stepping and its rolling resistance are ``drake_model.simulation``; the raw log rows become
columns in ``drake_model.columns``.

A run fails loudly (``UserError`` naming the time) on a Drake solver failure, a NaN or an
exploding state; it never returns a result that looks valid.
"""

from __future__ import annotations

import math
import time as _time

import numpy as np

from drake_model.columns import EXTRA_COLUMNS, columns
from drake_model.settings import DEFAULT, DrakeSettings
from drake_model.simulation import Simulation, quat_to_rpy
from drake_model.ticker import Ticker
from robot import controller, sensor
from robot.errors import UserError
from robot.params import LOG_RATE_HZ, Params
from robot.path import Path
from robot.results import RunResult
from robot.runs import VoltageFn, log_every, open_loop, result, stepping
from robot.scenarios import Scenario

__all__ = ["EXTRA_COLUMNS", "Simulation", "run", "run_scenario"]  # EXTRA_COLUMNS, Simulation: re-exported


def run(p: Params, path: Path, *, voltages: VoltageFn | None = None, duration_s: float,
        x_stop: float | None = None, start: tuple[float, float, float] | None = None,
        settings: DrakeSettings | None = None, log_rate_hz: float = LOG_RATE_HZ,
        initial_velocity: tuple[float, float] = (0.0, 0.0), name: str = "custom", progress=None) -> RunResult:
    """Run the Drake model on `path` (the pure function API, as ``mujoco_model.run.run``).

    voltages: ``(p, t) -> (U1, U2)`` open-loop inputs (clipped to +-p.U_max), or None for the
    closed loop of eq. (9) (line sensor + controller, at ``p.control_rate``). x_stop: stop when
    A's x >= x_stop (an error if `duration_s` runs out first). initial_velocity: (V, Omega) of a
    rolling start, wheels rolling without slip.
    """
    every = log_every(p, duration_s, log_rate_hz)
    s = settings or DEFAULT
    wall0 = _time.perf_counter()
    sim = Simulation(p, path, s, start)
    if tuple(initial_velocity) != (0.0, 0.0):
        sim.place(sim.start, *(float(v) for v in initial_velocity))
    wall_settled = _time.perf_counter()
    raw, readings, end_detail = _loop(p, sim, path, voltages, duration_s, x_stop, every, progress=progress)
    sim.check()
    if end_detail is None:
        x = sim.state()
        raise UserError(f"Drake run {name!r}: duration {duration_s:g} s ran out before x of A reached "
                        f"x_stop = {x_stop:g} m (x = {x[sim._cq + 4]:.4f} m)")
    wall = _time.perf_counter() - wall_settled
    extra = {
        "drake_settings": s.to_dict(),
        "drake": {"time_step_s": s.time_step, **stepping(p, sim.nstep, every, sim.steps, wall, wall_settled - wall0),
                  "drake_version": _drake_version()},
    }
    cols, events = columns(p, sim, path, raw, readings, voltages is None)
    return result(name, "drake", p, cols, events, extra, end_detail)


def _loop(p: Params, sim: Simulation, path: Path, voltages: VoltageFn | None, duration_s: float,
          x_stop: float | None, every: int, progress=None):
    """The control loop: ticks 0 .. n (t = k dt_tick), inputs from the closed loop or `voltages`,
    a raw row every `every` ticks and at the end (driven by `drake_model.ticker.Ticker`). Returns
    the raw rows, the closed loop's sensor readings per row and how the run ended (None: `x_stop`
    not reached)."""
    n_ticks = int(math.ceil(duration_s / sim.dt_tick - 1e-9))
    xq = sim._cq + 4  # index of A's x in the positions
    last_sign = 1.0

    def closed_loop(k: int, t: float, x: np.ndarray):
        nonlocal last_sign
        psi = float(quat_to_rpy(x[sim._cq:sim._cq + 4])[2])
        Delta, raw, sx, sy = sensor.read_scalar(p, path, float(x[xq]), float(x[xq + 1]), psi, last_sign)
        if Delta != 0:
            last_sign = math.copysign(1.0, Delta)
        U1, U2 = controller.voltages(p, float(Delta))  # eq. (9), its float path
        return U1, U2, (Delta, sx, sy, sensor.lost_scalar(Delta, raw))

    def open_loop_inputs(k: int, t: float, x: np.ndarray):
        U1, U2 = open_loop(p, voltages, t)
        return U1, U2, None

    inputs = closed_loop if voltages is None else open_loop_inputs
    return Ticker(sim, n_ticks, every, inputs, duration_s, x_stop, progress).run()


def _drake_version() -> str | None:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("drake")
    except PackageNotFoundError:
        return None


def run_scenario(p: Params, scenario: Scenario, duration_s: float | None = None,
                 settings: DrakeSettings | None = None, log_rate_hz: float = LOG_RATE_HZ, progress=None) -> RunResult:
    """Run one of ``robot.scenarios.SCENARIOS`` (or any `Scenario`) on the Drake model: its
    path, open-loop voltages (or the closed loop), start pose, rolling start, duration, x_stop."""
    if not isinstance(scenario, Scenario):
        raise UserError(f"run_scenario needs a Scenario, got {type(scenario).__name__}")
    return run(p, scenario.path, voltages=scenario.open_loop,
               duration_s=scenario.duration_s if duration_s is None else duration_s,
               x_stop=scenario.x_stop, start=scenario.start, settings=settings,
               log_rate_hz=log_rate_hz, name=scenario.name,
               initial_velocity=tuple(getattr(scenario, "initial_velocity", (0.0, 0.0))), progress=progress)
