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
3. ``study_jobs2_vs_jobs1``: the study's sweep stage (quick sizes) with 2 processes against 1;
4. ``study_quick`` / ``study_full``: ``diffdrive study [--quick] --jobs 2`` as a subprocess, wall
   time and peak memory (``--quick`` bench mode skips the full study).
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import platform
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path as FsPath

import numpy as np

BATCH_SIZE = 256
TARGETS = {  # the issue's targets (ratio >= target, or time / memory <= target)
    "mujoco_runner_vs_bare": 0.6,
    "batched_vs_reference": 50.0,
    "study_jobs2_vs_jobs1": 1.7,
    "study_quick_wall_s": 90.0,
    "study_full_wall_s": 300.0,
    "study_peak_rss_mb": 2048.0,
}


def _entry(name, value, unit, target, better, figures, method) -> dict:
    met = None if value is None else (value >= target if better == "higher" else value <= target)
    return {"name": name, "value": value, "unit": unit, "target": target,
            "target_kind": ">=" if better == "higher" else "<=", "met": met, "figures": figures, "method": method}


# ---- 1. MuJoCo runner against a bare mj_step loop ------------------------------------------------
def bench_mujoco(repeats: int) -> dict:
    import mujoco

    from mujoco_model.run import Simulation, run_scenario
    from robot.params import Params
    from robot.scenarios import get

    p, sc = Params(), get("s-curve")
    sim = Simulation(p, sc.path, None, sc.start)  # the same build_model call as run_scenario's
    m, d = sim.m, sim.d
    d.ctrl[0] = d.ctrl[1] = p.U0
    state0 = (d.qpos.copy(), d.qvel.copy(), d.act.copy(), d.qacc_warmstart.copy(), d.time)

    def reset():
        d.qpos[:], d.qvel[:], d.act[:], d.qacc_warmstart[:] = state0[:4]
        d.time = state0[4]
        mujoco.mj_forward(m, d)

    def single(steps):
        for _ in range(steps):
            mujoco.mj_step(m, d)

    def batched(steps):
        for _ in range(steps // sim.nstep):
            mujoco.mj_step(m, d, sim.nstep)

    # runner and bare loops alternate, repeat by repeat, so that a slow spell of a shared machine
    # hits both sides of the ratio alike
    runs, bare_times = [], {"one_step_per_call": [], "nstep_per_call": []}
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = run_scenario(p, sc, log_rate_hz=500.0)
        runs.append((res.extra["mujoco"], time.perf_counter() - t0))
        steps = runs[0][0]["steps"]
        for name, fn in (("one_step_per_call", single), ("nstep_per_call", batched)):
            reset()
            t0 = time.perf_counter()
            fn(steps)
            bare_times[name].append(time.perf_counter() - t0)
    runner_sps = statistics.median(r[0]["steps_per_second"] for r in runs)
    runner_total = statistics.median(r[1] for r in runs)
    bare = {"one_step_per_call": steps / statistics.median(bare_times["one_step_per_call"]),
            "nstep_per_call": (steps // sim.nstep) * sim.nstep / statistics.median(bare_times["nstep_per_call"])}
    bare_sps = max(bare.values())  # the faster bare loop: the stricter comparison
    return _entry(
        "mujoco_runner_vs_bare", runner_sps / bare_sps, "ratio of steps/s", TARGETS["mujoco_runner_vs_bare"],
        "higher",
        {"runner_steps_per_s": runner_sps, "bare_steps_per_s": bare_sps,
         "bare_one_step_per_call_steps_per_s": bare["one_step_per_call"],
         "bare_nstep_per_call_steps_per_s": bare["nstep_per_call"], "steps_per_run": steps,
         "runner_run_wall_s_including_build_settle_and_columns": runner_total},
        f"run_scenario(Params(), s-curve, log_rate_hz=500): steps / wall of its stepping loop (after build and "
        f"settle; closed loop, force logging, every log row), median of {repeats} runs; bare: the same number of "
        f"mujoco.mj_step calls (1 step per call, and {sim.nstep} steps per call) on a model built by the same "
        f"build_model call, settled, ctrl = U0, median of {repeats}; runner and bare loops alternate repeat by "
        f"repeat; ratio against the faster bare loop")


# ---- 2. batched integrator against the reference -------------------------------------------------
def batch_params(n: int = BATCH_SIZE) -> list:
    """n parameter sets around the paper's: item 0 is the paper's, the others vary delta by up to
    +-5 % and U0 by up to +-1 %."""
    from robot.params import Params

    p = Params()
    out = [p]
    for i in range(1, n):
        out.append(p.replace(delta=p.delta * (1 + 0.05 * np.sin(1.7 * i)), U0=p.U0 * (1 + 0.01 * np.cos(2.3 * i))))
    return out


def _disagreement(batch, k, ref) -> dict:
    it = batch.item(k)
    late = it.t > 0.01  # the first 10 ms: the current's rise (0.2 ms) is below the log spacing
    out = {"t_stop_s": abs(float(batch.t_stop_s[k]) - float(ref.t[-1]))}
    for col in ("x_m", "y_m", "V_m_s", "N1_N", "N2_N", "Delta_m"):
        out[col] = float(np.max(np.abs(it[col][late] - np.interp(it.t[late], ref.t, ref[col]))))
    return out


def bench_batched(ref_repeats: int, batch_repeats: int, compare_items: tuple[int, ...]) -> dict:
    from analytic.batched import simulate_batch
    from analytic.reference import simulate
    from robot.scenarios import get

    sc = get("s-curve")
    ps = batch_params()
    ref_times, b_times, batch = [], [], None
    for r in range(max(ref_repeats, batch_repeats)):  # alternating, as in bench_mujoco
        if r < ref_repeats:
            t0 = time.perf_counter()
            simulate(ps[0], sc)
            ref_times.append(time.perf_counter() - t0)
        if r < batch_repeats:
            t0 = time.perf_counter()
            batch = simulate_batch(ps, sc)
            b_times.append(time.perf_counter() - t0)
    ref_med, b_med = statistics.median(ref_times), statistics.median(b_times)
    worst: dict[str, float] = {}
    for k in compare_items:
        for col, v in _disagreement(batch, k, simulate(ps[k], sc)).items():
            worst[col] = max(worst.get(col, 0.0), v)
    ref_rate, batch_rate = 1.0 / ref_med, len(ps) / b_med
    return _entry(
        "batched_vs_reference", batch_rate / ref_rate, "ratio of s-curve runs/s", TARGETS["batched_vs_reference"],
        "higher",
        {"reference_runs_per_s": ref_rate, "reference_wall_s": ref_med, "reference_walls_s": ref_times,
         "batched_runs_per_s": batch_rate, "batched_wall_s": b_med, "batched_walls_s": b_times,
         "batch_size": len(ps), "max_disagreement": worst, "compared_items": list(compare_items)},
        f"reference: simulate(Params(), s-curve) (Radau, rtol 1e-9), median wall of {ref_repeats}; batched: "
        f"simulate_batch of {len(ps)} parameter sets (delta +-5 %, U0 +-1 %, dt 1 ms, log every 5 steps), median "
        f"of {batch_repeats}; runs/s = runs / wall. Disagreement: largest |batched - reference| after t = 10 ms "
        f"over items {list(compare_items)} (each also run with the reference), reference interpolated to the "
        f"batched log times; t_stop_s: the x_stop crossing times; reference and batched runs alternate")


# ---- 3. the sweep stage with 2 processes against 1 -----------------------------------------------
def sweep_work(point: dict):
    """One sweep point, as `compare.study` runs it (module level: picklable for the workers)."""
    from compare import boundaries, delta_sweep

    if point["kind"] == "delta":
        return delta_sweep.point(point)
    return boundaries.evaluate(point)


def sweep_points(quick: bool = True) -> list[dict]:
    """The study's sweep stage: the delta sweep (both models) and the ramps, in the study's order."""
    from compare import boundaries, delta_sweep, metrics, runners
    from robot.params import Params

    try:
        from compare.study import MODELS as models  # the study's own list of models
    except ImportError:
        models = ("mujoco", "analytic", "analytic-consistent")
    p = Params()
    ref = runners.named({"scenario": "s-curve", "model": "analytic"})
    T_target = metrics.traversal_time(ref, ref["x_m"][-1])
    pts = [{"kind": "delta", "model": m, "delta": f * p.delta, "T_target": T_target}
           for f in delta_sweep.factors(quick) for m in models]
    return pts + boundaries.points(quick, p.r)


def _spin(n: int) -> float:
    t0 = time.perf_counter()
    s = 0
    for i in range(n):
        s += i
    return time.perf_counter() - t0


def _study_runs(_=None) -> float:
    """One MuJoCo and one reference-integrator s-curve run: the sweep's kind of work."""
    from compare import runners
    from robot.params import Params

    t0 = time.perf_counter()
    for model in ("mujoco", "analytic"):
        runners.run(model, Params(), runners.get("s-curve"))
    return time.perf_counter() - t0


def workload_ceiling(repeats: int = 3) -> dict:
    """The 2-process speed-up for the study's own kind of work (`_study_runs`): alone, then two
    copies at once, `repeats` times each, medians. Unlike the pure-Python loop of
    `parallel_ceiling`, this work uses the caches and execution units the way a sweep does, so two
    virtual CPUs that are hyperthreads of one core show their real combined throughput here."""
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=2) as pool:
        list(pool.map(_study_runs, [0, 0]))  # start both workers, compiled kernels loaded
        alone = [pool.submit(_study_runs).result() for _ in range(repeats)]
        both = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            list(pool.map(_study_runs, [0, 0]))
            both.append(time.perf_counter() - t0)
    return {"work_alone_s": alone, "two_at_once_wall_s": both,
            "ceiling_speedup": 2 * statistics.median(alone) / statistics.median(both)}


def parallel_ceiling(n: int = 10_000_000) -> dict:
    """What 2 processes can gain on this machine at all: a pure-Python loop alone, then two copies
    at once (virtual CPUs that share a physical core, or a throttled host, show here)."""
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=2) as pool:
        list(pool.map(_spin, [1000, 1000]))  # start both workers first
        alone = pool.submit(_spin, n).result()
        t0 = time.perf_counter()
        both = list(pool.map(_spin, [n, n]))
        wall = time.perf_counter() - t0
    return {"loop_alone_s": alone, "loop_two_at_once_s": both, "two_at_once_wall_s": wall,
            "ceiling_speedup": 2 * alone / wall}


def _label(pt: dict) -> str:
    if pt["kind"] == "delta":
        return f"delta-sweep {pt['model']} delta={pt['delta']:.5g}"
    return f"ramp {pt['family']} h={pt['params'].get('h')} f={pt['params'].get('f')} a={pt['params'].get('a', 0.15)} " \
           f"R={pt['radius']}"


def bench_jobs(quick_sizes: bool = True, repeats: int = 3) -> dict:
    from compare.costs import point_cost
    from compare.executor import run_points

    points = sweep_points(quick_sizes)
    work_ceiling = workload_ceiling()
    pairs, failed, per_point = [], {1: 0, 2: 0}, {}
    for _ in range(repeats):  # jobs = 1 and 2 back to back, repeat by repeat: the ratio of each pair
        walls = {}
        ceiling = parallel_ceiling()
        for jobs in (1, 2):
            with contextlib.redirect_stderr(io.StringIO()):  # the per-point progress lines
                t0 = time.perf_counter()
                outs = run_points(sweep_work, points, jobs=jobs, label="bench", cost=point_cost)
                walls[jobs] = time.perf_counter() - t0
            failed[jobs] += sum(not o.ok for o in outs)
            per_point[jobs] = [{"point": _label(o.point), "wall_s": o.wall_s,
                                "iterations": o.value.get("iterations") if o.ok and o.point["kind"] == "delta"
                                else None} for o in outs]
        pairs.append({"jobs1_wall_s": walls[1], "jobs2_wall_s": walls[2], "speedup": walls[1] / walls[2],
                      "machine_parallel_ceiling": ceiling})
    med = sorted(pairs, key=lambda q: q["speedup"])[len(pairs) // 2]  # the median pair
    point_walls = [q["wall_s"] for q in per_point[2]]
    return _entry(
        "study_jobs2_vs_jobs1", med["speedup"], "speed-up", TARGETS["study_jobs2_vs_jobs1"], "higher",
        {"jobs1_wall_s": med["jobs1_wall_s"], "jobs2_wall_s": med["jobs2_wall_s"], "points": len(points),
         "repeats": pairs, "failed_points": failed, "longest_point_s": max(point_walls),
         "sum_of_point_walls_s": sum(point_walls), "cpus": os.cpu_count(),
         "machine_parallel_ceiling": med["machine_parallel_ceiling"], "workload_parallel_ceiling": work_ceiling,
         "point_walls_jobs1": per_point[1], "point_walls_jobs2": per_point[2]},
        f"compare.executor.run_points on the study's sweep stage ({'quick' if quick_sizes else 'full'} sizes: "
        f"{len(points)} points, the delta sweep of the study's models and the ramps, longest first as the study "
        f"runs them), jobs = 1 then 2, {repeats} such pairs; the value is the median pair's speed-up (all pairs "
        "in `repeats`); machine_parallel_ceiling, measured before each pair: the same 2-process speed-up for a "
        "pure-Python loop (no I/O, no shared state); workload_parallel_ceiling: the 2-process speed-up of one "
        "MuJoCo and one reference s-curve run, alone and two copies at once (medians of 3): what this machine's "
        "two CPUs give the sweep's kind of work")


# ---- 4. the study as a subprocess ----------------------------------------------------------------
def _tree_rss(proc) -> tuple[int, int]:
    """(sum, max) of the RSS of a psutil process and all its descendants, bytes."""
    import psutil

    try:
        procs = [proc] + proc.children(recursive=True)
    except psutil.Error:
        return 0, 0
    rss = []
    for pr in procs:
        with contextlib.suppress(psutil.Error):
            rss.append(pr.memory_info().rss)
    return sum(rss), max(rss, default=0)


def _diffdrive_exe() -> list[str]:
    exe = FsPath(sys.executable).with_name("diffdrive")
    if exe.exists():
        return [str(exe)]
    found = shutil.which("diffdrive")
    return [found] if found else [sys.executable, "-m", "diffdrive.cli"]


def bench_study(quick: bool, jobs: int = 2) -> dict:
    try:
        import psutil
    except ImportError:  # peak of the largest single process only (getrusage of children)
        psutil = None
    with tempfile.TemporaryDirectory(prefix="diffdrive-bench-") as tmp:
        out = FsPath(tmp) / "study"
        cmd = _diffdrive_exe() + ["study"] + (["--quick"] if quick else []) + ["--out", str(out), "--jobs", str(jobs)]
        peak = {"sum": 0, "max": 0}
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        err_lines: list[str] = []
        reader = threading.Thread(target=lambda: err_lines.extend(proc.stderr), daemon=True)
        reader.start()
        if psutil is not None:
            ps = psutil.Process(proc.pid)
            while proc.poll() is None:
                s, m = _tree_rss(ps)
                peak["sum"], peak["max"] = max(peak["sum"], s), max(peak["max"], m)
                time.sleep(0.2)
        rc = proc.wait()
        wall = time.perf_counter() - t0
        reader.join(timeout=5)
        if psutil is None:
            peak["max"] = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024
            peak["sum"] = None
    mode = "quick" if quick else "full"
    mb = (peak["sum"] if peak["sum"] is not None else peak["max"]) / 2**20
    tree_mb = None if peak["sum"] is None else peak["sum"] / 2**20
    figures = {"wall_s": wall, "exit_code": rc, "peak_rss_tree_mb": tree_mb,
               "peak_rss_largest_process_mb": peak["max"] / 2**20, "command": " ".join(cmd[1:]),
               "last_stderr_line": err_lines[-1].strip() if err_lines else ""}
    target = TARGETS["study_quick_wall_s" if quick else "study_full_wall_s"]
    entry = _entry(f"study_{mode}_wall_s", wall if rc == 0 else None, "s", target, "lower", figures,
                   f"`diffdrive study{' --quick' if quick else ''} --out TMPDIR --jobs {jobs}` as a subprocess, one "
                   "run, wall time from start to exit; memory: RSS of the process and all its descendants summed, "
                   "sampled every 0.2 s (psutil), its peak")
    entry["peak_rss_mb"] = mb
    entry["memory_met"] = mb <= TARGETS["study_peak_rss_mb"]
    return entry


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
        if e["name"] == "mujoco_runner_vs_bare":
            src = f"runner {_fmt(f['runner_steps_per_s'])} steps/s vs bare {_fmt(f['bare_steps_per_s'])} steps/s"
        elif e["name"] == "batched_vs_reference":
            src = (f"batched {_fmt(f['batched_runs_per_s'])} runs/s ({f['batch_size']} in "
                   f"{_fmt(f['batched_wall_s'])} s) vs reference {_fmt(f['reference_runs_per_s'])} runs/s "
                   f"({_fmt(f['reference_wall_s'])} s); "
                   f"max |dx| {_fmt(f['max_disagreement'].get('x_m'))} m, |dN| "
                   f"{_fmt(max(f['max_disagreement'].get('N1_N', 0), f['max_disagreement'].get('N2_N', 0)))} N")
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
    the method of each number, optionally write everything as JSON to `json_path`; returns it."""
    started = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    t0 = time.perf_counter()
    entries = []

    def step(label, fn):
        print(f"bench: {label} ...", file=sys.stderr, flush=True)
        entries.append(fn())

    step("MuJoCo runner vs bare mj_step", lambda: bench_mujoco(5 if quick else 9))
    step("batched vs reference integrator",
         lambda: bench_batched(3 if quick else 5, 2 if quick else 3, (0,) if quick else (0, 1, 2)))
    step("sweep stage, 2 jobs vs 1", lambda: bench_jobs(True))
    step("diffdrive study --quick", lambda: bench_study(True))
    if not quick:
        step("diffdrive study (full)", lambda: bench_study(False))
    result = {"started_utc": started, "mode": "quick" if quick else "full", "machine": _machine(),
              "bench_wall_s": time.perf_counter() - t0, "targets": TARGETS, "entries": entries}
    print(format_table(entries))
    print()
    for e in entries:
        print(f"{e['name']}: {e['method']}")
    if json_path:
        FsPath(json_path).write_text(json.dumps(result, indent=2))
        print(f"\nwritten to {json_path}", file=sys.stderr)
    return result
