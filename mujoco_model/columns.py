"""Raw log rows of a MuJoCo run (`Simulation.record` / ``tick(log=...)``) turned into the result's
columns (``robot.results.SHARED_COLUMNS`` plus EXTRA_COLUMNS) and its ``line_lost`` events.

A raw row: t | qpos | qvel | act | ctrl | sensordata | Mroll1 Mroll2.
"""

from __future__ import annotations

import mujoco
import numpy as np

from mujoco_model.simulation import Simulation, quat_to_rpy
from robot import sensor
from robot.params import Params
from robot.path import Path
from robot.results import SHARED_COLUMNS

# extra columns (beyond SHARED_COLUMNS) and their units, also listed in docs/mujoco_model.md
EXTRA_COLUMNS = (
    "Ncaster_N", "Fx1_N", "Fy1_N", "Fx2_N", "Fy2_N", "util1", "util2",
    "vslip_long1_m_s", "vslip_lat1_m_s", "vslip_long2_m_s", "vslip_lat2_m_s",
    "roll_rad", "pitch_rad", "lifted1", "lifted2", "saturated1", "saturated2", "sliding1", "sliding2",
    "z_A_m", "ay_C1_m_s2",
    "Mroll1_Nm", "Mroll2_Nm", "ncontact1", "ncontact2", "line_lost",
)


def columns(p: Params, sim: Simulation, path: Path, raw: np.ndarray, readings, closed_loop: bool):
    """(columns, line_lost events) of the raw rows `raw` of a run of `sim` on `path`. readings: the
    closed loop's sensor readings per row (Delta, sensor x, sensor y, lost); for open-loop runs
    (`closed_loop` False) the sensor is read here from the logged poses."""
    m = sim.m
    nq, nv, na, nu = m.nq, m.nv, m.na, m.nu
    t = raw[:, 0]
    qpos = raw[:, 1:1 + nq]
    qvel = raw[:, 1 + nq:1 + nq + nv]
    act = raw[:, 1 + nq + nv:1 + nq + nv + na]
    ctrl = raw[:, 1 + nq + nv + na:1 + nq + nv + na + nu]
    sd = raw[:, 1 + nq + nv + na + nu:-2]
    mroll = raw[:, -2:]
    roll, pitch, yaw = quat_to_rpy(qpos[:, 3:7])
    psi = np.unwrap(yaw)
    c, sn = np.cos(psi), np.sin(psi)
    cols = _motion(sim, t, qpos, qvel, act, ctrl, psi, c, sn)
    wheels = [_wheel(p, sim, sd, k, c, sn) for k in range(2)]
    N = [w["N"] for w in wheels]
    Fy = [w["Fy"] for w in wheels]
    cols["N1_N"], cols["N2_N"] = N
    Delta, sx, sy, lost = sensor.logged_readings(p, path, readings if closed_loop else None,
                                                 qpos[:, 0], qpos[:, 1], psi)
    cols["Delta_m"] = Delta
    v1 = sd[:, sim.ix.c1_vel]
    a1 = sd[:, sim.ix.c1_acc]
    speed = np.hypot(v1[:, 0], v1[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = (v1[:, 0] * a1[:, 1] - v1[:, 1] * a1[:, 0]) / speed**3
    cols["curvature_1_m"] = np.where(speed > 1e-3, kappa, np.nan)  # undefined at rest
    with np.errstate(divide="ignore", invalid="ignore"):
        cols["slip_margin_eq8"] = np.abs(Fy[0] + Fy[1]) / (p.f * (N[0] + N[1]))
    cols["sensor_x_m"], cols["sensor_y_m"] = sx, sy
    assert all(c_ in cols for c_ in SHARED_COLUMNS)

    _extra(cols, sim, sd, wheels, qpos, roll, pitch, a1, c, sn, mroll)
    cols["line_lost"] = lost.astype(float)
    return cols, sensor.line_lost_events(p, t, lost)


def _motion(sim: Simulation, t, qpos, qvel, act, ctrl, psi, c, sn) -> dict[str, np.ndarray]:
    """Time, pose of A, V, Omega, wheel speeds, currents and voltages (the first shared columns)."""
    ix = sim.ix
    V = qvel[:, 0] * c + qvel[:, 1] * sn
    # yaw rate: world z of the angular velocity (free joint: qvel[3:6] in the chassis frame)
    R = np.empty((len(t), 9))
    for i in range(len(t)):  # quaternion -> matrix, vectorised alternatives are less clear
        mujoco.mju_quat2Mat(R[i], qpos[i, 3:7])
    R = R.reshape(-1, 3, 3)
    omega_w = np.einsum("nij,nj->ni", R, qvel[:, 3:6])
    Omega = omega_w[:, 2]
    return {"t_s": t, "x_m": qpos[:, 0], "y_m": qpos[:, 1], "psi_rad": psi,
            "V_m_s": V, "Omega_rad_s": Omega,
            "phi1dot_rad_s": qvel[:, ix.wheel_dof[0]],
            "phi2dot_rad_s": qvel[:, ix.wheel_dof[1]],
            "i1_A": act[:, 0], "i2_A": act[:, 1], "U1_V": ctrl[:, 0], "U2_V": ctrl[:, 1]}


def _contact(sim: Simulation, sd: np.ndarray, k: int):
    """Contact sensor k's blocks: found, force (3), torque (3), position (3)."""
    blk = sd[:, sim.ix.contact[k]]
    return blk[:, 0], blk[:, 1:4], blk[:, 4:7], blk[:, 7:10]


def _wheel(p: Params, sim: Simulation, sd: np.ndarray, k: int, c, sn) -> dict[str, np.ndarray]:
    """Wheel k's normal force, horizontal force along x1 / y1 (heading frame), the contact point's
    slip speeds along x1 / y1 and its friction utilisation."""
    ix = sim.ix
    found, F, _, pos = _contact(sim, sd, k)
    Nk = F[:, 2]
    fx, fy = F[:, 0] * c + F[:, 1] * sn, -F[:, 0] * sn + F[:, 1] * c
    centre = sd[:, ix.wheel_pos[k]]
    pc = np.where(found[:, None] > 0, pos, centre - np.array([0.0, 0.0, p.r]))
    vpt = sd[:, ix.wheel_vel[k]] + np.cross(sd[:, ix.wheel_angvel[k]], pc - centre)
    with np.errstate(divide="ignore", invalid="ignore"):
        util = np.where(Nk > 0, np.hypot(fx, fy) / (p.f * Nk), np.nan)
    return {"N": Nk, "Fx": fx, "Fy": fy, "vlong": vpt[:, 0] * c + vpt[:, 1] * sn,
            "vlat": -vpt[:, 0] * sn + vpt[:, 1] * c, "util": util}


def _extra(cols: dict, sim: Simulation, sd, wheels, qpos, roll, pitch, a1, c, sn, mroll) -> None:
    """The MuJoCo model's columns beyond the shared ones (but `line_lost`), added to `cols`."""
    w1, w2 = wheels
    cols["Ncaster_N"] = _contact(sim, sd, 2)[1][:, 2]
    cols["Fx1_N"], cols["Fy1_N"], cols["Fx2_N"], cols["Fy2_N"] = w1["Fx"], w1["Fy"], w2["Fx"], w2["Fy"]
    cols["util1"], cols["util2"] = w1["util"], w2["util"]
    cols["vslip_long1_m_s"], cols["vslip_lat1_m_s"] = w1["vlong"], w1["vlat"]
    cols["vslip_long2_m_s"], cols["vslip_lat2_m_s"] = w2["vlong"], w2["vlat"]
    cols["roll_rad"], cols["pitch_rad"] = roll, pitch
    # MuJoCo contacts per wheel
    cols["ncontact1"], cols["ncontact2"] = _contact(sim, sd, 0)[0], _contact(sim, sd, 1)[0]
    cols["z_A_m"] = qpos[:, 2]
    # lateral (y1) acceleration of C1, horizontal body frame
    cols["ay_C1_m_s2"] = -a1[:, 0] * sn + a1[:, 1] * c
    # rolling-resistance torque on each wheel as applied (N m)
    cols["Mroll1_Nm"], cols["Mroll2_Nm"] = mroll[:, 0], mroll[:, 1]
