"""Raw log rows of a Drake run (``Simulation.tick(log=...)``) turned into the result's columns
(``robot.results.SHARED_COLUMNS`` plus EXTRA_COLUMNS) and its ``line_lost`` events.

A raw row: t | q_k | v_k | q_k+1 | v_k+1 | U1 U2 | Mroll1 Mroll2 | 3 contacts x CONTACT_FIELDS.
"""

from __future__ import annotations

import numpy as np

from drake_model import motor
from drake_model.simulation import CONTACT_FIELDS, Simulation, quat_to_rpy
from robot import sensor
from robot.params import Params
from robot.path import Path
from robot.results import SHARED_COLUMNS

# extra columns (beyond SHARED_COLUMNS), the same names, units and signs as MuJoCo's (its event
# states lifted1/2, slip1/2 are left to the shared onset detector); listed in docs/drake_model.md
EXTRA_COLUMNS = (
    "Ncaster_N", "Fx1_N", "Fy1_N", "Fx2_N", "Fy2_N", "util1", "util2",
    "vslip_long1_m_s", "vslip_lat1_m_s", "vslip_long2_m_s", "vslip_lat2_m_s",
    "roll_rad", "pitch_rad", "z_A_m", "ay_C1_m_s2", "Mroll1_Nm", "Mroll2_Nm", "ncontact1", "ncontact2",
    "line_lost",
)


def _quat_to_mat(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (n, 3, 3) of quaternions (n, 4), w x y z (normalised first, as Drake does)."""
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def columns(p: Params, sim: Simulation, path: Path, raw: np.ndarray, readings, closed_loop: bool):
    """(columns, line_lost events) of the raw rows `raw` of a run of `sim` on `path`. readings: the
    closed loop's sensor readings per row (Delta, sensor x, sensor y, lost); for open-loop runs
    (`closed_loop` False) the sensor is read here from the logged poses."""
    nq, nv = sim.nq, sim.nv
    n = nq + nv
    cq, cv = sim._cq, sim._cv
    t = raw[:, 0]
    x0, x1 = raw[:, 1:1 + n], raw[:, 1 + n:1 + 2 * n]  # the tick's start and end states
    i = 1 + 2 * n
    U = raw[:, i:i + 2]
    mroll = raw[:, i + 2:i + 4]
    cont = raw[:, i + 4:].reshape(len(t), 3, CONTACT_FIELDS)
    q, v, v_end = x0[:, :nq], x0[:, nq:], x1[:, nq:]
    quat = q[:, cq:cq + 4]
    roll, pitch, yaw = quat_to_rpy(quat)
    psi = np.unwrap(yaw)
    c, sn = np.cos(psi), np.sin(psi)
    R = _quat_to_mat(quat)
    pA = q[:, cq + 4:cq + 7]
    w, vA = v[:, cv:cv + 3], v[:, cv + 3:cv + 6]
    wheel_v = sim.robot.wheel_v
    phidot = v[:, list(wheel_v)]
    phidot_end = v_end[:, list(wheel_v)]
    cols: dict[str, np.ndarray] = {
        "t_s": t, "x_m": pA[:, 0], "y_m": pA[:, 1], "psi_rad": psi,
        "V_m_s": vA[:, 0] * c + vA[:, 1] * sn, "Omega_rad_s": w[:, 2],
        "phi1dot_rad_s": phidot[:, 0], "phi2dot_rad_s": phidot[:, 1],
        # the current that made the motor torque of the tick (implicit: the wheel speed at its end)
        "i1_A": motor.current(p, U[:, 0], phidot_end[:, 0]), "i2_A": motor.current(p, U[:, 1], phidot_end[:, 1]),
        "U1_V": U[:, 0], "U2_V": U[:, 1],
    }
    # wheel kinematics: geometry at the tick's start, velocities at its end (as Drake's solver)
    w_end, vA_end = v_end[:, cv:cv + 3], v_end[:, cv + 3:cv + 6]
    wheels = [_wheel(p, cont, k, side, R, pA, w_end, vA_end, phidot_end, c, sn)
              for k, side in ((0, -1.0), (1, 1.0))]
    cols["N1_N"], cols["N2_N"] = wheels[0]["N"], wheels[1]["N"]
    Delta, sx, sy, lost = sensor.logged_readings(p, path, readings if closed_loop else None,
                                                 pA[:, 0], pA[:, 1], psi)
    cols["Delta_m"] = Delta
    a1 = _c1_columns(cols, p, sim, R, x1, vA, w, vA_end, w_end, wheels)
    cols["sensor_x_m"], cols["sensor_y_m"] = sx, sy
    assert all(c_ in cols for c_ in SHARED_COLUMNS)

    _extra(cols, cont, wheels, roll, pitch, pA, a1, c, sn, mroll)
    cols["line_lost"] = lost.astype(float)
    assert all(c_ in cols for c_ in EXTRA_COLUMNS)
    return cols, sensor.line_lost_events(p, t, lost)


def _horizontal(vec, c, sn):
    """World (n, 3) -> along x1, along y1 (the heading frame)."""
    return vec[:, 0] * c + vec[:, 1] * sn, -vec[:, 0] * sn + vec[:, 1] * c


def _wheel(p: Params, cont, k: int, side: float, R, pA, w_end, vA_end, phidot_end, c, sn) -> dict:
    """Wheel k's (at y1 = side * l) normal force, horizontal force along x1 / y1, the contact
    point's slip speeds along x1 / y1 and its friction utilisation."""
    found, F, pc = cont[:, k, 0], cont[:, k, 1:4], cont[:, k, 4:7]
    Nk = F[:, 2]
    fx, fy = _horizontal(F, c, sn)
    r_AW = R[:, :, 1] * (side * p.l)  # A to the wheel centre, world
    centre = pA + r_AW
    v_centre = vA_end + np.cross(w_end, r_AW)
    w_wheel = w_end + R[:, :, 1] * phidot_end[:, k:k + 1]
    point = np.where(found[:, None] > 0, pc, centre - np.array([0.0, 0.0, p.r]))
    vpt = v_centre + np.cross(w_wheel, point - centre)
    lo, la = _horizontal(vpt, c, sn)
    with np.errstate(divide="ignore", invalid="ignore"):
        util = np.where(Nk > 0, np.hypot(fx, fy) / (p.f * Nk), np.nan)
    return {"N": Nk, "Fx": fx, "Fy": fy, "vlong": lo, "vlat": la, "util": util}


def _c1_columns(cols: dict, p: Params, sim: Simulation, R, x1, vA, w, vA_end, w_end, wheels) -> np.ndarray:
    """The path curvature of C1 and the slip margin of eq. (8), added to `cols`; returns the
    acceleration of C1 (world, n x 3)."""
    cq = sim._cq
    N = [wh["N"] for wh in wheels]
    Fy = [wh["Fy"] for wh in wheels]
    # C1, a chassis-fixed point: its velocity at the tick's start and end, and the tick's mean acceleration
    r_AC1 = np.einsum("nij,j->ni", R, np.array(sim.robot.mass.com))
    R_end = _quat_to_mat(x1[:, cq:cq + 4])
    r_AC1_end = np.einsum("nij,j->ni", R_end, np.array(sim.robot.mass.com))
    v1 = vA + np.cross(w, r_AC1)
    a1 = (vA_end + np.cross(w_end, r_AC1_end) - v1) / sim.dt_tick
    speed = np.hypot(v1[:, 0], v1[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = (v1[:, 0] * a1[:, 1] - v1[:, 1] * a1[:, 0]) / speed**3
        cols["curvature_1_m"] = np.where(speed > 1e-3, kappa, np.nan)  # undefined at rest
        cols["slip_margin_eq8"] = np.abs(Fy[0] + Fy[1]) / (p.f * (N[0] + N[1]))
    return a1


def _extra(cols: dict, cont, wheels, roll, pitch, pA, a1, c, sn, mroll) -> None:
    """The Drake model's columns beyond the shared ones (but `line_lost`), added to `cols`."""
    w1, w2 = wheels
    cols["Ncaster_N"] = cont[:, 2, 3]
    cols["Fx1_N"], cols["Fy1_N"], cols["Fx2_N"], cols["Fy2_N"] = w1["Fx"], w1["Fy"], w2["Fx"], w2["Fy"]
    cols["util1"], cols["util2"] = w1["util"], w2["util"]
    cols["vslip_long1_m_s"], cols["vslip_lat1_m_s"] = w1["vlong"], w1["vlat"]
    cols["vslip_long2_m_s"], cols["vslip_lat2_m_s"] = w2["vlong"], w2["vlat"]
    cols["roll_rad"], cols["pitch_rad"] = roll, pitch
    cols["z_A_m"] = pA[:, 2]
    cols["ay_C1_m_s2"] = -a1[:, 0] * sn + a1[:, 1] * c
    cols["Mroll1_Nm"], cols["Mroll2_Nm"] = mroll[:, 0], mroll[:, 1]
    cols["ncontact1"], cols["ncontact2"] = cont[:, 0, 0], cont[:, 1, 0]
