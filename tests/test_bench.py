"""The fast paths behind `diffdrive bench` give the results of the code they replace, and the
bench's table is built from its entries (no timing is asserted anywhere: benchmarks are not tests)."""

import math

import numpy as np
import pytest

from analytic import dynamics
from analytic.batched import ParamBatch
from diffdrive import bench, bench_models
from diffdrive.bench_common import entry
from robot import controller, sensor
from robot.params import Params
from robot.path import Path, s_curve

ROUNDING_TOL = 1e-12  # relative: the same equations, evaluated in another order


def _poses(n, seed=0):
    rng = np.random.default_rng(seed)
    return (rng.uniform(-1, 20, n), rng.uniform(-1, 6, n), rng.uniform(-4, 4, n), rng.choice([-1.0, 0.0, 1.0], n))


PATHS = [s_curve(), s_curve().mirrored(), Path.from_pieces((0.0, 0.0, 0.0), [("arc", 2.0, 1.5)]),
         Path.from_points(s_curve().sample(0.5))]


@pytest.mark.parametrize("path", PATHS, ids=["s", "mirrored", "arc", "polyline"])
def test_scalar_sensor_equals_vectorised(paper, path):
    x, y, psi, last = _poses(3000)
    vec = sensor.read_vectorised(paper, path, x, y, psi, last)
    assert np.isnan(vec.Delta_raw).any() and (vec.lost.sum() > 100)  # misses and saturations are covered
    for i in range(len(x)):
        r = sensor.read(paper, path, x[i], y[i], psi[i], last[i])  # the scalar path
        for f in ("Delta", "Delta_raw", "sensor_x", "sensor_y"):
            a, b = float(getattr(r, f)), float(getattr(vec, f)[i])
            assert (math.isnan(a) and math.isnan(b)) or a == pytest.approx(b, rel=ROUNDING_TOL, abs=ROUNDING_TOL), f
        assert bool(r.lost) == bool(vec.lost[i])
        Delta, raw, _, _ = sensor.read_scalar(paper, path, x[i], y[i], psi[i], last[i])
        assert sensor.lost_scalar(Delta, raw) == bool(vec.lost[i])


def test_scalar_bar_offset_equals_vectorised():
    path = s_curve()
    x, y, psi, _ = _poses(2000, seed=1)
    d = np.stack([-np.sin(psi), np.cos(psi)], -1)
    vec = path.bar_offsets(np.stack([x, y], -1), d)
    sc = np.array([path.bar_offset_scalar(x[i], y[i], d[i, 0], d[i, 1]) for i in range(len(x))])
    np.testing.assert_allclose(sc, vec, rtol=ROUNDING_TOL, atol=ROUNDING_TOL, equal_nan=True)
    assert path.bar_offsets(np.array([x[0], y[0]]), d[0]).shape == ()


@pytest.mark.parametrize("gyro", ["as_printed", "consistent"])
def test_elimination_equals_lu_solve(paper, gyro):
    """`dynamics.solve` (elimination, scalars and batches) against the system solved by LU."""
    rng = np.random.default_rng(2)
    B = 500
    p = ParamBatch([paper.replace(gyroscopic=gyro, delta=paper.delta * rng.uniform(0, 3), U0=rng.uniform(2, 8))
                    for _ in range(B)])
    state = [rng.uniform(-2, 3, B), rng.uniform(-2, 2, B), rng.uniform(-5, 5, B), rng.uniform(-5, 5, B)]
    for modes in ([rng.choice([-1.0, 0.0, 1.0], B), rng.choice([-1.0, 0.0, 1.0], B)],  # every combination
                  [np.ones(B), -np.ones(B)]):  # the both-rolling fast path
        a, b = dynamics.solve_lu(p, *state, *modes), dynamics.solve(p, *state, *modes)
        for f in ("Vdot", "Omegadot", "Mfr1", "Mfr2", "N1", "N2"):
            x, y = getattr(a, f), getattr(b, f)
            assert np.max(np.abs(x - y) / (1 + np.abs(x))) < ROUNDING_TOL, f


@pytest.mark.parametrize("U_max", [math.inf, 5.0])
def test_scalar_controller_equals_shared(paper, U_max):
    p = paper.replace(U_max=U_max)
    Deltas = np.linspace(-0.15, 0.15, 61)
    U1, U2 = controller.voltages(p, Deltas)  # the array path
    for k, Delta in enumerate(Deltas):
        assert controller.voltages(p, float(Delta)) == (float(U1[k]), float(U2[k]))  # the float path


def test_table_lists_every_entry():
    entries = [entry("mujoco_runner_vs_bare", 0.7, "ratio of steps/s", 0.6, "higher",
                     {"runner_steps_per_s": 30000.0, "bare_steps_per_s": 43000.0}, "m"),
               entry("study_jobs2_vs_jobs1", 1.5, "speed-up", 1.7, "higher",
                     {"points": 15, "jobs1_wall_s": 90.0, "jobs2_wall_s": 60.0,
                      "machine_parallel_ceiling": {"ceiling_speedup": 1.9}}, "m")]
    table = bench.format_table(entries)
    assert "mujoco_runner_vs_bare" in table and "yes" in table and "NO" in table
    assert [e["met"] for e in entries] == [True, False]
    assert len(bench_models.batch_params(8)) == 8 and bench_models.batch_params(8)[0] == Params()


def test_param_batch_keeps_shared_fields_scalar(paper):
    """Fields all sets share stay floats, varied ones are (B,) arrays, and the equations give the
    same numbers either way (the per-item Params are the reference)."""
    items = [paper.replace(delta=paper.delta * (1 + 0.1 * k)) for k in range(4)]
    p = ParamBatch(items)
    assert isinstance(p.m1, float) and isinstance(p.M, float) and p.delta.shape == (4,)
    V, Om, i1, i2 = np.full(4, 0.8), np.full(4, 0.3), np.full(4, 0.2), np.full(4, 0.1)
    batch = dynamics.solve(p, V, Om, i1, i2, np.ones(4), np.ones(4))
    for k, it in enumerate(items):
        one = dynamics.solve(it, 0.8, 0.3, 0.2, 0.1, 1.0, 1.0)
        for f in ("Vdot", "Omegadot", "Mfr1", "Mfr2", "N1", "N2"):
            assert getattr(batch, f)[k] == pytest.approx(float(getattr(one, f)), rel=ROUNDING_TOL, abs=ROUNDING_TOL)


def test_equally_near_crossings_on_both_sides_take_the_first_piece():
    """A U-turn: the bar through the middle of the two straights crosses both 1 m away, one ahead
    and one behind. Both the vectorised and the compiled code take the first piece in order (the
    outbound straight: behind for a bar pointing to +y, ahead for one pointing to -y), also in a
    batch where only some queries tie."""
    path = Path.from_pieces((0.0, 0.0, 0.0), [("straight", 4.0), ("arc", 1.0, math.pi), ("straight", 4.0)])
    for d, first in ((1.0, -1.0), (-1.0, 1.0)):
        assert path.bar_offset_scalar(2.0, 1.0, 0.0, d) == pytest.approx(first, abs=1e-12)
        vec = path.bar_offsets(np.array([[2.0, 1.0], [2.0, 0.5], [2.0, 1.0]]), np.array([[0.0, d]] * 3))
        np.testing.assert_allclose(vec, [first, -0.5 * d, first], atol=1e-12)


def test_stages_report_progress(monkeypatch, capsys):
    """`run_bench`'s stages say what runs and when each is done (on any stream), and hand their
    repeat counts to a progress line (shown on a terminal only)."""
    seen = []

    def fake(progress):
        progress(1, 2)
        progress(2, 2)
        seen.append((progress.done, progress.total))
        return entry("mujoco_runner_vs_bare", 0.7, "ratio of steps/s", 0.6, "higher",
                     {"runner_steps_per_s": 1.0, "bare_steps_per_s": 1.0}, "m")

    out = bench._stage(1, 3, "fake stage", fake)
    err = capsys.readouterr().err
    assert out["met"] and seen == [(2, 2)]
    assert "bench [1/3] fake stage ..." in err and "bench [1/3] fake stage: done in" in err


def test_table_shows_the_engine_and_map_rows():
    """The issue-15 rows print with their figures and targets (values here are made up)."""
    from diffdrive.bench import format_table
    from diffdrive.bench_common import TARGETS, entry

    rows = [entry("drake_runner_vs_bare", 0.4, "ratio of steps/s", TARGETS["drake_runner_vs_bare"], "higher",
                  {"runner_steps_per_s": 4000.0, "bare_steps_per_s": 10000.0}, "m"),
            entry("map_jobs2_vs_jobs1", 1.8, "ratio of points/min", TARGETS["study_jobs2_vs_jobs1"], "higher",
                  {"points": 6, "points_per_min_jobs1": 100.0, "points_per_min_jobs2": 180.0,
                   "points_per_min_dask2": 150.0, "workload_parallel_ceiling": {"ceiling_speedup": 1.8}}, "m")]
    table = format_table(rows)
    assert "drake_runner_vs_bare" in table and ">= 0.8" in table and "NO" in table
    assert "180 /min (2 jobs)" in table and "2-worker LocalCluster" in table and "yes" in table
