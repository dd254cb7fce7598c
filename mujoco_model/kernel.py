"""The control tick, compiled: the per-tick work of every MuJoCo run in one numba loop.

What a tick does (`advance`, for ticks k0 .. k1 of a run; `Simulation.tick` is one such tick):

1. inputs: the closed loop (the line sensor ``robot.sensor.read_kernel`` at A's pose, eq. (9)
   ``robot.controller.voltages_kernel``) or the open-loop voltages the caller computed;
2. rolling resistance: the wheel hinges' friction loss ``delta N_k`` from the normal forces of the
   last step, and the chassis' reaction torque (``mujoco_model.simulation`` explains both);
3. ``nstep`` MuJoCo steps; on a logged tick the first is split into ``mj_step1`` / ``mj_step2``
   and the log row takes the state between them and the forces after them;
4. every ``CHECK_EVERY_TICKS`` ticks the state check (MuJoCo's warnings, speed, NaN, height);
5. the normal forces and rolling torques of the tick's last step, for the next tick.

Why compiled: the MuJoCo work of a tick (two 0.5 ms steps of this robot) is ~20 us; the same
steps driven from Python cost ~9 us more (attribute look-ups, calls on 2-vectors, the log row's
copies), which made the runner 0.65-0.69x a bare ``mj_step`` loop (`docs/performance.md`).

How: MuJoCo's C API is called by symbol name (``mj_step``, ``mj_step1``, ``mj_step2``,
``mj_getState`` of the installed package's ``libmujoco``, loaded with llvmlite), so the compiled
code is cached on disk like the sensor kernels; the model and data are the Python binding's own
(``MjModel._address``, ``MjData._address``), the arrays numpy views on MuJoCo's fixed buffers,
looked up once per `Simulation`. One array moves: ``mjData.efc_force`` lives in the arena, which
is laid out anew at each step, so the kernel reads its current address from the pointer field of
``mjData`` (found from ``mujoco.introspect``'s field order and checked against the binding's
view, `pointer_field`) and copies the wheels' friction-loss rows from there.
"""

from __future__ import annotations

import ctypes
import math
from pathlib import Path as FsPath

import llvmlite.binding as llvm
import mujoco
import numpy as np
from mujoco.introspect import ast_nodes, structs
from numba import boolean, float64, int32, int64, njit, types, uint64, uintp
from numba.extending import register_jitable

from robot import arrays as arrays_module
from robot import controller as controller_module
from robot import path as path_module
from robot import sensor as sensor_module
from robot.arrays import source_stamp
from robot.controller import voltages_kernel
from robot.errors import UserError
from robot.path import TABLES
from robot.sensor import read_kernel

llvm.load_library_permanently(str(next(FsPath(mujoco.__file__).parent.glob("libmujoco.so*"))))
# pointers passed as integers (the x86-64 / aarch64 C calling conventions pass both alike)
_mj_step = types.ExternalFunction("mj_step", types.void(uintp, uintp))
_mj_step1 = types.ExternalFunction("mj_step1", types.void(uintp, uintp))
_mj_step2 = types.ExternalFunction("mj_step2", types.void(uintp, uintp))
_mj_getState = types.ExternalFunction("mj_getState", types.void(uintp, uintp, uintp, int32))
_memcpy = types.ExternalFunction("memcpy", uintp(uintp, uintp, uintp))

# rolling-resistance modes (`MujocoSettings.rolling`)
FRICTIONLOSS, CONDIM6, NONE = 0, 1, 2
MODES = {"frictionloss": FRICTIONLOSS, "condim6": CONDIM6, "none": NONE}
# how `advance` ended: all ticks done; A reached x_stop at tick k (not stepped); tick k is the run's
# last (not stepped: its row is `Simulation.record`'s); the state check after tick k failed
DONE, X_STOP, LAST, FAILED = 0, 1, 2, 3

# fcfg: the float constants of a run, icfg: the integer ones (indices into these two arrays)
F_DT_TICK, F_T_OFFSET, F_X_STOP, F_DISTANCE, F_HALFWIDTH, F_U0, F_K, F_U_MAX, F_DELTA, F_MAX_SPEED = range(10)
NF = 10
(I_N_TICKS, I_NSTEP, I_EVERY, I_RECORD, I_CLOSED, I_MODE, I_FLOOR, I_DOF0, I_DOF1, I_N0, I_N1, I_C0, I_C1,
 I_CHASSIS, I_STATE_END, I_SIG, I_CHECK_EVERY) = range(17)
NI = 17
# fst: the float state carried from tick to tick; ist: the integer state
S_N1, S_N2, S_TAU1, S_TAU2, S_LAST_SIGN = range(5)
NFS = 5
S_STEPS, S_TO_CHECK, S_NROW, S_CHECKED_STEPS = range(4)
NIS = 4


_field_offset: dict[str, int] = {}  # byte offset of a pointer field in mjData (the same for every mjData)


def pointer_field(d: mujoco.MjData, name: str) -> np.ndarray:
    """A one-element uint64 view on the pointer field `name` of `d`'s mjData struct: it holds the
    current address of that array. The field's place is counted from the field ``qvel`` along
    mujoco.introspect's field order (all fields from ``buffer`` to ``efc_force`` are pointers,
    which is checked); the ``qvel`` field's own place is found once by its value. Checked on the
    fields ``qpos``, ``qvel``, ``act``, ``ctrl`` and ``sensordata`` against the binding's views; a
    UserError if MuJoCo's layout is not what mujoco.introspect describes."""
    fields = structs.STRUCTS["mjData"].fields
    names = [f.name for f in fields]
    i_ref = names.index("qvel")

    def offset(field: str) -> int:
        i = names.index(field)
        lo, hi = min(i, i_ref), max(i, i_ref)
        if not all(isinstance(f.type, ast_nodes.PointerType) for f in fields[lo:hi + 1]):
            raise UserError(f"mjData field {field!r}: not all fields between it and qvel are pointers")
        return _field_offset["qvel"] + 8 * (i - i_ref)

    if "qvel" not in _field_offset:
        _field_offset["qvel"] = _find_word(d._address, d.qvel.ctypes.data)
    for field in ("qpos", "qvel", "act", "ctrl", "sensordata"):
        arr = getattr(d, field)
        if arr.size and int(_word_view(d._address + offset(field))[0]) != arr.ctypes.data:
            raise UserError(f"MuJoCo {mujoco.__version__}: mjData's layout differs from mujoco.introspect's "
                            f"(field {field}); the compiled tick needs the pinned MuJoCo (constraints.txt)")
    return _word_view(d._address + offset(name))


def _word_view(address: int) -> np.ndarray:
    return np.ctypeslib.as_array((ctypes.c_uint64 * 1).from_address(address))


def _find_word(start: int, value: int, max_words: int = 1 << 20) -> int:
    """Byte offset from `start` of the first 8-byte word equal to `value` (read word by word, so
    that nothing past the word found is touched)."""
    for k in range(max_words):
        if ctypes.c_uint64.from_address(start + 8 * k).value == value:
            return 8 * k
    raise UserError("mjData: the field qvel was not found in the struct")


@njit(float64(float64), cache=True)
def _positive(x):
    """max(x, 0.0) with Python's semantics (the first argument unless the second is larger: a NaN
    stays NaN and shows up in the state check)."""
    return 0.0 if 0.0 > x else x


@njit(boolean(float64[::1], float64[::1], int32[:], float64), cache=True)
def state_ok(qpos, qvel, warnings, max_speed):
    """The state check (`Simulation.check`): no MuJoCo warning since the run started, every |qvel|
    within `max_speed`, qvel finite, the height of A within (-1, 100) m."""
    for w in warnings:
        if w != 0:
            return False
    vmax, total = 0.0, 0.0
    for v in qvel:
        vmax = max(vmax, abs(v))
        total += v
    return vmax <= max_speed and math.isfinite(total) and -1.0 < qpos[2] < 100.0


@njit(types.UniTuple(float64, 2)(int64, float64[::1], int64, int64, uint64[::1], float64[::1], float64[::1],
                                  int64, int64, float64[::1], int64), cache=True)
def rolling_torques(mode, fl, dof0, dof1, efc_field, scratch, sd, c0, c1, xmat, chassis):
    """The rolling-resistance torque on each wheel now (N m): mode FRICTIONLOSS, the wheel
    hinges' friction-loss constraint forces (rows 0 and 1 of efc_force, those that exist: a row
    exists only for friction loss > 0; `simulation._check_friction_rows`); CONDIM6, the contact
    torque about the axle (the chassis' y1); NONE, zero."""
    if mode == FRICTIONLOSS:
        on0, on1 = fl[dof0] > 0.0, fl[dof1] > 0.0
        if on0 and on1:
            _memcpy(scratch.ctypes.data, efc_field[0], 16)
            return scratch[0], scratch[1]
        if on0 or on1:
            _memcpy(scratch.ctypes.data, efc_field[0], 8)
            return (scratch[0], 0.0) if on0 else (0.0, scratch[0])
        return 0.0, 0.0
    if mode == CONDIM6:
        b = 9 * chassis  # xmat row-major: the axle y1 is column 1
        a0, a1, a2 = xmat[b + 1], xmat[b + 4], xmat[b + 7]
        return (sd[c0 + 4] * a0 + sd[c0 + 5] * a1 + sd[c0 + 6] * a2,
                sd[c1 + 4] * a0 + sd[c1 + 5] * a1 + sd[c1 + 6] * a2)
    return 0.0, 0.0


@register_jitable
def _reading(qpos, lines, arcs, distance, halfwidth, last_sign):
    """The body of `reading`."""
    w, x, y, z = qpos[3], qpos[4], qpos[5], qpos[6]
    psi = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))  # the yaw of `simulation.quat_to_rpy`
    Delta, raw, sx, sy = read_kernel(lines, arcs, qpos[0], qpos[1], psi, distance, halfwidth, last_sign)
    return Delta, sx, sy, not abs(raw) <= abs(Delta) + 1e-12  # sensor.lost_scalar


@njit(types.void(float64[:, ::1], int64, float64, float64, float64, boolean), cache=True)
def _put_reading(readings, i, Delta, sx, sy, lost):
    readings[i, 0], readings[i, 1], readings[i, 2], readings[i, 3] = Delta, sx, sy, 1.0 if lost else 0.0


_READING = types.Tuple((float64, float64, float64, boolean))(float64[::1], *TABLES, float64, float64, float64)
_ADVANCE = types.UniTuple(int64, 2)(
    uintp, uintp, int64, int64, float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[::1], int64[::1],
    float64[::1], int64[::1], float64[::1], float64[::1], float64[::1], float64[::1], float64[::1], float64[::1],
    int32[:], uint64[::1], float64[::1], *TABLES)


@register_jitable
def _advance(ma, da, k0, k1, U, buf, readings, fst, ist, fcfg, icfg, qpos, qvel, ctrl, sd, fl, xmat, warnings,
             efc_field, scratch, lines, arcs):
    """Ticks k0 .. k1 - 1 of a run (t = k dt_tick + t_offset): see the module docstring. U: the
    open-loop voltages of these ticks (rows k - k0), unused in the closed loop; buf / readings: the
    run's raw log rows and the closed loop's readings (Delta, sensor x, sensor y, lost), filled at
    row ist[S_NROW] on every `every`-th tick. Returns (status, k): DONE (k = k1), X_STOP, LAST or
    FAILED at tick k (module constants). fst / ist: the state carried between ticks, updated."""
    dt_tick, t_offset, x_stop = fcfg[F_DT_TICK], fcfg[F_T_OFFSET], fcfg[F_X_STOP]
    delta, max_speed = fcfg[F_DELTA], fcfg[F_MAX_SPEED]
    n_ticks, nstep, every = icfg[I_N_TICKS], icfg[I_NSTEP], icfg[I_EVERY]
    record, closed, mode, floor = icfg[I_RECORD] != 0, icfg[I_CLOSED] != 0, icfg[I_MODE], icfg[I_FLOOR] != 0
    dof0, dof1, n0, n1, c0, c1 = icfg[I_DOF0], icfg[I_DOF1], icfg[I_N0], icfg[I_N1], icfg[I_C0], icfg[I_C1]
    chassis, state_end, sig = icfg[I_CHASSIS], icfg[I_STATE_END], np.int32(icfg[I_SIG])
    nsd = sd.shape[0]
    Delta = sx = sy = 0.0
    lost = False
    for k in range(k0, k1):
        t = k * dt_tick + t_offset
        if qpos[0] >= x_stop:  # x_stop NaN: never
            if record and closed:
                Delta, sx, sy, lost = _reading(qpos, lines, arcs, fcfg[F_DISTANCE], fcfg[F_HALFWIDTH], fst[S_LAST_SIGN])
                _put_reading(readings, ist[S_NROW], Delta, sx, sy, lost)
            return X_STOP, k
        if closed:
            Delta, sx, sy, lost = _reading(qpos, lines, arcs, fcfg[F_DISTANCE], fcfg[F_HALFWIDTH], fst[S_LAST_SIGN])
            if Delta != 0:
                fst[S_LAST_SIGN] = math.copysign(1.0, Delta)
            U1, U2 = voltages_kernel(fcfg[F_U0], fcfg[F_K], fcfg[F_U_MAX], Delta)  # eq. (9)
        else:
            U1, U2 = U[k - k0, 0], U[k - k0, 1]
        log_row = record and k % every == 0
        if log_row and closed:
            _put_reading(readings, ist[S_NROW], Delta, sx, sy, lost)
        if k == n_ticks:  # the run's last row: the state's own forces (`Simulation.record`)
            if log_row:
                ctrl[0], ctrl[1] = U1, U2
            return LAST, k
        ctrl[0], ctrl[1] = U1, U2
        if mode == FRICTIONLOSS:  # delta N_k from the N_k of the last step
            fl[dof0] = delta * _positive(fst[S_N1])
            fl[dof1] = delta * _positive(fst[S_N2])
            if floor:  # the chassis gets the hinges' reaction back: rolling resistance is a floor couple
                ctrl[2] = fst[S_TAU1] + fst[S_TAU2]
        if log_row:  # mj_step split in its two halves: the state's forces are computed between them
            row = buf[ist[S_NROW]]
            _mj_step1(ma, da)
            _mj_getState(ma, da, row.ctypes.data, sig)  # t, qpos, qvel, act, ctrl
            row[0] = t
            _mj_step2(ma, da)
            row[state_end:state_end + nsd] = sd
            row[-2], row[-1] = rolling_torques(mode, fl, dof0, dof1, efc_field, scratch, sd, c0, c1, xmat, chassis)
            ist[S_NROW] += 1
            for _ in range(nstep - 1):
                _mj_step(ma, da)
        else:
            for _ in range(nstep):
                _mj_step(ma, da)
        ist[S_STEPS] += nstep
        ist[S_TO_CHECK] -= 1
        if ist[S_TO_CHECK] <= 0:
            if not state_ok(qpos, qvel, warnings, max_speed):
                return FAILED, k
            ist[S_TO_CHECK] = icfg[I_CHECK_EVERY]
            ist[S_CHECKED_STEPS] = ist[S_STEPS]
        if mode == FRICTIONLOSS:
            fst[S_N1], fst[S_N2] = sd[n0], sd[n1]
            fst[S_TAU1], fst[S_TAU2] = rolling_torques(mode, fl, dof0, dof1, efc_field, scratch, sd, c0, c1,
                                                       xmat, chassis)
    return DONE, k1


def _compile_kernels(stamp: str):
    """`_reading` and `_advance` compiled (or loaded from numba's disk cache) at import. numba's
    cache checks only this file, not those of the functions compiled in (the sensor, robot.path,
    eq. (9), robot.arrays): `stamp`, their `source_stamp`, is in the cache key, so an edit there recompiles."""

    @njit(_READING, cache=True)
    def reading(qpos, lines, arcs, distance, halfwidth, last_sign):
        """`robot.sensor.read_kernel` at A's pose in MuJoCo's qpos (x, y, z, quaternion w x y z):
        (Delta, sensor x, sensor y, line lost)."""
        _ = stamp  # in numba's cache key
        return _reading(qpos, lines, arcs, distance, halfwidth, last_sign)

    @njit(_ADVANCE, cache=True)
    def advance(ma, da, k0, k1, U, buf, readings, fst, ist, fcfg, icfg, qpos, qvel, ctrl, sd, fl, xmat, warnings,
                efc_field, scratch, lines, arcs):
        """`_advance`, compiled."""
        _ = stamp  # in numba's cache key
        return _advance(ma, da, k0, k1, U, buf, readings, fst, ist, fcfg, icfg, qpos, qvel, ctrl, sd, fl, xmat,
                        warnings, efc_field, scratch, lines, arcs)

    return reading, advance


reading, advance = _compile_kernels(source_stamp(arrays_module, controller_module, path_module, sensor_module))
