"""`diffdrive bench`: speed ratios measured side by side in one run, with the figures behind them.

Every ratio compares two things timed in the same process, on the same machine, one after the
other (never against a number from elsewhere), and each entry keeps its absolute figures and how
they were measured (repeats, median). Benchmarks are not tests: nothing here asserts a time.

Entries (``run_bench``):

1. ``mujoco_runner_vs_bare``: `mujoco_model.run.run_scenario` on the s-curve (closed loop, log
   rate 500 Hz, force logging) against a bare ``mujoco.mj_step`` loop on the same compiled model,
   in MuJoCo steps per second;
2. ``batched_vs_reference``: `analytic.batched.simulate_batch` (256 parameter sets, delta and U0
   varied slightly) against `analytic.reference.simulate`, in s-curve runs per second, with their
   largest disagreement on the shared items;
3. ``drake_runner_vs_bare``: `drake_model.run.run_scenario` against Drake's own bare stepping of the
   same plant (`bench_scale`);
4. ``study_jobs2_vs_jobs1``: the study's sweep stage (quick sizes) with 2 processes against 1;
5. ``map_jobs2_vs_jobs1``: the validity map's points per minute at 1 and 2 jobs and on a 2-worker
   Dask LocalCluster, with the 2-process ceiling (`bench_scale`);
6. ``study_quick`` / ``study_full``: ``diffdrive study [--quick] --jobs 2`` as a subprocess, wall
   time and peak memory (``--quick`` bench mode skips the full study).
"""


from __future__ import annotations

import json
import os
import platform
import sys
import time
from pathlib import Path as FsPath

import numpy as np

from diffdrive.bench_common import TARGETS
from diffdrive.progress import Progress


# ---- the command -------------------------------------------------------------------------------
def _machine() -> dict:
    import mujoco

    return {"cpus": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version(),
            "numpy": np.__version__, "mujoco": mujoco.__version__, "processor": platform.processor()}


def _fmt(v, unit="") -> str:
    if v is None:
        return "n/a"
    if isinstance(v, float):
        return f"{v:.3g}{unit}" if abs(v) < 1000 else f"{v:,.0f}{unit}"
    return f"{v}{unit}"


def format_table(entries: list[dict]) -> str:
    rows = [("benchmark", "value", "target", "met", "from")]
    for e in entries:
        f = e["figures"]
        if e["name"] in ("mujoco_runner_vs_bare", "drake_runner_vs_bare"):
            src = f"runner {_fmt(f['runner_steps_per_s'])} steps/s vs bare {_fmt(f['bare_steps_per_s'])} steps/s"
        elif e["name"] == "batched_vs_reference":
            src = (f"batched {_fmt(f['batched_runs_per_s'])} runs/s ({f['batch_size']} in "
                   f"{_fmt(f['batched_wall_s'])} s) vs reference {_fmt(f['reference_runs_per_s'])} runs/s "
                   f"({_fmt(f['reference_wall_s'])} s); "
                   f"max |dx| {_fmt(f['max_disagreement'].get('x_m'))} m, |dN| "
                   f"{_fmt(max(f['max_disagreement'].get('N1_N', 0), f['max_disagreement'].get('N2_N', 0)))} N")
        elif e["name"] == "map_jobs2_vs_jobs1":
            src = (f"{f['points']} map points: {_fmt(f['points_per_min_jobs1'])} /min (1 job), "
                   f"{_fmt(f['points_per_min_jobs2'])} /min (2 jobs), {_fmt(f['points_per_min_dask2'])} /min "
                   f"(2-worker LocalCluster); 2-process ceiling here: "
                   f"{_fmt(f['workload_parallel_ceiling']['ceiling_speedup'])}x")
        elif e["name"] == "study_jobs2_vs_jobs1":
            src = (f"{f['points']} sweep points: {_fmt(f['jobs1_wall_s'])} s (1 job) vs "
                   f"{_fmt(f['jobs2_wall_s'])} s (2 jobs); 2-process ceiling here: "
                   f"{_fmt(f.get('workload_parallel_ceiling', {}).get('ceiling_speedup'))}x for model runs, "
                   f"{_fmt(f.get('machine_parallel_ceiling', {}).get('ceiling_speedup'))}x for a pure-Python loop")
        else:
            src = (f"exit {f['exit_code']}, peak RSS {_fmt(e['peak_rss_mb'])} MB (target <= "
                   f"{TARGETS['study_peak_rss_mb']:.0f} MB: {'met' if e['memory_met'] else 'NOT met'})")
        value = _fmt(e["value"], "x" if e["unit"] != "s" else " s")
        met = "n/a" if e["met"] is None else ("yes" if e["met"] else "NO")
        rows.append((e["name"], value, f"{e['target_kind']} {e['target']:g}", met, src))
    widths = [max(len(r[i]) for r in rows) for i in range(4)]
    lines = ["  ".join(r[i].ljust(widths[i]) for i in range(4)) + "  " + r[4] for r in rows]
    lines.insert(1, "-" * (sum(widths) + 8 + max(len(r[4]) for r in rows)))
    return "\n".join(lines)


def run_bench(json_path: str | None = None, quick: bool = False) -> dict:
    """Run the benchmarks (``quick``: fewer repeats, no full study), print the table (stdout) and
    the method of each number, optionally write everything as JSON to `json_path`; returns it.
    Progress: a line per stage on stderr, and on a terminal each stage's repeats as they finish."""
    from diffdrive.bench_models import bench_batched, bench_mujoco
    from diffdrive.bench_parallel import bench_jobs
    from diffdrive.bench_scale import bench_drake, bench_map
    from diffdrive.bench_study import bench_study

    started = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    t0 = time.perf_counter()
    stages = [("MuJoCo runner vs bare mj_step", lambda pr: bench_mujoco(5 if quick else 9, pr)),
              ("batched vs reference integrator",
               lambda pr: bench_batched(3 if quick else 5, 2 if quick else 3, (0,) if quick else (0, 1, 2), pr)),
              ("Drake runner vs bare stepping", lambda pr: bench_drake(3 if quick else 5, pr)),
              ("sweep stage, 2 jobs vs 1", lambda pr: bench_jobs(True, progress=pr)),
              ("map throughput: jobs 1, jobs 2, LocalCluster", lambda pr: bench_map(pr)),
              ("diffdrive study --quick", lambda pr: bench_study(True))]
    if not quick:
        stages.append(("diffdrive study (full)", lambda pr: bench_study(False)))
    entries = [_stage(i, len(stages), label, fn) for i, (label, fn) in enumerate(stages, 1)]
    result = {"started_utc": started, "mode": "quick" if quick else "full", "machine": _machine(),
              "bench_wall_s": time.perf_counter() - t0, "targets": TARGETS, "entries": entries}
    print(format_table(entries))
    print()
    for e in entries:
        print(f"{e['name']}: {e['method']}")
    if json_path:
        path = FsPath(json_path)
        tmp = path.with_name(f".{path.name}.partial-{os.getpid()}")
        tmp.write_text(json.dumps(result, indent=2))
        os.replace(tmp, path)
        print(f"\nwritten to {json_path}", file=sys.stderr)
    return result


def _stage(i: int, n: int, label: str, fn) -> dict:
    name = f"bench [{i}/{n}] {label}"
    print(f"{name} ...", file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    with Progress(name, unit="repeats") as progress:
        out = fn(progress)
    print(f"{name}: done in {time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)
    return out
