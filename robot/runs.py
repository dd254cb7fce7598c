"""What every engine's run shares before and around its control loop: the checks of a run's
arguments, the open-loop inputs with the driver limit, how often the progress callback is
called, the stepping figures of a run and its result with the observed onsets
(`mujoco_model.run`, `drake_model.run`)."""

from __future__ import annotations

from collections.abc import Callable

from robot import onsets
from robot.controller import limit
from robot.errors import UserError
from robot.params import Params
from robot.results import Event, RunResult

VoltageFn = Callable[[Params, float], tuple[float, float]]

# control ticks between two calls of a run's progress callback (diffdrive.progress): 0.1 s of
# simulated time at 1 kHz, so the callback costs nothing measurable
PROGRESS_EVERY_TICKS = 100


def log_every(p: Params, duration_s: float, log_rate_hz: float) -> int:
    """Check a run's Params, duration and log rate; the number of control ticks between log rows."""
    if not isinstance(p, Params):
        raise UserError(f"run needs a Params object, got {type(p).__name__}")
    if not duration_s > 0:
        raise UserError(f"duration {duration_s} s: must be > 0")
    if not 0 < log_rate_hz <= p.control_rate:
        raise UserError(f"log rate {log_rate_hz} Hz: must be > 0 and at most the control rate {p.control_rate} Hz")
    return max(1, int(round(p.control_rate / log_rate_hz)))


def open_loop(p: Params, voltages: VoltageFn, t: float) -> tuple[float, float]:
    """The open-loop voltages at time t as floats, within the driver limit |U| <= U_max."""
    U1, U2 = voltages(p, t)
    return limit(p, float(U1), float(U2))


def stepping(p: Params, nstep: int, every: int, steps: int, wall_s: float, build_s: float) -> dict:
    """An engine run's stepping figures (its ``extra[engine]`` after the engine's own step size):
    steps per control tick, rates, step count, wall times (s) and steps per second."""
    return {"steps_per_control_tick": nstep, "control_rate_hz": p.control_rate,
            "log_rate_hz": p.control_rate / every, "steps": steps, "wall_s": wall_s,
            "build_and_settle_wall_s": build_s, "steps_per_second": steps / wall_s if wall_s > 0 else None}


def result(name: str, model: str, p: Params, cols: dict, events: list[Event], extra: dict,
           end_detail: str) -> RunResult:
    """An engine run's result: its columns and events, the observed onsets of `robot.onsets` (the
    same definitions for every engine) and the run's end, events in time order."""
    events = events + onsets.attach(p, cols, extra)  # lift-off, saturation, sliding
    events.append(Event(float(cols["t_s"][-1]), "end", end_detail))
    events.sort(key=lambda e: e.t_s)
    return RunResult(name, model, p, cols, events, extra)
