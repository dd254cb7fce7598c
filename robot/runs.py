"""What every engine's run shares before and around its control loop: the checks of a run's
arguments, the open-loop inputs with the driver limit, and how often the progress callback is
called (`mujoco_model.run`, `drake_model.run`)."""

from __future__ import annotations

from collections.abc import Callable

from robot.controller import limit
from robot.errors import UserError
from robot.params import Params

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
