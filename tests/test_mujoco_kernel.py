"""The compiled MuJoCo tick (`mujoco_model.kernel`) against the same tick written with MuJoCo's
Python API, and the one address it reads from mjData's arena."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from mujoco_model import kernel
from mujoco_model.run import run
from mujoco_model.settings import MujocoSettings
from mujoco_model.simulation import Simulation
from robot import controller
from robot.errors import UserError
from robot.params import Params
from robot.path import s_curve, straight_line


@pytest.fixture(scope="module")
def p() -> Params:
    return Params()


def _friction_rows(d, dofs) -> tuple[float, float]:
    """The wheels' friction-loss torques found by searching the constraint rows by type and dof."""
    out = [0.0, 0.0]
    for row in range(d.nefc):
        if d.efc_type[row] == mujoco.mjtConstraint.mjCNSTR_FRICTION_DOF and d.efc_id[row] in dofs:
            out[dofs.index(int(d.efc_id[row]))] = float(d.efc_force[row])
    return out[0], out[1]


def _python_ticks(p: Params, sim: Simulation, n: int, voltages=None, path=None) -> np.ndarray:
    """n control ticks written with MuJoCo's Python API (the loop the kernel replaced): inputs,
    friction loss delta N_k and the chassis' reaction from the last step, nstep steps; returns the
    state (qpos, qvel, act) after every tick."""
    m, d = sim.m, sim.d
    dofs = list(sim._wheel_dofs)
    adr = [sim.ix.contact[k].start + 3 for k in (0, 1)]
    N, tau, last_sign, out = sim._last_N, (0.0, 0.0), 1.0, []
    for k in range(n):
        if voltages is None:
            Delta, _, _, _ = kernel.reading(d.qpos, *path._scalar_pieces, p.sensor_distance, p.sensor_halfwidth,
                                            last_sign)
            if Delta != 0:
                last_sign = float(np.copysign(1.0, Delta))
            U1, U2 = controller.voltages(p, Delta)
        else:
            U1, U2 = controller.limit(p, *voltages(p, k * sim.dt_tick))
        d.ctrl[0], d.ctrl[1] = U1, U2
        m.dof_frictionloss[dofs[0]] = p.delta * max(N[0], 0.0)
        m.dof_frictionloss[dofs[1]] = p.delta * max(N[1], 0.0)
        d.ctrl[2] = tau[0] + tau[1]
        mujoco.mj_step(m, d, sim.nstep)
        N = (float(d.sensordata[adr[0]]), float(d.sensordata[adr[1]]))
        tau = _friction_rows(d, dofs)
        out.append(np.concatenate([d.qpos, d.qvel, d.act]))
    return np.array(out)


def _kernel_ticks(sim: Simulation, n: int, U=None, path=None) -> np.ndarray:
    out = []
    for k in range(n):
        sim.advance(k, k + 1, None if U is None else U[k:k + 1], n_ticks=n + 1, path=path)
        out.append(np.concatenate([sim.d.qpos, sim.d.qvel, sim.d.act]))
    return np.array(out)


def test_closed_loop_ticks_equal_the_python_loop(p):
    """The closed loop (sensor, eq. 9, rolling resistance, its reaction) on the s-curve: the
    compiled ticks give the Python loop's states bit for bit."""
    path = s_curve()
    a, b = Simulation(p, path), Simulation(p, path)
    np.testing.assert_array_equal(_kernel_ticks(a, 600, path=path), _python_ticks(p, b, 600, path=path))


def test_open_loop_ticks_equal_the_python_loop(p):
    """Open-loop voltages over the driver limit (clipped), a turn: bit for bit."""
    q = p.replace(U_max=5.0)
    volts = lambda p, t: (6.0, -1.0 + t)  # noqa: E731
    a, b = Simulation(q, straight_line()), Simulation(q, straight_line())
    U = np.array([controller.limit(q, *volts(q, k * a.dt_tick)) for k in range(400)])
    np.testing.assert_array_equal(_kernel_ticks(a, 400, U), _python_ticks(q, b, 400, voltages=volts))


def test_efc_force_address_follows_the_arena(p):
    """efc_force moves in MuJoCo's arena as the contacts change: dropped from 5 mm, the robot's
    constraint rows come and go, and at every tick the kernel's pointer is the binding's array."""
    sim = Simulation(p, straight_line())
    sim.d.qpos[2] += 0.005
    mujoco.mj_forward(sim.m, sim.d)
    field, nefc = sim._views[7], set()
    for _ in range(300):
        sim.tick(p.U0, p.U0)
        if sim.d.nefc:
            assert int(field[0]) == sim.d.efc_force.ctypes.data
        nefc.add(int(sim.d.nefc))
    assert len(nefc) > 1 and 0 in nefc  # the rows did change (airborne: none)


def test_a_different_mjdata_layout_is_a_clear_error(p, monkeypatch):
    """If mjData's fields are not where mujoco.introspect says, the run stops with a UserError."""
    sim = Simulation(p, settle=False)
    monkeypatch.setitem(kernel._field_offset, "qvel", kernel._field_offset["qvel"] + 8)
    with pytest.raises(UserError, match="layout"):
        kernel.pointer_field(sim.d, "efc_force")


def test_condim6_torques_about_the_axle(p):
    """Rolling mode condim6: the compiled look-up is the contact torque's component along the
    chassis' y1 axis (to rounding: NumPy's dot sums in another order)."""
    r = run(p, straight_line(), voltages=lambda p, t: (2.6, -1.2), duration_s=0.2, initial_velocity=(0.5, 1.0),
            settings=MujocoSettings(rolling="condim6"))
    sim = Simulation(p, straight_line(), MujocoSettings(rolling="condim6"))
    for _ in range(20):
        sim.tick(2.6, -1.2)
    d = sim.d
    axle = d.xmat[sim._chassis].reshape(3, 3)[:, 1]
    c0, c1 = sim.ix.contact[:2]
    expected = (float(d.sensordata[c0][4:7] @ axle), float(d.sensordata[c1][4:7] @ axle))
    np.testing.assert_allclose(sim.rolling_torques(), expected, rtol=1e-12, atol=1e-15)
    assert np.any(r["Mroll1_Nm"] != 0)


def test_arrays_too_small_for_the_compiled_loop_are_refused(p):
    """The compiled loop does not check bounds: `advance` refuses a log or an input array that
    cannot hold the ticks asked for, before any step."""
    sim = Simulation(p, straight_line(), settle=False)
    rows = np.zeros((3, sim._nraw))
    with pytest.raises(ValueError, match="rows must be"):
        sim.advance(0, 10, np.zeros((10, 2)), rows, n_ticks=20, every=2)  # ticks 0, 2, .., 8: 5 rows
    with pytest.raises(ValueError, match="U must be"):
        sim.advance(0, 10, np.zeros((9, 2)), n_ticks=20)
    with pytest.raises(ValueError, match="readings must be"):
        sim.advance(0, 6, None, rows, np.zeros((3, 4)), n_ticks=20, every=2, path=straight_line())
    assert sim.steps == 0
    sim.advance(0, 6, np.zeros((6, 2)), rows, n_ticks=20, every=2)  # 3 rows: fits
    assert sim.nrow == 3 and sim.steps == 6 * sim.nstep
