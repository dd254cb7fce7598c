"""The command line: outputs, one-line errors, nothing half-written."""

import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from diffdrive.cli import main
from robot.results import SHARED_COLUMNS

ROOT = Path(__file__).resolve().parents[1]


def test_run_writes_timeseries_and_summary(tmp_path):
    assert main(["run", "straight", "--model", "analytic", "--duration", "0.5", "--param", "U0=2.5",
                 "--out", str(tmp_path / "run")]) == 0
    df = pd.read_parquet(tmp_path / "run" / "timeseries.parquet")
    assert list(df.columns[: len(SHARED_COLUMNS)]) == list(SHARED_COLUMNS)
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert {"scenario", "model", "params", "final", "events", "versions"} <= set(summary)
    assert summary["params"]["U0"] == 2.5 and summary["final"]["t_s"] == pytest.approx(0.5)
    assert summary["final"]["V_m_s"] == pytest.approx(df["V_m_s"].iloc[-1])
    assert all({"t_s", "kind", "detail", "data"} == set(e) for e in summary["events"])


@pytest.mark.parametrize("argv, message", [
    (["run", "straight", "--param", "m1=-2"], "m1 = -2.0 kg: must be > 0"),
    (["run", "straight", "--param", "nosuch=1"], "unknown parameter(s) nosuch"),
    (["run", "straight", "--param", "delta=abc"], "not a number"),
    (["run", "nowhere"], "unknown scenario 'nowhere'"),
    (["run", "straight", "--duration", "-1"], "must be > 0"),
    (["run", "s-curve", "--duration", "1"], "did not reach 14.05 m"),
])
def test_errors_are_one_line_and_leave_nothing(tmp_path, capsys, argv, message):
    out = tmp_path / "run"
    assert main(argv + ["--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1 and err.startswith("diffdrive: error:")
    assert not out.exists() and not list(tmp_path.iterdir())


def test_bad_params_file(tmp_path, capsys):
    bad = tmp_path / "p.toml"
    bad.write_text("delta = [\n")
    assert main(["params", "--params", str(bad)]) == 2
    assert "does not parse as TOML" in capsys.readouterr().err


def test_failed_rerun_keeps_previous_output(tmp_path):
    out = tmp_path / "run"
    assert main(["run", "straight", "--duration", "0.2", "--out", str(out)]) == 0
    before = (out / "summary.json").read_text()
    assert main(["run", "straight", "--param", "r=0", "--out", str(out)]) == 2
    assert (out / "summary.json").read_text() == before


def test_params_lists_every_field_with_unit(capsys):
    assert main(["params"]) == 0
    text = capsys.readouterr().out
    for name, unit in (("m1", "kg"), ("delta", "m"), ("L", "H"), ("k", "V per delta_unit"), ("Ns", "N")):
        assert any(line.split()[0] == name and unit in line for line in text.splitlines())


def test_console_script_exit_code(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "diffdrive.cli", "run", "straight", "--param", "l=0",
                           "--out", str(tmp_path / "x")], capture_output=True, text=True)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr


def test_readme_test_command_is_what_ci_runs():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    command = next(line.strip() for line in ci.splitlines() if "pytest" in line and not line.startswith("#"))
    assert command in readme


def test_run_with_recording(tmp_path):
    rrd = tmp_path / "run.rrd"
    assert main(["run", "straight", "--duration", "0.3", "--out", str(tmp_path / "r"), "--rrd", str(rrd)]) == 0
    assert rrd.stat().st_size > 1000


def test_sweep_scenario_runs_alone(tmp_path):
    out = tmp_path / "lift"
    assert main(["run", "liftoff", "--model", "analytic", "--quick", "--jobs", "1", "--out", str(out)]) == 0
    df = pd.read_parquet(out / "sweep.parquet")
    assert len(df) == 1 and df["limit_binding"].iloc[0] == "inner_traction" and df["limit_wheel"].iloc[0] == 2
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario"] == "liftoff" and summary["model"] == "analytic" and not summary["failures"]
    assert main(["run", "liftoff", "--param", "h=0.3", "--out", str(tmp_path / "x")]) == 2
