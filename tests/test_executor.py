"""compare.executor: the same outcomes from local processes and from a Dask cluster."""

import time

import distributed
import numpy as np
import pytest

from compare import runners
from compare.executor import run_points
from robot.errors import UserError


def _maybe_fail(point):
    if point["x"] == 2:
        raise RuntimeError("boom")
    return point["x"] * 10


def _straight(point):
    """A real, cheap point: the reference integrator on `straight`, reduced to a few numbers."""
    res = runners.named({"scenario": "straight", "model": "analytic", "params": point["params"]})
    return {"t_end": float(res.t[-1]), "x_end": float(res["x_m"][-1]), "V": res["V_m_s"]}


def _started_at(point):
    t = time.monotonic()  # one clock for all processes of the machine
    time.sleep(0.3)
    return t


def test_cost_orders_the_work_longest_first_and_keeps_input_order():
    """With `cost`, two workers start the two costliest points first; outcomes stay in input
    order. Without it, they start in input order."""
    points = [{"x": i, "cost": c} for i, c in enumerate([1.0, 3.0, 2.0, 4.0])]
    out = run_points(_started_at, points, jobs=2, label="t", cost=lambda pt: pt["cost"])
    assert [o.point for o in out] == points
    start = {o.point["cost"]: o.value for o in out}
    assert max(start[4.0], start[3.0]) < min(start[2.0], start[1.0])
    plain = run_points(_started_at, points, jobs=2, label="t")
    start = [o.value for o in plain]
    assert max(start[0], start[1]) < min(start[2], start[3])


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as c:
        yield c.scheduler_address


def test_dask_matches_local_and_records_failures(cluster):
    points = [{"x": i} for i in range(4)]
    local = run_points(_maybe_fail, points, jobs=1, label="t")
    remote = run_points(_maybe_fail, points, label="t", executor="dask", scheduler=cluster)
    assert [o.value for o in remote] == [o.value for o in local] == [0, 10, None, 30]
    assert remote[2].error.startswith("RuntimeError: boom") and remote[2].error == local[2].error
    assert [o.point for o in remote] == points  # input order


def test_dask_real_point_identical(cluster):
    points = [{"params": {}}, {"params": {"U0": 5.0}}]
    local = run_points(_straight, points, jobs=1)
    remote = run_points(_straight, points, executor="dask", scheduler=cluster)
    for a, b in zip(local, remote, strict=True):
        assert a.ok and b.ok
        assert a.value["t_end"] == b.value["t_end"] and a.value["x_end"] == b.value["x_end"]
        np.testing.assert_array_equal(a.value["V"], b.value["V"])


def test_unreachable_scheduler_is_a_quick_user_error():
    t0 = time.perf_counter()
    with pytest.raises(UserError, match="cannot connect"):
        run_points(_maybe_fail, [{"x": 1}], executor="dask", scheduler="tcp://127.0.0.1:9")
    assert time.perf_counter() - t0 < 30  # a timeout of a few seconds, never a hang


def test_bad_executor_arguments():
    with pytest.raises(UserError, match="must be one of"):
        run_points(_maybe_fail, [{"x": 1}], executor="spark")
    with pytest.raises(UserError, match="needs --scheduler"):
        run_points(_maybe_fail, [{"x": 1}], executor="dask")


def test_dask_takes_the_costliest_points_first(cluster):
    points = [{"x": i, "cost": c} for i, c in enumerate([1.0, 3.0, 2.0, 4.0])]
    out = run_points(_started_at, points, label="t", executor="dask", scheduler=cluster, cost=lambda pt: pt["cost"])
    assert [o.point for o in out] == points
    start = {o.point["cost"]: o.value for o in out}
    assert max(start[4.0], start[3.0]) < min(start[2.0], start[1.0])
