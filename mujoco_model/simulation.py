"""One MuJoCo robot, stepped control tick by control tick: the building block of every run.

``Simulation`` builds and settles the model, holds the voltages for a control period (``nstep``
MuJoCo steps in one ``mj_step`` call), reads the contact sensors and the rolling-resistance
torques, and writes raw log rows (``mujoco_model.columns`` turns them into columns).

Rolling resistance (``settings.rolling == "frictionloss"``, the default): at every control tick the
wheel hinges' dry friction (``dof_frictionloss``) is set to ``delta * N_k`` from the normal force
N_k measured by the wheel's contact sensor. MuJoCo's friction-loss constraint gives exactly the
three cases of eq. (4): torque -delta N_k sign(phidot_k) while rolling, and a stuck wheel while the
drive torque is below delta N_k. See ``docs/mujoco_model.md`` for why not condim 6.

A failing state (any MuJoCo warning, a NaN or an exploding state) raises ``UserError`` naming the
time and MuJoCo's warning.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from mujoco_model.build import SENSOR_NAMES, WHEEL_NAMES, build_model
from mujoco_model.settings import DEFAULT, MujocoSettings
from robot.errors import UserError
from robot.params import Params
from robot.path import PAPER_START, Path

# control ticks between two state checks (MuJoCo's warnings, which also flag NaN and huge values
# in the state, the speed limit and the height of A): 10 ms at 1 kHz. A failing run stops within
# that much model time of the failure, and its error names the window; MuJoCo's warning counters
# accumulate, so nothing that happened in between is missed
CHECK_EVERY_TICKS = 10

_WARNING_NAMES = {int(getattr(mujoco.mjtWarning, n)): n for n in dir(mujoco.mjtWarning)
                  if n.startswith("mjWARN_")}


@dataclass(frozen=True)
class _Index:
    wheel_dof: np.ndarray  # (2,) dof address of the two wheel hinges
    wheel_qpos: np.ndarray  # (2,)
    contact: tuple[slice, slice, slice]  # found(1) force(3) torque(3) pos(3) per contact sensor
    c1_vel: slice
    c1_acc: slice
    wheel_vel: tuple[slice, slice]
    wheel_angvel: tuple[slice, slice]
    wheel_pos: tuple[slice, slice]


def _sensor_slice(m: mujoco.MjModel, name: str) -> slice:
    i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, name)
    adr, dim = int(m.sensor_adr[i]), int(m.sensor_dim[i])
    return slice(adr, adr + dim)


def _index(m: mujoco.MjModel) -> _Index:
    jid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n + "_joint") for n in WHEEL_NAMES]
    return _Index(
        np.array([m.jnt_dofadr[j] for j in jid]), np.array([m.jnt_qposadr[j] for j in jid]),
        tuple(_sensor_slice(m, n) for n in SENSOR_NAMES),
        _sensor_slice(m, "C1_linvel"), _sensor_slice(m, "C1_linacc"),
        tuple(_sensor_slice(m, n + "_linvel") for n in WHEEL_NAMES),
        tuple(_sensor_slice(m, n + "_angvel") for n in WHEEL_NAMES),
        tuple(_sensor_slice(m, n + "_center_pos") for n in WHEEL_NAMES),
    )


def quat_to_rpy(q: np.ndarray):
    """Roll, pitch, yaw (ZYX Euler) of quaternions (..., 4) in MuJoCo's w, x, y, z order."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def _check_friction_rows(m: mujoco.MjModel, wheel_dofs: tuple[int, int]) -> None:
    """The constraint rows of friction loss come first after the equality rows, one per dof with
    frictionloss > 0 in dof order, then the tendons'. `build_model` makes a model without equality
    constraints or tendons, in which no dof but the two wheel hinges (wheel 1 first) carries
    friction loss: then rows 0 and 1 are the wheels' (whichever carry friction now), where
    `Simulation.rolling_torques` reads them."""
    others = np.delete(m.dof_frictionloss, list(wheel_dofs))
    if m.neq or m.ntendon or np.any(others > 0) or not wheel_dofs[0] < wheel_dofs[1]:
        raise UserError("MuJoCo model: the wheels' friction-loss rows are not the first constraint rows "
                        f"(neq = {m.neq}, ntendon = {m.ntendon}, other dofs with friction loss: "
                        f"{int(np.sum(others > 0))}, wheel dofs {wheel_dofs})")


class Simulation:
    """One MuJoCo robot, stepped control tick by control tick (the building block of every run).

    ``Simulation(p, path, settings, start)`` builds and settles the model (``settings.settle_s``
    with zero voltage, then the horizontal pose is put back exactly at `start` with zero
    velocity and current). ``tick(U1, U2)`` advances one control period.
    """

    def __init__(self, p: Params, path: Path | None = None, settings: MujocoSettings | None = None,
                 start: tuple[float, float, float] | None = None, settle: bool = True):
        self.p = p
        self.s = settings or DEFAULT
        self.path = path
        self.start = tuple(float(v) for v in (start or (path.start if path is not None else PAPER_START)))
        ratio = 1.0 / (p.control_rate * self.s.timestep)
        self.nstep = int(round(ratio))
        if self.nstep < 1 or abs(ratio - self.nstep) > 1e-6 * ratio:
            raise UserError(f"control period 1/{p.control_rate:g} Hz is not a whole number of MuJoCo "
                            f"steps of {self.s.timestep:g} s")
        self.dt_tick = self.nstep * self.s.timestep
        self.m = build_model(p, self.s, path=None, start=self.start)
        self.d = mujoco.MjData(self.m)
        self.ix = _index(self.m)
        self._warnings = self.d.warning.number  # a view on mjData.warning[:].number
        self._chassis = mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_BODY, "chassis")
        self._wheel_dofs = tuple(int(v) for v in self.ix.wheel_dof)
        self._nraw = 1 + self.m.nq + self.m.nv + self.m.na + self.m.nu + self.m.nsensordata + 2
        self.t0 = 0.0
        self.steps = 0
        self.settling = False
        self._last_N = (0.0, 0.0)
        self._last_tau = (0.0, 0.0)
        # views on MuJoCo's fixed-size arrays and constants, looked up once (the per-tick code is
        # the hot loop of every run: attribute look-ups and NumPy calls on 2-vectors dominate it)
        self._qpos, self._qvel, self._ctrl, self._sd = self.d.qpos, self.d.qvel, self.d.ctrl, self.d.sensordata
        self._fl = self.m.dof_frictionloss
        self._n_adr = tuple(self.ix.contact[k].start + 3 for k in (0, 1))
        self._frictionloss = self.s.rolling == "frictionloss"
        self._condim6 = self.s.rolling == "condim6"
        _check_friction_rows(self.m, self._wheel_dofs)  # `rolling_torques` reads rows 0 and 1
        S = mujoco.mjtState
        self._state_sig = int(S.mjSTATE_TIME | S.mjSTATE_QPOS | S.mjSTATE_QVEL | S.mjSTATE_ACT | S.mjSTATE_CTRL)
        self._state_end = 1 + self.m.nq + self.m.nv + self.m.na + self.m.nu  # a log row's state part
        assert mujoco.mj_stateSize(self.m, self._state_sig) == self._state_end
        self._ticks_to_check = CHECK_EVERY_TICKS
        self._checked_t = 0.0  # time of the last passed `check`
        self._floor = self.s.rolling_reaction == "floor"
        self._delta = float(p.delta)
        self._max_speed = float(self.s.max_speed)
        self._sd_slice = slice(self._state_end, self._state_end + self.m.nsensordata)  # of a log row
        if settle:
            self.settle()

    # ---- stepping --------------------------------------------------------------------------
    @property
    def t(self) -> float:
        return self.d.time - self.t0

    def normal_forces(self) -> np.ndarray:
        """N1, N2 (N) from the last computed sensor values."""
        sd = self.d.sensordata
        return np.array([sd[self.ix.contact[0].start + 3], sd[self.ix.contact[1].start + 3]])

    def tick(self, U1: float, U2: float, log: np.ndarray | None = None, t_log: float | None = None) -> None:
        """Hold (U1, U2) for one control period; update rolling friction from the measured N_k.

        log: a raw log row (see `record`) to fill with the state at the tick's start and the
        forces of the tick's first step, taken between that step's ``mj_step1`` and ``mj_step2``
        (no extra ``mj_forward``: the row costs a few copies). t_log: the row's time."""
        d, m = self.d, self.m
        ctrl = self._ctrl
        ctrl[0] = U1
        ctrl[1] = U2
        if self._frictionloss:
            # N_k and tau_k as computed inside the last step (saved below, so that a log row's
            # extra mj_forward does not change the trajectory)
            dof0, dof1 = self._wheel_dofs
            N1, N2 = self._last_N
            self._fl[dof0] = self._delta * max(N1, 0.0)
            self._fl[dof1] = self._delta * max(N2, 0.0)
            if self._floor:
                # the hinge's friction-loss torque tau_k acts on the wheel and, as reaction, -tau_k
                # on the chassis; the floor couple of rolling resistance has its reaction in the
                # floor, so give the chassis +tau_k back (tau_k of the last step)
                # (through the actuator "rolling_reaction": a torque about the chassis' own y1)
                ctrl[2] = self._last_tau[0] + self._last_tau[1]
        if log is None:
            mujoco.mj_step(m, d, self.nstep)
        else:  # mj_step split in its two halves: the state's forces are computed between them
            mujoco.mj_step1(m, d)
            self._log_state(log, d.time - self.t0 if t_log is None else t_log)
            mujoco.mj_step2(m, d)
            self._log_forces(log)
            if self.nstep > 1:
                mujoco.mj_step(m, d, self.nstep - 1)
        self.steps += self.nstep
        self._ticks_to_check -= 1
        if self._ticks_to_check <= 0:
            self.check()
        if self._frictionloss:
            sd, (a1, a2) = self._sd, self._n_adr
            self._last_N = (float(sd[a1]), float(sd[a2]))
            self._last_tau = self.rolling_torques()

    def check(self) -> None:
        """Raise UserError on any MuJoCo warning, NaN or exploding state since the last check
        (`tick` runs this every CHECK_EVERY_TICKS ticks; MuJoCo resets the data on a bad state
        and counts a warning, so the error names the window between the two checks)."""
        qvel = self._qvel.tolist()  # a few floats: Python's max is cheaper than NumPy's here
        vmax = max(map(abs, qvel), default=0.0)
        if (any(self._warnings.tolist()) or not vmax <= self._max_speed or not math.isfinite(sum(qvel))
                or not -1.0 < self._qpos[2] < 100.0):
            self._fail(np.abs(self.d.qvel).max())
        self._ticks_to_check = CHECK_EVERY_TICKS
        self._checked_t = self.steps * self.s.timestep

    def _fail(self, vmax) -> None:
        d = self.d
        t = self.steps * self.s.timestep  # not d.time: MuJoCo resets the data (and its time) on a bad state
        where = (f"MuJoCo run failed between t = {self._checked_t:.6f} s and t = {t:.6f} s (the state "
                 f"checks at these times passed and failed; by step {self.steps} of the run"
                 f"{', while settling' if self.settling else ''})")
        if self._warnings.any():
            which = [f"{_WARNING_NAMES.get(i, i)} x{int(c)}" for i, c in enumerate(self._warnings) if c]
            raise UserError(f"{where}: MuJoCo warning {', '.join(which)}; the result would not be valid")
        if not (np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all() and np.isfinite(d.act).all()):
            raise UserError(f"{where}: NaN in the state")
        raise UserError(f"{where}: the state exploded (max |qvel| = {vmax:.3g}, limit {self.s.max_speed:g}; "
                        f"height of A = {d.qpos[2]:.3g} m)")

    def settle(self) -> None:
        """Let the soft contacts find their equilibrium at zero voltage, then reset pose and time."""
        n = int(round(self.s.settle_s / self.dt_tick))
        self.settling = True
        for _ in range(n):
            self.tick(0.0, 0.0)
        self.settling = False
        self.place(self.start)

    def place(self, start, V: float = 0.0, Omega: float = 0.0) -> None:
        """Put A at (x, y, psi) keeping the settled height, roll and pitch; set a rolling motion
        with speed V of A and yaw rate Omega (wheels rolling without slip); current zero."""
        d, p = self.d, self.p
        x0, y0, psi0 = start
        roll, pitch, _ = quat_to_rpy(d.qpos[3:7].copy())
        q = np.zeros(4)
        mujoco.mju_euler2Quat(q, np.array([roll, pitch, psi0]), "XYZ")  # extrinsic X, Y, then Z
        d.qpos[0:2] = [x0, y0]
        d.qpos[3:7] = q
        d.qvel[:] = 0.0
        d.qvel[0:2] = [V * math.cos(psi0), V * math.sin(psi0)]
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, q)
        d.qvel[3:6] = R.reshape(3, 3).T @ np.array([0.0, 0.0, Omega])  # free joint: local frame
        d.qvel[self.ix.wheel_dof] = [(V + p.l * Omega) / p.r, (V - p.l * Omega) / p.r]
        d.act[:] = 0.0
        d.qacc_warmstart[:] = 0.0
        mujoco.mj_forward(self.m, d)
        self._last_N = tuple(float(v) for v in self.normal_forces())
        self._last_tau = (0.0, 0.0)
        self.t0 = d.time
        self.steps = 0
        self._checked_t = 0.0

    # ---- one record -----------------------------------------------------------------------
    def rolling_torques(self) -> tuple[float, float]:
        """The rolling-resistance torque on each wheel now (N m), as two floats (also the per-tick
        look-up): mode "frictionloss", the wheel hinges' friction-loss constraint forces; "condim6",
        the contact torque about the axle; "none", zero."""
        d = self.d
        if self._frictionloss:
            # the wheels' friction-loss rows are rows 0 and 1, those that exist (a row exists only
            # for friction loss > 0; `_check_friction_rows`)
            fl, (dof0, dof1) = self._fl, self._wheel_dofs
            on0, on1 = fl[dof0] > 0.0, fl[dof1] > 0.0
            if on0 and on1:
                f0, f1 = d.efc_force[:2].tolist()
                return f0, f1
            if on0 or on1:
                f0 = float(d.efc_force[0])
                return (f0, 0.0) if on0 else (0.0, f0)
            return 0.0, 0.0
        if self._condim6:
            axle = d.xmat[self._chassis].reshape(3, 3)[:, 1]
            sd, (c0, c1) = d.sensordata, self.ix.contact[:2]
            return float(sd[c0][4:7] @ axle), float(sd[c1][4:7] @ axle)
        return 0.0, 0.0

    def _log_state(self, row: np.ndarray, t: float) -> None:
        # time, qpos, qvel, act, ctrl: exactly a log row's first part, in one C call
        mujoco.mj_getState(self.m, self.d, row[:self._state_end], self._state_sig)
        row[0] = t

    def _log_forces(self, row: np.ndarray) -> None:
        row[self._sd_slice] = self._sd
        row[-2], row[-1] = self.rolling_torques()

    def record(self, out: np.ndarray | None = None, t: float | None = None) -> np.ndarray:
        """One raw log row: t, qpos, qvel, act, ctrl, sensordata, rolling torques (after mj_forward:
        forces consistent with the state), written into `out` if given. `t`: the exact tick time
        (default: MuJoCo's accumulated time since t = 0, equal to it to rounding)."""
        d, m = self.d, self.m
        warm = d.qacc_warmstart.copy()
        mujoco.mj_forward(m, d)
        d.qacc_warmstart[:] = warm  # the next step starts exactly as without this row
        row = np.empty(self._nraw) if out is None else out
        i = 1 + m.nq
        row[0] = self.t if t is None else t
        row[1:i] = d.qpos
        row[i:i + m.nv] = d.qvel
        i += m.nv
        row[i:i + m.na] = d.act
        i += m.na
        row[i:i + m.nu] = d.ctrl
        i += m.nu
        row[i:i + m.nsensordata] = d.sensordata
        row[-2:] = self.rolling_torques()
        return row
