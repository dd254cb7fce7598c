"""Linearised closed loop of line following on a straight line (ours; the design basis of the
sensor geometry and of the unit of k, derived in ``docs/path_sensor_controller.md``).

Small deviations from straight motion at speed V along the line: e = lateral offset of A,
theta = heading error, Omega = yaw rate, i_d = i1 - i2. With both wheels rolling forward,
eqs. (2), (3), (4), (5) and (9) linearise to

    e'      = V theta
    theta'  = Omega
    J_e Omega' = (n c l / r) i_d - D Omega,      D   = m_g a V + delta (m1+2mk) h V / r
                                                 J_e = J + delta (m1+2mk) h a / r
    L i_d'  = 2 k_SI Delta - R i_d - 2 (n c / r) l Omega,   Delta = -(e + d theta)

The term m_g a V (the V Omega term of eq. 3) is the only real yaw damping: back-EMF adds
2 (n c l / r)^2 / R, which `D` includes through the circuit row, and the load transfer of eq. (5)
adds the delta term (the faster the robot, the more its inner wheel is unloaded). With L -> 0 the
characteristic polynomial is J_e s^3 + D' s^2 + b d s + b V (b = 2 n c l k_SI / (r R),
D' = D + 2 (n c l / r)^2 / R), and by Routh-Hurwitz the loop is stable iff  d > J_e V / D'  --
whatever the gain. `critical_sensor_distance` returns that bound.
"""

from __future__ import annotations

import numpy as np

from robot.params import Params


def yaw_damping(p: Params, V):
    """D of the module docstring, N m s: the gyroscopic term of eq. (3) plus eq. (5)'s rolling-friction term."""
    return p.m_gyro * p.a * V + p.delta * p.M * p.h * V / p.r


def closed_loop_matrix(p: Params, V: float) -> np.ndarray:
    """A of x' = A x for x = [e, theta, Omega, i_d] (m, rad, rad/s, A) at forward speed V > 0."""
    Je = p.J + p.delta * p.M * p.h * p.a / p.r
    g = p.n * p.c * p.l / p.r
    d = p.sensor_distance
    return np.array([
        [0.0, V, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, -yaw_damping(p, V) / Je, g / Je],
        [-2 * p.k_SI / p.L, -2 * p.k_SI * d / p.L, -2 * (p.n * p.c / p.r) * p.l / p.L, -p.R / p.L],
    ])


def critical_sensor_distance(p: Params, V):
    """The Routh-Hurwitz bound d_crit = J_e V / D' (L -> 0): line following at speed V is stable
    only with the sensor bar further than this ahead of A, m."""
    Je = p.J + p.delta * p.M * p.h * p.a / p.r
    D_total = yaw_damping(p, V) + 2 * (p.n * p.c * p.l / p.r) ** 2 / p.R
    return Je * V / D_total


def stability_table(p: Params, speeds) -> list[dict]:
    """For each speed: the slowest decay rate (max real part of the eigenvalues, 1/s, < 0 is
    stable), the least damping ratio of the oscillatory modes, and d_crit."""
    rows = []
    for V in speeds:
        ev = np.linalg.eigvals(closed_loop_matrix(p, V))
        osc = ev[np.abs(ev.imag) > 1e-9]
        zeta = float((-osc.real / np.abs(osc)).min()) if len(osc) else 1.0
        rows.append({"V_m_s": float(V), "max_real_1_s": float(ev.real.max()), "min_damping_ratio": zeta,
                     "d_crit_m": float(critical_sensor_distance(p, V))})
    return rows


def markdown(p: Params) -> str:
    """The loop's stability tables as Markdown (docs/path_sensor_controller.md's generated block,
    `python -m compare.convergence --only controller`): per reading of eq. (3) the slowest mode, the least damping
    ratio and the critical sensor distance over the run's speeds; then the worst case over the
    speeds for each sensor distance and unit of k."""
    speeds = (0.5, 1.0, 2.0, 3.0, 4.0, 4.5)
    lines = []
    for gyro in ("as_printed", "consistent"):
        q = p.replace(gyroscopic=gyro)
        lines += [f"\n`gyroscopic = {gyro}`, d = {q.sensor_distance} m, k = {q.k_SI:g} V/m\n",
                  "| V (m/s) | slowest mode Re (1/s) | least damping ratio | d_crit (m) |", "|---|---|---|---|"]
        for row in stability_table(q, speeds):
            lines.append(f"| {row['V_m_s']:.1f} | {row['max_real_1_s']:.3f} | {row['min_damping_ratio']:.3f} "
                         f"| {row['d_crit_m']:.3f} |")
    lines += ["\nSensor distance and unit of k against the worst case over V in [0.3, 4.5] m/s "
              "(slowest mode's real part, 1/s; > 0 is unstable):\n",
              "| d (m) | k unit | as_printed | consistent |", "|---|---|---|---|"]
    for d in (0.3, 0.5, 1.0, 1.5, 2.0, 3.0):
        for unit in (1.0, 0.01, 0.001):
            worst = []
            for gyro in ("as_printed", "consistent"):
                q = p.replace(gyroscopic=gyro, sensor_distance=d, delta_unit=unit)
                worst.append(max(r["max_real_1_s"] for r in stability_table(q, np.linspace(0.3, 4.5, 43))))
            name = {1.0: "per m", 0.01: "per cm", 0.001: "per mm"}[unit]
            lines.append(f"| {d:.1f} | {name} | {worst[0]:+.3f} | {worst[1]:+.3f} |")
    return "\n".join(lines)

