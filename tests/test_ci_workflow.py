"""The example CI workflow (docs/examples/validation.yml) works: its `run:` commands, exactly as
written, pass in a workspace laid out as the workflow expects (the robot file, a committed baseline
study, this checkout's venv), and write the artifacts it uploads."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
WORKFLOW = ROOT / "docs" / "examples" / "validation.yml"
DOC = ROOT / "docs" / "ci.md"
REPORTERS = ("mikepenz/action-junit-report@", "dorny/test-reporter@")  # actions that show JUnit as test results
# the robot CI runs the quick study on: the Pioneer 3-DX takes a fifth of the TurtleBot's time (its
# motors are less stiff for the reduced model's implicit integrator, and it is faster on its S-curve)
ROBOT = ROOT / "examples" / "robots" / "pioneer3dx.toml"
STEP_TIMEOUT_S = 1200  # s: one quick study on a loaded 2-core machine takes a few minutes


def _job():
    return next(iter(yaml.safe_load(WORKFLOW.read_text())["jobs"].values()))


def _steps():
    return [s for s in _job()["steps"] if "run" in s]


def test_the_workflow_is_complete():
    """Installs from the constraints, caches the venv and numba's cache, runs the quick study on the
    robot, checks it against a committed baseline, uploads report, recordings and JUnit."""
    job = _job()
    runs = " && ".join(s["run"] for s in _steps())
    assert "-c constraints.txt" in runs and "study --quick --params" in runs and "check runs/ci --baseline" in runs
    cache = next(s for s in job["steps"] if s.get("uses", "").startswith("actions/cache"))
    assert {".venv", job["env"]["NUMBA_CACHE_DIR"]} <= set(cache["with"]["path"].split())
    upload = next(s for s in job["steps"] if s.get("uses", "").startswith("actions/upload-artifact"))
    assert {"runs/ci/report.html", "runs/ci/recordings/", "runs/ci-junit.xml"} <= set(upload["with"]["path"].split())


def _junit_path() -> str:
    gate = next(s["run"] for s in _steps() if " check " in s["run"])
    return re.search(r"--junit (\S+)", gate)[1]


def test_the_junit_file_is_shown_as_test_results():
    """A named reporter action, after the gate and also when it failed, reads the file the gate
    writes; docs/ci.md names that action and the permission its check run needs."""
    steps = _job()["steps"]
    at = next(i for i, s in enumerate(steps) if s.get("uses", "").startswith(REPORTERS))
    reporter = steps[at]
    gate = next(i for i, s in enumerate(steps) if " check " in s.get("run", ""))
    assert at > gate and reporter.get("if") == "always()"
    paths = reporter["with"].get("report_paths") or reporter["with"].get("path")
    assert paths == _junit_path() == "runs/ci-junit.xml"
    assert _job()["permissions"]["checks"] == "write"
    assert f"`{reporter['uses']}`" in DOC.read_text()


def test_the_cache_key_has_the_python_version():
    """The venv links to its interpreter and numba compiles for it: the cache key holds the exact
    Python version setup-python installed (its step's output), the OS and the constraints' hash."""
    steps = _job()["steps"]
    python = next(s for s in steps if s.get("uses", "").startswith("actions/setup-python"))
    key = next(s for s in steps if s.get("uses", "").startswith("actions/cache"))["with"]["key"]
    assert f"steps.{python['id']}.outputs.python-version" in key
    assert "runner.os" in key and "hashFiles('constraints.txt'" in key


@pytest.mark.slow
def test_the_workflows_commands_pass(tmp_path):
    """The workflow's commands, run in order in a workspace with this checkout's venv and the small
    example robot as robots/our_robot.toml: every one exits 0 and the uploaded files exist. The
    committed baseline the gate compares with is, here, the study the workflow's own study step
    wrote (copied to baseline/study before the gate, as a user commits one from an earlier run)."""
    work = tmp_path / "repo"
    (work / "robots").mkdir(parents=True)
    shutil.copy(ROBOT, work / "robots" / "our_robot.toml")
    shutil.copy(ROOT / "constraints.txt", work / "constraints.txt")
    (work / ".venv").symlink_to(ROOT / ".venv")
    env = {**os.environ, **{k: str(v) for k, v in _job()["env"].items()}}
    for step in _steps():
        if " check " in step["run"]:
            (work / "baseline").mkdir()
            shutil.copytree(work / "runs" / "ci", work / "baseline" / "study",
                            ignore=shutil.ignore_patterns("runs", "ramps", "recordings", "figures"))
        done = subprocess.run(step["run"], shell=True, cwd=work, env=env, capture_output=True, text=True,
                              timeout=STEP_TIMEOUT_S)
        assert done.returncode == 0, (step["name"], done.stderr[-2000:])
    for path in ("runs/ci/report.html", "runs/ci/recordings", "runs/ci-junit.xml"):
        assert (work / path).exists(), path
    root = ET.parse(work / "runs/ci-junit.xml").getroot()
    assert root.findall(".//testcase") and not root.findall(".//failure")
