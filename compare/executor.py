"""Running many independent points (sweeps) in parallel processes, with progress and failures kept.

`run_points(fn, points, jobs)` calls the module-level function `fn(point)` for every point (a
picklable dict) and returns one `Outcome` per point, in input order. A point that raises is
reported on stderr and recorded with its error; the other points still finish.
"""

from __future__ import annotations

import sys
import time
import traceback
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Any

from diffdrive.errors import UserError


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


def run_points(fn: Callable[[dict], Any], points: list[dict], jobs: int = 1, label: str = "sweep",
               describe: Callable[[dict], str] = lambda pt: ", ".join(f"{k}={v}" for k, v in pt.items())
               ) -> list[Outcome]:
    if jobs < 1:
        raise UserError(f"--jobs {jobs}: must be >= 1")
    outcomes = [Outcome(pt) for pt in points]
    n = len(points)

    def report(i, k):
        o = outcomes[i]
        state = "ok" if o.ok else f"FAILED: {o.error}"
        print(f"  [{label} {k}/{n}] {describe(o.point)}: {state} ({o.wall_s:.1f} s)", file=sys.stderr, flush=True)

    if jobs == 1 or n <= 1:
        for k, (i, pt) in enumerate(enumerate(points), 1):
            outcomes[i].value, outcomes[i].error, outcomes[i].wall_s = _timed(fn, pt)
            report(i, k)
        return outcomes
    with ProcessPoolExecutor(max_workers=min(jobs, n)) as pool:
        futures = {pool.submit(_timed, fn, pt): i for i, pt in enumerate(points)}
        for k, fut in enumerate(as_completed(futures), 1):
            i = futures[fut]
            try:
                outcomes[i].value, outcomes[i].error, outcomes[i].wall_s = fut.result()
            except Exception as exc:  # the worker process itself died
                outcomes[i].error = f"worker failed: {type(exc).__name__}: {exc}"
            report(i, k)
    return outcomes
