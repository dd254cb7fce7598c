"""Scenarios: the work both models are given (path, inputs, initial state, stop condition).

A scenario is either closed-loop (voltages from the line sensor through eq. 9) or open-loop
(voltages a function of time). Both models take the same `Scenario` object, so a comparison is
always of identical inputs.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from diffdrive.errors import UserError
from diffdrive.params import Params
from diffdrive.path import S_START, Path, s_curve, straight_line

# the paper's stop condition for the S-curve run: A reaches x >= 14.05 m
X_STOP_S_CURVE = 14.05  # m


@dataclass(frozen=True)
class Scenario:
    """One piece of work.

    name: CLI name. path: the reference line (also drawn in recordings). duration_s: default
    length of the run (for runs with `x_stop`: the time limit, an error if reached first).
    x_stop: end the run when A's x reaches it (None: run for duration_s). open_loop: voltages
    ``(p, t) -> (U1, U2)`` in volts, or None for closed-loop eq. (9). start: x, y, psi of A.
    """

    name: str
    path: Path
    duration_s: float
    x_stop: float | None = None
    open_loop: Callable[[Params, float], tuple[float, float]] | None = None
    start: tuple[float, float, float] = S_START
    description: str = ""

    @property
    def closed_loop(self) -> bool:
        return self.open_loop is None


def _equal_voltages(p: Params, t: float) -> tuple[float, float]:
    return p.U0, p.U0


def _zero_voltages(p: Params, t: float) -> tuple[float, float]:
    return 0.0, 0.0


def _registry() -> dict[str, Scenario]:
    return {
        "static": Scenario(
            "static", straight_line(), 2.0, open_loop=_zero_voltages,
            description="the robot at rest, no voltage: statics (each wheel carries Ns)"),
        "straight": Scenario(
            "straight", straight_line(), 5.0, open_loop=_equal_voltages,
            description="U1 = U2 = U0 from rest: straight acceleration (closed-form solution)"),
        "s-curve": Scenario(
            "s-curve", s_curve(), 30.0, x_stop=X_STOP_S_CURVE,
            description="the paper's line-following run (Figs. 3, 4) until x >= 14.05 m"),
    }


SCENARIOS = _registry()


def get(name: str) -> Scenario:
    try:
        return SCENARIOS[name]
    except KeyError:
        raise UserError(f"unknown scenario {name!r}; known: {', '.join(SCENARIOS)}") from None
