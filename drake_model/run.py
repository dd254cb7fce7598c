"""Run the Drake contact model: scenarios, custom open-loop inputs, custom paths.

The same work as ``mujoco_model.run``: the shared controller (``robot.sensor`` + eq. (9) of
``robot.controller``) sampled at ``p.control_rate`` and held for the control period, or
open-loop voltages ``voltages(p, t)`` sampled at the same ticks. Between two ticks the Drake
`Simulator` advances one control period (``nstep`` plant steps) with every input held: the
motors' desired wheel speeds U_k / (n c) (`drake_model.motor`) and the rolling-resistance torques.

Rolling resistance: at every tick, wheel k gets the torque

    Mroll_k = -delta N_k tanh(phidot_k / eps),   eps = settings.rolling_sign_speed,

with N_k the wheel's normal force from the contact results of the last step and phidot_k its
speed at the tick's start, held for the tick (explicit). The smooth sign is within 0.5 % of
sign(phidot) for |phidot| > 3 eps; the default eps = 0.01 rad/s is 0.75 mm/s at the rim. It is a
couple from the floor (the normal force shifted by delta): applied as a generalized force on the
wheel joint with the chassis given the reaction back (a torque tau_1 + tau_2 about the chassis' y1
axis, world-frame, as of the tick's start), so its reaction is in the floor, as MuJoCo's default.

A run fails loudly (``UserError`` naming the time) on a Drake solver failure, a NaN or an
exploding state; it never returns a result that looks valid.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Callable

import numpy as np

from drake_model import motor
from drake_model.build import Robot, build, check_time_step, make_simulator
from drake_model.settings import DEFAULT, DrakeSettings
from robot import controller, onsets, sensor
from robot.errors import UserError
from robot.params import Params
from robot.path import Path
from robot.results import SHARED_COLUMNS, Event, RunResult
from robot.scenarios import Scenario

VoltageFn = Callable[[Params, float], tuple[float, float]]

# extra columns (beyond SHARED_COLUMNS), the same names, units and signs as MuJoCo's (its event
# states lifted1/2, slip1/2 are left to the shared onset detector); listed in docs/drake_model.md
EXTRA_COLUMNS = (
    "Ncaster_N", "Fx1_N", "Fy1_N", "Fx2_N", "Fy2_N", "util1", "util2",
    "vslip_long1_m_s", "vslip_lat1_m_s", "vslip_long2_m_s", "vslip_lat2_m_s",
    "roll_rad", "pitch_rad", "z_A_m", "ay_C1_m_s2", "Mroll1_Nm", "Mroll2_Nm", "ncontact1", "ncontact2",
    "line_lost",
)

# control ticks between two state checks (NaN, speed limit, height of A): 10 ms at 1 kHz; a
# failing run stops within that much model time of the failure and its error names the window
CHECK_EVERY_TICKS = 10
# the height of A must stay in this band (m): below the floor or far above it is an exploded state
Z_A_BAND = (-1.0, 100.0)

# a raw log row: t | q_k | v_k | q_k+1 | v_k+1 | U1 U2 | Mroll1 Mroll2 | 3 contacts x CONTACT_FIELDS
CONTACT_FIELDS = 8  # found, force on the robot body (3, world), contact point (3, world), slip speed


class Simulation:
    """One Drake robot, stepped control tick by control tick (the building block of every run).

    ``Simulation(p, path, settings, start)`` builds and settles the model (``settings.settle_s``
    with zero voltage, then the horizontal pose is put back exactly at `start` with zero
    velocity). ``tick(U1, U2)`` advances one control period.
    """

    def __init__(self, p: Params, path: Path | None = None, settings: DrakeSettings | None = None,
                 start: tuple[float, float, float] | None = None, settle: bool = True):
        self.p = p
        self.s = settings or DEFAULT
        if not isinstance(self.s, DrakeSettings):
            raise UserError(f"Drake settings must be a DrakeSettings, got {type(self.s).__name__}")
        self.path = path
        self.start = tuple(float(v) for v in (start or (path.start if path is not None else (0.3, 1.0, 0.0))))
        self.nstep = check_time_step(p, self.s)
        self.dt_tick = self.nstep * self.s.time_step
        self.robot: Robot = build(p, self.s, self.start)
        self.plant = self.robot.plant
        self.simulator = make_simulator(self.robot)
        self.context = self.simulator.get_mutable_context()
        self.pc = self.plant.GetMyMutableContextFromRoot(self.context)
        model = self.plant.GetModelInstanceByName("DefaultModelInstance")
        self._xd_port = self.plant.get_desired_state_input_port(model)
        self._gf_port = self.plant.get_applied_generalized_force_input_port()
        self._cr_port = self.plant.get_contact_results_output_port()
        self.nq, self.nv = self.plant.num_positions(), self.plant.num_velocities()
        self._xd = np.zeros(4)
        self._gf = np.zeros(self.nv)
        self._xd_port.FixValue(self.pc, self._xd)
        self._gf_port.FixValue(self.pc, self._gf)
        r = self.robot
        self._wq, self._wv = r.wheel_q, r.wheel_v
        self._wheel_index = (int(r.wheels[0].index()), int(r.wheels[1].index()))
        self._cq, self._cv = r.chassis_q, r.chassis_v
        self._nc = p.n * p.c
        self._delta = float(p.delta)
        self._eps = float(self.s.rolling_sign_speed)
        self._max_speed = float(self.s.max_speed)
        self.nraw = 1 + 2 * (self.nq + self.nv) + 4 + 3 * CONTACT_FIELDS
        self._last_N = (0.0, 0.0)
        self._last_tau = (0.0, 0.0)
        self.t0 = 0.0  # Drake time of the run's t = 0
        self.steps = 0
        self._ticks_to_check = CHECK_EVERY_TICKS
        self._checked_t = 0.0
        self.settling = False
        self.simulator.Initialize()
        if settle:
            self.settle()

    # ---- state ---------------------------------------------------------------------------------
    @property
    def t(self) -> float:
        return self.context.get_time() - self.t0

    def state(self) -> np.ndarray:
        """Positions then velocities (Drake's order: chassis quaternion wxyz, A's xyz, wheel angles;
        chassis angular then linear velocity in the world frame, wheel speeds)."""
        return self.plant.GetPositionsAndVelocities(self.pc)

    def contacts(self) -> np.ndarray:
        """(3, CONTACT_FIELDS): wheel 1, wheel 2, caster, each found (0/1), the floor's force on the
        robot body (N, world frame), the contact point (m, world) and the slip speed (m/s), from the
        last step's contact results (Drake: geometry at the step's start, velocities at its end)."""
        out = np.zeros((3, CONTACT_FIELDS))
        cr = self._cr_port.Eval(self.pc)
        slot = self.robot.body_slot
        for i in range(cr.num_point_pair_contacts()):
            info = cr.point_pair_contact_info(i)
            a, b = int(info.bodyA_index()), int(info.bodyB_index())
            if b in slot:  # contact_force() is the force on body B
                k, F = slot[b], info.contact_force()
            else:
                k, F = slot[a], -info.contact_force()
            out[k, 0] += 1.0
            out[k, 1:4] += F
            out[k, 4:7] = info.contact_point()
            out[k, 7] = info.slip_speed()
        return out

    def normal_forces(self) -> tuple[float, float]:
        """N1, N2 (N) from the last step's contact results (only what rolling resistance needs:
        the per-tick look-up, a third of the cost of `contacts`)."""
        cr = self._cr_port.Eval(self.pc)
        wheel1, wheel2 = self._wheel_index
        N1 = N2 = 0.0
        for i in range(cr.num_point_pair_contacts()):
            info = cr.point_pair_contact_info(i)
            b = int(info.bodyB_index())
            if b == wheel1 or b == wheel2:
                Fz = float(info.contact_force()[2])
            else:
                b = int(info.bodyA_index())
                Fz = -float(info.contact_force()[2])
            if b == wheel1:
                N1 += Fz
            elif b == wheel2:
                N2 += Fz
        return N1, N2

    # ---- stepping ------------------------------------------------------------------------------
    def rolling_torques(self, x: np.ndarray) -> tuple[float, float]:
        """-delta N_k tanh(phidot_k / eps) (N m) with N_k of the last step and phidot_k from `x`."""
        N1, N2 = self._last_N
        w1, w2 = float(x[self.nq + self._wv[0]]), float(x[self.nq + self._wv[1]])
        return (-self._delta * max(N1, 0.0) * math.tanh(w1 / self._eps),
                -self._delta * max(N2, 0.0) * math.tanh(w2 / self._eps))

    def tick(self, U1: float, U2: float, log: np.ndarray | None = None, t_log: float | None = None,
             x: np.ndarray | None = None) -> None:
        """Hold (U1, U2) and the rolling torques for one control period.

        log: a raw row to fill: the state at the tick's start, the state at its end, the inputs
        held, and the contact results of the tick's last step. t_log: the row's time. x: the
        state now if the caller has it (`state()`)."""
        if x is None:
            x = self.state()
        tau1, tau2 = self.rolling_torques(x)
        self._last_tau = (tau1, tau2)
        nc = self._nc
        self._xd[2], self._xd[3] = U1 / nc, U2 / nc  # desired wheel speeds; Kp = 0: angles unused
        self._xd_port.FixValue(self.pc, self._xd)
        gf = self._gf
        gf[self._wv[0]], gf[self._wv[1]] = tau1, tau2
        # the joint torques' reaction on the chassis, given back: the couple's reaction is the floor's
        quat = x[self._cq:self._cq + 4]
        qw, qx, qy, qz = quat / math.sqrt(float(quat @ quat))  # Drake's state quaternion is off unit norm
        y1 = (2 * (qx * qy - qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz + qw * qx))  # R_WC[:, 1]
        c = self._cv
        gf[c], gf[c + 1], gf[c + 2] = ((tau1 + tau2) * y1[0], (tau1 + tau2) * y1[1], (tau1 + tau2) * y1[2])
        self._gf_port.FixValue(self.pc, gf)
        t_end = self.t0 + (self.steps + self.nstep) * self.s.time_step
        try:
            self.simulator.AdvanceTo(t_end)
        except RuntimeError as exc:
            t = self.steps * self.s.time_step
            raise UserError(f"Drake run failed between t = {t:.6f} s and t = {t + self.dt_tick:.6f} s"
                            f"{' (while settling)' if self.settling else ''}: {exc}") from None
        self.steps += self.nstep
        if log is None:
            self._last_N = self.normal_forces()
        else:
            cont = self.contacts()
            self._last_N = (float(cont[0, 3]), float(cont[1, 3]))
            n = self.nq + self.nv
            log[0] = self.t - self.dt_tick if t_log is None else t_log
            log[1:1 + n] = x
            log[1 + n:1 + 2 * n] = self.state()
            i = 1 + 2 * n
            log[i:i + 4] = (U1, U2, tau1, tau2)
            log[i + 4:] = cont.ravel()
        self._ticks_to_check -= 1
        if self._ticks_to_check <= 0:
            self.check()

    def check(self) -> None:
        """Raise UserError on a NaN or an exploding state (run every CHECK_EVERY_TICKS ticks)."""
        x = self.state()
        v = x[self.nq:]
        z = float(x[self._cq + 6])
        vmax = float(np.max(np.abs(v)))
        if not (np.isfinite(x).all() and vmax <= self._max_speed and Z_A_BAND[0] < z < Z_A_BAND[1]
                and all(math.isfinite(n) for n in self._last_N)):
            t = self.steps * self.s.time_step
            where = (f"Drake run failed between t = {self._checked_t:.6f} s and t = {t:.6f} s (the state "
                     f"checks at these times passed and failed{', while settling' if self.settling else ''})")
            if not np.isfinite(x).all() or not all(math.isfinite(n) for n in self._last_N):
                raise UserError(f"{where}: NaN in the state or the contact forces")
            raise UserError(f"{where}: the state exploded (max |v| = {vmax:.3g}, limit {self._max_speed:g}; "
                            f"height of A = {z:.3g} m)")
        self._ticks_to_check = CHECK_EVERY_TICKS
        self._checked_t = self.steps * self.s.time_step

    def settle(self) -> None:
        """Let the compliant contacts find their equilibrium at zero voltage, then reset pose and time."""
        n = int(round(self.s.settle_s / self.dt_tick))
        self.settling = True
        for _ in range(n):
            self.tick(0.0, 0.0)
        self.check()
        self.settling = False
        self.place(self.start)

    def place(self, start, V: float = 0.0, Omega: float = 0.0) -> None:
        """Put A at (x, y, psi) keeping the settled height, roll and pitch; set a rolling motion with
        speed V of A and yaw rate Omega (wheels rolling without slip); run time back to 0."""
        p = self.p
        x0, y0, psi0 = (float(v) for v in start)
        x = self.state()
        roll, pitch, _ = quat_to_rpy(x[self._cq:self._cq + 4])
        q = _rpy_to_quat(float(roll), float(pitch), psi0)
        x[self._cq:self._cq + 4] = q
        x[self._cq + 4:self._cq + 6] = (x0, y0)
        v = np.zeros(self.nv)
        v[self._cv:self._cv + 3] = (0.0, 0.0, Omega)  # world-frame angular velocity
        v[self._cv + 3:self._cv + 6] = (V * math.cos(psi0), V * math.sin(psi0), 0.0)
        v[self._wv[0]] = (V + p.l * Omega) / p.r  # r phi1dot = V + l Omega (wheel 1 at y1 = -l)
        v[self._wv[1]] = (V - p.l * Omega) / p.r
        x[self.nq:] = v
        self.plant.SetPositionsAndVelocities(self.pc, x)
        self.context.SetTime(0.0)
        self.simulator.Initialize()
        self._last_tau = (0.0, 0.0)
        self.t0 = 0.0
        self.steps = 0
        self._checked_t = 0.0
        self._ticks_to_check = CHECK_EVERY_TICKS


def quat_to_rpy(q: np.ndarray):
    """Roll, pitch, yaw (ZYX Euler) of quaternions (..., 4) in w, x, y, z order (normalised first:
    Drake's discrete step leaves the state's quaternion off unit norm by ~1e-5)."""
    q = np.asarray(q, float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def _rpy_to_quat(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """The quaternion (w, x, y, z) of R = Rz(yaw) Ry(pitch) Rx(roll) (the inverse of `quat_to_rpy`)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy])


def _quat_to_mat(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (n, 3, 3) of quaternions (n, 4), w x y z (normalised first, as Drake does)."""
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def run(p: Params, path: Path, *, voltages: VoltageFn | None = None, duration_s: float,
        x_stop: float | None = None, start: tuple[float, float, float] | None = None,
        settings: DrakeSettings | None = None, log_rate_hz: float = 500.0,
        initial_velocity: tuple[float, float] = (0.0, 0.0), name: str = "custom") -> RunResult:
    """Run the Drake model on `path` (the pure function API, as ``mujoco_model.run.run``).

    voltages: ``(p, t) -> (U1, U2)`` open-loop inputs (clipped to +-p.U_max), or None for the
    closed loop of eq. (9) (line sensor + controller, at ``p.control_rate``). x_stop: stop when
    A's x >= x_stop (an error if `duration_s` runs out first). initial_velocity: (V, Omega) of a
    rolling start, wheels rolling without slip.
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
    if tuple(initial_velocity) != (0.0, 0.0):
        sim.place(sim.start, *(float(v) for v in initial_velocity))
    wall_settled = _time.perf_counter()
    n_ticks = int(math.ceil(duration_s / sim.dt_tick - 1e-9))
    buf = np.empty((n_ticks // every + 2, sim.nraw))
    nrow = 0
    readings = []
    last_sign = 1.0
    end_detail = f"t = {duration_s:g} s reached"
    reached = x_stop is None
    U_max = float(p.U_max)
    limited = math.isfinite(U_max)
    closed = voltages is None
    xq = sim._cq + 4  # index of A's x in the positions
    for k in range(n_ticks + 1):
        t = k * sim.dt_tick  # exact tick times for the inputs (voltage steps land on their tick)
        x = sim.state()
        last = k == n_ticks
        if x_stop is not None and x[xq] >= x_stop:
            end_detail = f"x of A = {x[xq]:.4f} m >= x_stop = {x_stop:g} m"
            reached = True
            last = True
        if closed:
            psi = float(quat_to_rpy(x[sim._cq:sim._cq + 4])[2])
            Delta, raw, sx, sy = sensor.read_scalar(p, path, float(x[xq]), float(x[xq + 1]), psi, last_sign)
            rd = (Delta, sx, sy, sensor.lost_scalar(Delta, raw))
            if Delta != 0:
                last_sign = math.copysign(1.0, Delta)
            U1, U2 = controller.voltages(p, float(Delta))  # eq. (9), its float path
        else:
            rd = None
            U1, U2 = voltages(p, t)
            U1, U2 = float(U1), float(U2)
            if limited:
                U1, U2 = min(max(U1, -U_max), U_max), min(max(U2, -U_max), U_max)
        if k % every == 0 or last:
            # the last row too is a full tick: its forces are those of the step from its state
            readings.append(rd)
            sim.tick(U1, U2, buf[nrow], t, x)
            nrow += 1
        else:
            sim.tick(U1, U2, x=x)
        if last:
            break
    sim.check()
    if not reached:
        x = sim.state()
        raise UserError(f"Drake run {name!r}: duration {duration_s:g} s ran out before x of A reached "
                        f"x_stop = {x_stop:g} m (x = {x[xq]:.4f} m)")
    wall = _time.perf_counter() - wall_settled
    extra = {
        "drake_settings": s.to_dict(),
        "drake": {
            "time_step_s": s.time_step, "steps_per_control_tick": sim.nstep, "control_rate_hz": p.control_rate,
            "log_rate_hz": p.control_rate / every, "steps": sim.steps, "wall_s": wall,
            "build_and_settle_wall_s": wall_settled - wall0,
            "steps_per_second": sim.steps / wall if wall > 0 else None,
            "drake_version": _drake_version(),
        },
    }
    columns, events = _columns(p, sim, path, buf[:nrow], readings, closed)
    events += onsets.attach(p, columns, extra)  # lift-off, saturation, sliding: the shared definitions
    events.append(Event(float(columns["t_s"][-1]), "end", end_detail))
    events.sort(key=lambda e: e.t_s)
    return RunResult(name, "drake", p, columns, events, extra)


def _drake_version() -> str | None:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("drake")
    except PackageNotFoundError:
        return None


def run_scenario(p: Params, scenario: Scenario, duration_s: float | None = None,
                 settings: DrakeSettings | None = None, log_rate_hz: float = 500.0) -> RunResult:
    """Run one of ``robot.scenarios.SCENARIOS`` (or any `Scenario`) on the Drake model: its
    path, open-loop voltages (or the closed loop), start pose, rolling start, duration, x_stop."""
    if not isinstance(scenario, Scenario):
        raise UserError(f"run_scenario needs a Scenario, got {type(scenario).__name__}")
    return run(p, scenario.path, voltages=scenario.open_loop,
               duration_s=scenario.duration_s if duration_s is None else duration_s,
               x_stop=scenario.x_stop, start=scenario.start, settings=settings,
               log_rate_hz=log_rate_hz, name=scenario.name,
               initial_velocity=tuple(getattr(scenario, "initial_velocity", (0.0, 0.0))))


# ---- turning raw rows into columns and events ------------------------------------------------
def _columns(p: Params, sim: Simulation, path: Path, raw: np.ndarray, readings, closed_loop: bool):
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

    def horizontal(vec):  # world (n, 3) -> along x1, along y1 (the heading frame)
        return vec[:, 0] * c + vec[:, 1] * sn, -vec[:, 0] * sn + vec[:, 1] * c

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
    N, Fx, Fy, vlong, vlat, util = [], [], [], [], [], []
    for k, side in ((0, -1.0), (1, 1.0)):
        found, F, pc = cont[:, k, 0], cont[:, k, 1:4], cont[:, k, 4:7]
        Nk = F[:, 2]
        N.append(Nk)
        fx, fy = horizontal(F)
        Fx.append(fx)
        Fy.append(fy)
        r_AW = R[:, :, 1] * (side * p.l)  # A to the wheel centre, world
        centre = pA + r_AW
        v_centre = vA_end + np.cross(w_end, r_AW)
        w_wheel = w_end + R[:, :, 1] * phidot_end[:, k:k + 1]
        point = np.where(found[:, None] > 0, pc, centre - np.array([0.0, 0.0, p.r]))
        vpt = v_centre + np.cross(w_wheel, point - centre)
        lo, la = horizontal(vpt)
        vlong.append(lo)
        vlat.append(la)
        with np.errstate(divide="ignore", invalid="ignore"):
            util.append(np.where(Nk > 0, np.hypot(fx, fy) / (p.f * Nk), np.nan))
    cols["N1_N"], cols["N2_N"] = N
    if closed_loop:
        Delta = np.array([r[0] for r in readings])
        sx = np.array([r[1] for r in readings])
        sy = np.array([r[2] for r in readings])
        lost = np.array([r[3] for r in readings])
    else:
        rd = sensor.read(p, path, pA[:, 0], pA[:, 1], psi)
        Delta, sx, sy, lost = rd.Delta, rd.sensor_x, rd.sensor_y, rd.lost
    cols["Delta_m"] = np.asarray(Delta, float)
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
    cols["sensor_x_m"], cols["sensor_y_m"] = np.asarray(sx, float), np.asarray(sy, float)
    assert all(c_ in cols for c_ in SHARED_COLUMNS)

    cols["Ncaster_N"] = cont[:, 2, 3]
    cols["Fx1_N"], cols["Fy1_N"], cols["Fx2_N"], cols["Fy2_N"] = Fx[0], Fy[0], Fx[1], Fy[1]
    cols["util1"], cols["util2"] = util
    cols["vslip_long1_m_s"], cols["vslip_lat1_m_s"] = vlong[0], vlat[0]
    cols["vslip_long2_m_s"], cols["vslip_lat2_m_s"] = vlong[1], vlat[1]
    cols["roll_rad"], cols["pitch_rad"] = roll, pitch
    cols["z_A_m"] = pA[:, 2]
    cols["ay_C1_m_s2"] = -a1[:, 0] * sn + a1[:, 1] * c
    cols["Mroll1_Nm"], cols["Mroll2_Nm"] = mroll[:, 0], mroll[:, 1]
    cols["ncontact1"], cols["ncontact2"] = cont[:, 0, 0], cont[:, 1, 0]
    lost = np.asarray(lost, bool)
    cols["line_lost"] = lost.astype(float)
    events: list[Event] = []
    for j in np.flatnonzero(lost & ~np.concatenate(([False], lost[:-1]))):
        events.append(Event(float(t[j]), "line_lost", f"|Delta_raw| > sensor half-width {p.sensor_halfwidth:g} m"))
    assert all(c_ in cols for c_ in EXTRA_COLUMNS)
    return cols, events
