"""The DC motors as Drake PD-controlled actuators (Drake has no motor element).

Each wheel's motor is the circuit of eq. (3), L di/dt + R i + n c phidot = U, with wheel torque
n c i (gear n, electromechanical constant c). Its electrical time constant L/R = 0.2 ms is far
below the 1 ms step, so the current is taken quasi-static (L -> 0): i = (U - n c phidot) / R and

    tau = n c U / R - (n c)^2 phidot / R.

That is a viscous damper towards a desired wheel speed: tau = Kd (w_d - phidot) with

    Kd = (n c)^2 / R   (N m s/rad),   w_d = U / (n c)   (rad/s, the free-running speed),

and no feed-forward. Drake's PD-controlled actuator with Kp = 0 computes exactly
tau = -Kd (v - v_d) in *joint* coordinates (its actuation, gains and effort limits are not
scaled by the actuator's gear ratio: the gear ratio enters only the reflected rotor inertia
n^2 Jry), and its discrete solver treats the damper implicitly: within a step the torque uses the
wheel speed at the step's end, so the stiff back-EMF damping is unconditionally stable.
`tests/test_drake_model.py` checks this torque law against the formula.
"""

from __future__ import annotations

from robot.params import Params


def damping_gain(p: Params) -> float:
    """Kd = (n c)^2 / R, N m s/rad: the back-EMF's damping of the wheel through the resistor."""
    return (p.n * p.c) ** 2 / p.R


def desired_speed(p: Params, U: float) -> float:
    """w_d = U / (n c), rad/s: the wheel speed at which the motor gives no torque (back-EMF = U)."""
    return U / (p.n * p.c)


def current(p: Params, U, phidot):
    """i = (U - n c phidot) / R, A: the quasi-static armature current (L neglected)."""
    return (U - p.n * p.c * phidot) / p.R


def torque(p: Params, U, phidot):
    """tau = n c i = n c U / R - (n c)^2 phidot / R, N m on the wheel."""
    return p.n * p.c * current(p, U, phidot)
