"""Running many independent points (sweeps) in parallel, with progress and failures kept.

`run_points(fn, points, jobs)` calls the module-level function `fn(point)` for every point (a
picklable dict) and returns one `Outcome` per point, in input order. A point that raises is
reported on stderr and recorded with its error; the other points still finish. With `cost` (an
estimate of each point's run time, any unit), the workers take the points longest first, so that
no long point starts last while the other workers idle (the results do not change).

Executors (``executor=``):

* ``"local"`` (default): `jobs` local processes (``jobs=1``: in this process, no pool);
* ``"dask"``: the workers of a running Dask distributed cluster at ``scheduler`` (e.g.
  ``tcp://10.0.0.5:8786``, started with ``dask scheduler`` and ``dask worker ADDRESS``; see
  ``docs/performance.md``). Every worker needs this project installed (same versions: the
  results are then identical to a local run's). `jobs` does not apply: the cluster's workers
  and threads set the parallelism.
"""

from __future__ import annotations

import sys
import time
import traceback
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Any

from robot.errors import UserError

EXECUTORS = ("local", "dask")
# s: how long to wait for the scheduler to answer and for its first worker to show up
DASK_CONNECT_TIMEOUT_S = 5.0


@dataclass
class Outcome:
    point: dict
    value: Any = None
    error: str | None = None
    wall_s: float = 0.0

    @property
    def ok(self) -> bool:
        return self.error is None


def _timed(fn, point):
    t0 = time.perf_counter()
    try:
        return fn(point), None, time.perf_counter() - t0
    except UserError as exc:
        return None, str(exc), time.perf_counter() - t0
    except Exception as exc:  # recorded, not raised: one bad point must not sink the sweep
        tb = traceback.extract_tb(exc.__traceback__)[-1]
        return None, f"{type(exc).__name__}: {exc} (at {tb.filename}:{tb.lineno})", time.perf_counter() - t0


def _default_describe(pt: dict) -> str:
    return ", ".join(f"{k}={v}" for k, v in pt.items())


def run_points(fn: Callable[[dict], Any], points: list[dict], jobs: int = 1, label: str = "sweep",
               describe: Callable[[dict], str] = _default_describe, executor: str = "local",
               scheduler: str | None = None, cost: Callable[[dict], float] | None = None,
               on_done: Callable[[Outcome], None] | None = None) -> list[Outcome]:
    """Run `fn` on every point; one `Outcome` per point, in input order (see the module doc).
    `on_done(outcome)` is called in this process the moment each point's outcome arrives (to store
    it: nothing finished is lost if the run is killed later)."""
    if executor not in EXECUTORS:
        raise UserError(f"--executor {executor}: must be one of {', '.join(EXECUTORS)}")
    if jobs < 1:
        raise UserError(f"--jobs {jobs}: must be >= 1")
    if executor == "local" and scheduler is not None:
        raise UserError("--scheduler is only used with --executor dask")
    outcomes = [Outcome(pt) for pt in points]
    n = len(points)

    def report(i, k):
        o = outcomes[i]
        if on_done is not None:
            on_done(o)
        state = "ok" if o.ok else f"FAILED: {o.error}"
        print(f"  [{label} {k}/{n}] {describe(o.point)}: {state} ({o.wall_s:.1f} s)", file=sys.stderr, flush=True)

    # the order the workers take the points in: longest first (a stable sort: ties keep input order)
    order = list(range(n)) if cost is None else sorted(range(n), key=lambda i: -cost(points[i]))
    if executor == "dask":
        _run_dask(fn, points, order, outcomes, report, scheduler)
        return outcomes
    if jobs == 1 or n <= 1:
        for k, (i, pt) in enumerate(enumerate(points), 1):
            outcomes[i].value, outcomes[i].error, outcomes[i].wall_s = _timed(fn, pt)
            report(i, k)
        return outcomes
    with ProcessPoolExecutor(max_workers=min(jobs, n)) as pool:
        futures = {pool.submit(_timed, fn, points[i]): i for i in order}
        for k, fut in enumerate(as_completed(futures), 1):
            i = futures[fut]
            try:
                outcomes[i].value, outcomes[i].error, outcomes[i].wall_s = fut.result()
            except Exception as exc:  # the worker process itself died
                outcomes[i].error = f"worker failed: {type(exc).__name__}: {exc}"
            report(i, k)
    return outcomes


def dask_client(scheduler: str | None, timeout_s: float = DASK_CONNECT_TIMEOUT_S):
    """A `distributed.Client` on `scheduler` with at least one worker, or a UserError within
    about `timeout_s` (dask not installed, no address, scheduler unreachable, no worker)."""
    try:
        from distributed import Client
    except ImportError:
        raise UserError("--executor dask needs Dask distributed: pip install 'dask[distributed]' "
                        "(on this machine and on every worker)") from None
    if not scheduler:
        raise UserError("--executor dask needs --scheduler ADDRESS (e.g. tcp://127.0.0.1:8786)")
    try:
        client = Client(scheduler, timeout=timeout_s, set_as_default=False)
    except Exception as exc:  # OSError, TimeoutError, ValueError (bad address) ...
        raise UserError(f"dask scheduler {scheduler}: cannot connect within {timeout_s:g} s "
                        f"({type(exc).__name__}: {exc})") from None
    try:
        client.wait_for_workers(1, timeout=timeout_s)
    except Exception:
        client.close()
        raise UserError(f"dask scheduler {scheduler}: no worker connected within {timeout_s:g} s "
                        "(start one with: dask worker " + scheduler + ")") from None
    return client


def _run_dask(fn, points, order, outcomes, report, scheduler) -> None:
    client = dask_client(scheduler)
    try:
        from distributed import as_completed as dask_completed

        # pure=False: equal points are still separate tasks (each its own Outcome); the scheduler
        # runs higher priorities first, so the order becomes a priority
        n = len(points)
        futures = [client.submit(_timed, fn, points[i], pure=False, priority=n - rank) for rank, i in enumerate(order)]
        index = {f.key: i for f, i in zip(futures, order, strict=True)}
        for k, fut in enumerate(dask_completed(futures, loop=client.loop), 1):
            i = index[fut.key]
            try:
                outcomes[i].value, outcomes[i].error, outcomes[i].wall_s = fut.result()
            except Exception as exc:  # the task could not run (worker died, unpicklable result ...)
                outcomes[i].error = f"worker failed: {type(exc).__name__}: {exc}"
            report(i, k)
    finally:
        client.close()
