"""`diffdrive bench` entry 4: ``diffdrive study [--quick]`` as a subprocess, its wall time and peak
memory (`diffdrive.bench` describes it)."""

from __future__ import annotations

import contextlib
import resource
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path as FsPath

from diffdrive.bench.common import TARGETS, entry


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
               "peak_rss_largest_process_mb": peak["max"] / 2**20,
               "command": " ".join(cmd[1:]).replace(str(out), "TMPDIR"),
               "last_stderr_line": err_lines[-1].strip() if err_lines else ""}
    target = TARGETS["study_quick_wall_s" if quick else "study_full_wall_s"]
    res = entry(f"study_{mode}_wall_s", wall if rc == 0 else None, "s", target, "lower", figures,
                   f"`diffdrive study{' --quick' if quick else ''} --out TMPDIR --jobs {jobs}` as a subprocess, one "
                   "run, wall time from start to exit; memory: RSS of the process and all its descendants summed, "
                   "sampled every 0.2 s (psutil), its peak")
    res["peak_rss_mb"] = mb
    res["memory_met"] = mb <= TARGETS["study_peak_rss_mb"]
    return res


