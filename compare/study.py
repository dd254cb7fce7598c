"""`diffdrive study`: run every scenario with every available model and write the study folder."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from diffdrive.errors import UserError
from diffdrive.params import Params
from diffdrive.results import atomic_dir, versions

STUDY_SCENARIOS = ("straight", "s-curve")


def _available_models() -> list[str]:
    models = ["analytic"]
    try:
        import mujoco_model.run  # noqa: F401
    except ImportError:
        return models
    return models + ["mujoco"]


def run_study(out_dir: Path, quick: bool = False, jobs: int = 1, command: str = "diffdrive study",
              params: Params | None = None) -> dict:
    """Run the study on `params` (paper defaults) into `out_dir`; returns the summary dict."""
    from diffdrive.cli import run_model

    p = params or Params()
    if jobs < 1:
        raise UserError(f"--jobs {jobs}: must be >= 1")
    runs, failures = [], []
    models = _available_models()
    total = len(STUDY_SCENARIOS) * len(models)
    with atomic_dir(out_dir) as tmp:
        done = 0
        for scenario in STUDY_SCENARIOS:
            for model in models:
                t0 = time.perf_counter()
                try:
                    result = run_model(p, scenario, model)
                except UserError as exc:
                    failures.append({"scenario": scenario, "model": model, "error": str(exc)})
                    status = f"FAILED: {exc}"
                else:
                    result.write(tmp / scenario / model)
                    runs.append({"scenario": scenario, "model": model, "folder": f"{scenario}/{model}",
                                 "final": result.final()})
                    status = "ok"
                done += 1
                print(f"[{done}/{total}] {scenario} / {model}: {status} ({time.perf_counter() - t0:.1f} s)",
                      file=sys.stderr, flush=True)
        summary = {"runs": runs, "failures": failures, "params": p.to_dict(), "versions": versions(),
                   "command": command, "quick": quick}
        (tmp / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    print(f"study written to {out_dir} ({len(runs)} runs, {len(failures)} failed)")
    if failures:
        raise UserError(f"{len(failures)} study run(s) failed; see {out_dir}/summary.json")
    return summary
