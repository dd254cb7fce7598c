"""Run the MuJoCo contact model: scenarios, custom open-loop inputs, custom paths.

The controller is the shared one (``robot.sensor`` + eq. (9) of ``robot.controller``),
sampled at ``p.control_rate`` Hz and held between samples (zero-order hold); between two control
ticks MuJoCo advances ``nstep = 1 / (control_rate * timestep)`` steps in one ``mj_step`` call.

Rolling resistance (``settings.rolling == "frictionloss"``, the default): at every control tick the
wheel hinges' dry friction (``dof_frictionloss``) is set to ``delta * N_k`` from the normal force
N_k measured by the wheel's contact sensor. MuJoCo's friction-loss constraint gives exactly the
three cases of eq. (4): torque -delta N_k sign(phidot_k) while rolling, and a stuck wheel while the
drive torque is below delta N_k. See ``docs/mujoco_model.md`` for why not condim 6.

A run fails loudly (``UserError`` naming the time and MuJoCo's warning) on any MuJoCo warning, a
NaN or an exploding state; it never returns a result that looks valid.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np
from numba import boolean, float64, njit, types

from mujoco_model.build import SENSOR_NAMES, WHEEL_NAMES, build_model
from mujoco_model.settings import DEFAULT, MujocoSettings
from robot import controller, onsets, sensor
from robot.errors import UserError
from robot.params import Params
from robot.path import TABLES, Path
from robot.results import SHARED_COLUMNS, Event, RunResult
from robot.scenarios import Scenario

VoltageFn = Callable[[Params, float], tuple[float, float]]

# extra columns (beyond SHARED_COLUMNS) and their units, also listed in docs/mujoco_model.md
EXTRA_COLUMNS = (
    "Ncaster_N", "Fx1_N", "Fy1_N", "Fx2_N", "Fy2_N", "util1", "util2",
    "vslip_long1_m_s", "vslip_lat1_m_s", "vslip_long2_m_s", "vslip_lat2_m_s",
    "roll_rad", "pitch_rad", "lifted1", "lifted2", "saturated1", "saturated2", "sliding1", "sliding2",
    "z_A_m", "ay_C1_m_s2",
    "Mroll1_Nm", "Mroll2_Nm", "ncontact1", "ncontact2", "line_lost",
)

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


def _quat_to_rpy(q: np.ndarray):
    """Roll, pitch, yaw (ZYX Euler) of quaternions (..., 4) in MuJoCo's w, x, y, z order."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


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
        self.start = tuple(float(v) for v in (start or (path.start if path is not None else (0.3, 1.0, 0.0))))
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
        self._fl_type = int(mujoco.mjtConstraint.mjCNSTR_FRICTION_DOF)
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
        self._dof_friction_rows_only = self.m.ntendon == 0 or not np.any(self.m.tendon_frictionloss > 0)
        # the friction-loss constraint rows come first after the equality rows, one per dof with
        # frictionloss > 0 in dof order; with no equality constraints and no other dof or tendon
        # friction, rows 0 and 1 are the wheels' (whichever carry friction now): `_rolling_pair`
        others = np.delete(self.m.dof_frictionloss, self.ix.wheel_dof)
        self._wheel_rows_first = (self._dof_friction_rows_only and self.m.neq == 0 and not np.any(others > 0)
                                  and self._wheel_dofs[0] < self._wheel_dofs[1])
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
            self._last_tau = self._rolling_pair()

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
        roll, pitch, _ = _quat_to_rpy(d.qpos[3:7].copy())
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
    def _rolling_pair(self) -> tuple[float, float]:
        """The wheel hinges' friction-loss torques now (N m), as two floats: mode "frictionloss" of
        `rolling_torques`, and the per-tick look-up."""
        d = self.d
        if self._wheel_rows_first:  # rows 0, 1: the wheels' friction-loss rows, those that exist
            fl, (dof0, dof1) = self._fl, self._wheel_dofs
            on0, on1 = fl[dof0] > 0.0, fl[dof1] > 0.0  # a row exists only for friction loss > 0
            if on0 and on1:
                f0, f1 = d.efc_force[:2].tolist()
                return f0, f1
            if on0 or on1:
                f0 = float(d.efc_force[0])
                return (f0, 0.0) if on0 else (0.0, f0)
            return 0.0, 0.0
        dof0, dof1 = self._wheel_dofs
        out0 = out1 = 0.0
        if self._dof_friction_rows_only:
            # rows ne .. ne + nf - 1 are the dofs' friction-loss rows (no tendon has friction loss)
            ne, nf = d.ne, d.nf
            if nf:
                ids, f = d.efc_id[ne:ne + nf].tolist(), d.efc_force[ne:ne + nf].tolist()
                for row in range(nf):
                    if ids[row] == dof0:
                        out0 = f[row]
                    elif ids[row] == dof1:
                        out1 = f[row]
            return out0, out1
        n = min(d.nefc, 4)
        ty, ids, f = d.efc_type[:n].tolist(), d.efc_id[:n].tolist(), d.efc_force[:n].tolist()
        for row in range(n):
            if ty[row] != self._fl_type:
                break
            if ids[row] == dof0:
                out0 = f[row]
            elif ids[row] == dof1:
                out1 = f[row]
        return out0, out1

    def _log_state(self, row: np.ndarray, t: float) -> None:
        # time, qpos, qvel, act, ctrl: exactly a log row's first part, in one C call
        mujoco.mj_getState(self.m, self.d, row[:self._state_end], self._state_sig)
        row[0] = t

    def _log_forces(self, row: np.ndarray) -> None:
        row[self._sd_slice] = self._sd
        row[-2], row[-1] = self._rolling_pair() if self._frictionloss else self.rolling_torques()

    def rolling_torques(self) -> np.ndarray:
        """The rolling-resistance torque on each wheel now (N m): the hinges' friction-loss
        constraint forces (mode "frictionloss") or the contact torque about the axle ("condim6")."""
        d = self.d
        out = np.zeros(2)
        if self.s.rolling == "frictionloss":
            out[:] = self._rolling_pair()
        elif self.s.rolling == "condim6":
            axle = d.xmat[self._chassis].reshape(3, 3)[:, 1]
            for k in range(2):
                out[k] = d.sensordata[self.ix.contact[k]][4:7] @ axle
        return out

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


def run(p: Params, path: Path, *, voltages: VoltageFn | None = None, duration_s: float,
        x_stop: float | None = None, start: tuple[float, float, float] | None = None,
        settings: MujocoSettings | None = None, log_rate_hz: float = 500.0,
        initial_velocity: tuple[float, float] = (0.0, 0.0), actuation: bool = True,
        name: str = "custom", record: bool = True) -> RunResult:
    """Run the MuJoCo model on `path` (the pure function API used by scenarios and sweeps).

    voltages: ``(p, t) -> (U1, U2)`` open-loop inputs, or None for the closed loop of eq. (9)
    (line sensor + controller, at ``p.control_rate``). x_stop: stop when A's x >= x_stop (an
    error if `duration_s` runs out first). initial_velocity: (V, Omega) of a rolling start.
    actuation=False disconnects the motors (open circuit: no current, no back-EMF braking).
    record=False skips logging (only for measuring the cost of logging).
    """
    if not isinstance(p, Params):
        raise UserError(f"run needs a Params object, got {type(p).__name__}")
    if not duration_s > 0:
        raise UserError(f"duration {duration_s} s: must be > 0")
    s = settings or DEFAULT
    if not 0 < log_rate_hz <= p.control_rate:
        raise UserError(f"log rate {log_rate_hz} Hz: must be > 0 and at most the control rate {p.control_rate} Hz")
    every = max(1, int(round(p.control_rate / log_rate_hz)))
    wall0 = _time.perf_counter()
    sim = Simulation(p, path, s, start)
    if not actuation:  # motors disconnected: no transmission, so neither torque nor back-EMF
        sim.m.actuator_gear[:2, 0] = 0.0
    if initial_velocity != (0.0, 0.0):
        sim.place(sim.start, *initial_velocity)
    wall_settled = _time.perf_counter()
    n_ticks = int(math.ceil(duration_s / sim.dt_tick - 1e-9))
    buf = np.empty((n_ticks // every + 2, sim._nraw)) if record else None
    nrow = 0
    readings = []
    last_sign = 1.0
    end_detail = f"t = {duration_s:g} s reached"
    reached = x_stop is None
    d = sim.d
    qpos = d.qpos
    U_max = float(p.U_max)
    limited = math.isfinite(U_max)
    dt_tick = sim.dt_tick
    for k in range(n_ticks + 1):
        t = k * dt_tick  # exact tick times for the inputs (voltage steps land on their tick)
        if x_stop is not None and qpos[0] >= x_stop:
            end_detail = f"x of A = {d.qpos[0]:.4f} m >= x_stop = {x_stop:g} m"
            reached = True
            if record:
                sim.record(buf[nrow], t)
                nrow += 1
                readings.append(_reading_row(p, path, qpos, last_sign) if voltages is None else None)
            break
        if voltages is None:
            rd = _reading_row(p, path, qpos, last_sign)
            Delta = rd[0]
            if Delta != 0:
                last_sign = math.copysign(1.0, Delta)
            U1, U2 = controller.voltages(p, Delta)  # eq. (9), its float path
        else:
            rd = None
            U1, U2 = voltages(p, t)
            if limited:
                U1, U2 = min(max(float(U1), -U_max), U_max), min(max(float(U2), -U_max), U_max)
            U1, U2 = float(U1), float(U2)
        log_row = record and k % every == 0
        if log_row:
            readings.append(rd)
        if k == n_ticks:
            if log_row:
                d.ctrl[0], d.ctrl[1] = U1, U2
                sim.record(buf[nrow], t)
                nrow += 1
            break
        if log_row:
            sim.tick(U1, U2, buf[nrow], t)
            nrow += 1
        else:
            sim.tick(U1, U2)
    sim.check()  # the ticks since the last periodic check
    if not reached:
        raise UserError(f"MuJoCo run {name!r}: duration {duration_s:g} s ran out before x of A reached "
                        f"x_stop = {x_stop:g} m (x = {d.qpos[0]:.4f} m)")
    wall = _time.perf_counter() - wall_settled
    extra = {
        "mujoco_settings": s.to_dict(),
        "mujoco": {
            "timestep_s": s.timestep, "steps_per_control_tick": sim.nstep, "control_rate_hz": p.control_rate,
            "log_rate_hz": p.control_rate / every, "steps": sim.steps, "wall_s": wall,
            "build_and_settle_wall_s": wall_settled - wall0,
            "steps_per_second": sim.steps / wall if wall > 0 else None,
        },
    }
    if not record:
        return RunResult(name, "mujoco", p, {"t_s": np.array([sim.t])}, [Event(sim.t, "end", end_detail)], extra)
    raw = buf[:nrow]
    columns, events = _columns(p, sim, path, raw, readings, voltages is None)
    events += onsets.attach(p, columns, extra)  # lift-off, saturation, sliding: the shared definitions
    events.append(Event(float(columns["t_s"][-1]), "end", end_detail))
    events.sort(key=lambda e: e.t_s)
    return RunResult(name, "mujoco", p, columns, events, extra)


def _reading_row(p: Params, path: Path, qpos: np.ndarray, last_sign: float) -> tuple:
    """The sensor reading at the pose in `qpos` (MuJoCo's, free joint first): (Delta, sensor x,
    sensor y, line lost); one compiled call per control tick."""
    lines, arcs = path._scalar_pieces
    return _reading_kernel(qpos, lines, arcs, p.sensor_distance, p.sensor_halfwidth, last_sign)


@njit(types.Tuple((float64, float64, float64, boolean))(float64[::1], *TABLES, float64, float64, float64), cache=True)
def _reading_kernel(qpos, lines, arcs, distance, halfwidth, last_sign):
    """`sensor.read_kernel` at A's pose in MuJoCo's qpos (x, y, z, quaternion w x y z)."""
    w, x, y, z = qpos[3], qpos[4], qpos[5], qpos[6]
    psi = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))  # the yaw of _quat_to_rpy
    Delta, raw, sx, sy = sensor.read_kernel(lines, arcs, qpos[0], qpos[1], psi, distance, halfwidth, last_sign)
    return Delta, sx, sy, not abs(raw) <= abs(Delta) + 1e-12  # sensor.lost_scalar


def run_scenario(p: Params, scenario: Scenario, duration_s: float | None = None,
                 settings: MujocoSettings | None = None, log_rate_hz: float = 500.0) -> RunResult:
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
               initial_velocity=tuple(getattr(scenario, "initial_velocity", (0.0, 0.0))))


# ---- turning raw rows into columns and events ------------------------------------------------
def _columns(p: Params, sim: Simulation, path: Path, raw: np.ndarray, readings, closed_loop: bool):
    m, ix = sim.m, sim.ix
    nq, nv, na, nu = m.nq, m.nv, m.na, m.nu
    t = raw[:, 0]
    qpos = raw[:, 1:1 + nq]
    qvel = raw[:, 1 + nq:1 + nq + nv]
    act = raw[:, 1 + nq + nv:1 + nq + nv + na]
    ctrl = raw[:, 1 + nq + nv + na:1 + nq + nv + na + nu]
    sd = raw[:, 1 + nq + nv + na + nu:-2]
    mroll = raw[:, -2:]
    roll, pitch, yaw = _quat_to_rpy(qpos[:, 3:7])
    psi = np.unwrap(yaw)
    c, sn = np.cos(psi), np.sin(psi)
    V = qvel[:, 0] * c + qvel[:, 1] * sn
    # yaw rate: world z of the angular velocity (free joint: qvel[3:6] in the chassis frame)
    R = np.empty((len(t), 9))
    for i in range(len(t)):  # quaternion -> matrix, vectorised alternatives are less clear
        mujoco.mju_quat2Mat(R[i], qpos[i, 3:7])
    R = R.reshape(-1, 3, 3)
    omega_w = np.einsum("nij,nj->ni", R, qvel[:, 3:6])
    Omega = omega_w[:, 2]

    def contact(k):
        blk = sd[:, ix.contact[k]]
        return blk[:, 0], blk[:, 1:4], blk[:, 4:7], blk[:, 7:10]

    cols: dict[str, np.ndarray] = {"t_s": t, "x_m": qpos[:, 0], "y_m": qpos[:, 1], "psi_rad": psi,
                                   "V_m_s": V, "Omega_rad_s": Omega,
                                   "phi1dot_rad_s": qvel[:, ix.wheel_dof[0]],
                                   "phi2dot_rad_s": qvel[:, ix.wheel_dof[1]],
                                   "i1_A": act[:, 0], "i2_A": act[:, 1], "U1_V": ctrl[:, 0], "U2_V": ctrl[:, 1]}
    N, Fx, Fy, vlong, vlat, util = [], [], [], [], [], []
    for k in range(2):
        found, F, _, pos = contact(k)
        Nk = F[:, 2]
        N.append(Nk)
        fx, fy = F[:, 0] * c + F[:, 1] * sn, -F[:, 0] * sn + F[:, 1] * c
        Fx.append(fx)
        Fy.append(fy)
        centre = sd[:, ix.wheel_pos[k]]
        pc = np.where(found[:, None] > 0, pos, centre - np.array([0.0, 0.0, p.r]))
        vpt = sd[:, ix.wheel_vel[k]] + np.cross(sd[:, ix.wheel_angvel[k]], pc - centre)
        vlong.append(vpt[:, 0] * c + vpt[:, 1] * sn)
        vlat.append(-vpt[:, 0] * sn + vpt[:, 1] * c)
        with np.errstate(divide="ignore", invalid="ignore"):
            util.append(np.where(Nk > 0, np.hypot(fx, fy) / (p.f * Nk), np.nan))
    cols["N1_N"], cols["N2_N"] = N
    if closed_loop:
        Delta = np.array([r[0] for r in readings])
        sx = np.array([r[1] for r in readings])
        sy = np.array([r[2] for r in readings])
        lost = np.array([r[3] for r in readings])
    else:
        rd = sensor.read(p, path, qpos[:, 0], qpos[:, 1], psi)
        Delta, sx, sy, lost = rd.Delta, rd.sensor_x, rd.sensor_y, rd.lost
    cols["Delta_m"] = np.asarray(Delta, float)
    v1 = sd[:, ix.c1_vel]
    a1 = sd[:, ix.c1_acc]
    speed = np.hypot(v1[:, 0], v1[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = (v1[:, 0] * a1[:, 1] - v1[:, 1] * a1[:, 0]) / speed**3
    cols["curvature_1_m"] = np.where(speed > 1e-3, kappa, np.nan)  # undefined at rest
    with np.errstate(divide="ignore", invalid="ignore"):
        cols["slip_margin_eq8"] = np.abs(Fy[0] + Fy[1]) / (p.f * (N[0] + N[1]))
    cols["sensor_x_m"], cols["sensor_y_m"] = np.asarray(sx, float), np.asarray(sy, float)
    assert all(c_ in cols for c_ in SHARED_COLUMNS)

    cols["Ncaster_N"] = contact(2)[1][:, 2]
    cols["Fx1_N"], cols["Fy1_N"], cols["Fx2_N"], cols["Fy2_N"] = Fx[0], Fy[0], Fx[1], Fy[1]
    cols["util1"], cols["util2"] = util
    cols["vslip_long1_m_s"], cols["vslip_lat1_m_s"] = vlong[0], vlat[0]
    cols["vslip_long2_m_s"], cols["vslip_lat2_m_s"] = vlong[1], vlat[1]
    cols["roll_rad"], cols["pitch_rad"] = roll, pitch
    events: list[Event] = []
    cols["ncontact1"], cols["ncontact2"] = contact(0)[0], contact(1)[0]  # MuJoCo contacts per wheel
    cols["z_A_m"] = qpos[:, 2]
    # lateral (y1) acceleration of C1, horizontal body frame
    cols["ay_C1_m_s2"] = -a1[:, 0] * sn + a1[:, 1] * c
    # rolling-resistance torque on each wheel as applied (N m)
    cols["Mroll1_Nm"], cols["Mroll2_Nm"] = mroll[:, 0], mroll[:, 1]
    lost = np.asarray(lost, bool)
    cols["line_lost"] = lost.astype(float)
    for i in np.flatnonzero(lost & ~np.concatenate(([False], lost[:-1]))):
        events.append(Event(float(t[i]), "line_lost", f"|Delta_raw| > sensor half-width {p.sensor_halfwidth:g} m"))
    return cols, events

