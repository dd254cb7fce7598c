"""`diffdrive check` (compare.gate, reports.gate, diffdrive.check) on constructed study folders with
known regressions, and on the quick study against itself and a copy with one value moved."""

from __future__ import annotations

import copy
import json
import shutil
import xml.etree.ElementTree as ET

import pytest

from diffdrive.cli import main
from robot.staging import write_summary


def _question(criterion="turn-limit", metric="onset_ratio", case="boundary h=0.5", outcome="holds",
              values=(1.001, 1.002), tolerance=0.01):
    engines = {name: {"status": outcome if outcome in ("holds", "fails") else "holds", "value": v,
                      "tolerance": tolerance, "passed": outcome == "holds"}
               for name, v in zip(("mujoco", "drake"), values, strict=True)}
    return {"criterion": criterion, "metric": metric, "case": case, "unit": "1 (relative V|Omega|)",
            "outcome": outcome, "detail": "", "engines": engines}


SUMMARY = {"mode": "quick", "params": {"h": 0.075}, "onset_settings": {"circle_margin": 0.005},
           "questions": [_question(), _question("8", outcome="fails", values=(1.33, 1.334)),
                         _question("5", "N_rms_over_Ns", "step-steer", "fails", (0.0138, 0.0138), 1.4e-4)]}


def _study(tmp_path, name, summary=SUMMARY):
    folder = tmp_path / name
    folder.mkdir()
    write_summary(folder, summary, "study")
    return folder


def _run(*argv) -> int:
    return main(["check", *map(str, argv)])


def test_a_study_against_itself_passes(tmp_path):
    s = _study(tmp_path, "s")
    assert _run(s, "--baseline", s) == 0


@pytest.mark.parametrize(("change", "reason"), [
    (lambda q: q[0]["engines"]["mujoco"].update(value=1.02), "mujoco value moved 1.001 -> 1.02"),
    (lambda q: q[0].update(outcome="engines_disagree"), "outcome holds -> engines_disagree"),
    (lambda q: q[1].update(outcome="engines_disagree"), "outcome fails -> engines_disagree"),
    (lambda q: q.pop(0), "missing from the study (was holds)"),
])
def test_a_regression_exits_1_naming_it(tmp_path, capsys, change, reason):
    new = copy.deepcopy(SUMMARY)
    change(new["questions"])
    code = _run(_study(tmp_path, "new", new), "--baseline", _study(tmp_path, "old"), "--junit", tmp_path / "j.xml")
    err = capsys.readouterr().err
    assert code == 1 and reason in err, err
    root = ET.parse(tmp_path / "j.xml").getroot()
    failures = root.findall(".//testcase/failure")
    assert root.tag == "testsuites" and root.get("failures") == "1" == str(len(failures))
    assert reason in failures[0].get("message")


def test_a_better_outcome_or_a_move_within_tolerance_passes(tmp_path):
    new = copy.deepcopy(SUMMARY)
    new["questions"][1]["outcome"] = "holds"
    new["questions"][0]["engines"]["drake"]["value"] = 1.011  # moved 0.009 < tolerance 0.01
    assert _run(_study(tmp_path, "new", new), "--baseline", _study(tmp_path, "old")) == 0


@pytest.mark.parametrize(("make", "message"), [
    (lambda tmp: tmp / "nowhere", "not a study folder"),
    (lambda tmp: (tmp / "empty").mkdir() or tmp / "empty", "not a study folder"),
    (lambda tmp: (write_summary((tmp / "r").mkdir() or tmp / "r", {"scenario": "x", "final": {}}, "run"),
                  tmp / "r")[1], "a run folder, not a study folder"),
    (lambda tmp: (write_summary((tmp / "o").mkdir() or tmp / "o", {"mode": "quick"}, "study"), tmp / "o")[1],
     "no questions"),
])
def test_a_folder_of_the_wrong_kind_exits_2(tmp_path, capsys, make, message):
    good = _study(tmp_path, "good")
    assert _run(good, "--baseline", make(tmp_path)) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1, err


def test_different_robots_need_allow_different(tmp_path, capsys):
    other = dict(SUMMARY, params={"h": 0.5})
    args = (_study(tmp_path, "new", other), "--baseline", _study(tmp_path, "old"))
    assert _run(*args) == 2 and "params: h 0.075 -> 0.5" in capsys.readouterr().err
    assert _run(*args, "--allow-different") == 0


def test_expectations_bound_outcomes_and_values(tmp_path, capsys):
    s = _study(tmp_path, "s")
    ok = tmp_path / "ok.toml"
    ok.write_text('[[expect]]\ncriterion = "turn-limit"\nwithin = 0.01\n\n[[expect]]\ncriterion = "8"\n'
                  'outcome = "fails"\n\n[[expect]]\ncriterion = "5"\nmetric = "N_*"\nmax = 0.02\n')
    assert _run(s, "--expect", ok) == 0
    strict = tmp_path / "strict.toml"
    strict.write_text('[[expect]]\ncriterion = "turn-limit"\nwithin = 0.0015\n')
    summary_md = tmp_path / "summary.md"
    assert _run(s, "--expect", strict, "--summary", summary_md) == 1
    assert "drake value 1.002 (|value - 1| = 0.002) not within 0.0015 of 1" in capsys.readouterr().err
    assert "1 failed" in summary_md.read_text()


@pytest.mark.parametrize(("text", "message"), [
    ('[[expect]]\ncriterion = "9"\noutcome = "holds"\n', "matches no question"),
    ('[[expect]]\ncriterion = "8"\noutcome = "confirmed"\n', "unknown outcome 'confirmed'"),
    ('[[expect]]\ncriterion = "8"\nmaximum = 1\n', "unknown key(s) maximum"),
    ('[[expect]]\ncriterion = "8"\n', "bounds nothing"),
    ('[[expect]]\ncriterion = "8"\nmax = "big"\n', "max must be a finite number"),
    ("expect = 3\n", "needs one or more [[expect]] tables"),
    ("[[expect]\n", "not valid TOML"),
])
def test_bad_expectations_exit_2_with_one_line(tmp_path, capsys, text, message):
    f = tmp_path / "e.toml"
    f.write_text(text)
    assert _run(_study(tmp_path, "s"), "--expect", f) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1, err


def test_the_summary_goes_to_github_step_summary(tmp_path, monkeypatch):
    page = tmp_path / "step.md"
    page.write_text("earlier step\n")
    monkeypatch.setenv("GITHUB_STEP_SUMMARY", str(page))
    s = _study(tmp_path, "s")
    assert _run(s, "--baseline", s) == 0
    text = page.read_text()
    assert text.startswith("earlier step\n") and "3 of 3 questions passed" in text


def test_the_quick_study_against_itself_and_a_moved_copy(study, tmp_path, capsys):
    """The real quick study: against itself it passes; a copy with one onset value moved beyond its
    tolerance fails naming that question; the JUnit file parses with one case per question."""
    out, _ = study
    assert _run(out, "--baseline", out, "--junit", tmp_path / "self.xml") == 0
    summary = json.loads((out / "summary.json").read_text())
    cases = ET.parse(tmp_path / "self.xml").getroot().findall(".//testcase")
    assert len(cases) == len(summary["questions"])
    moved = tmp_path / "moved"
    shutil.copytree(out, moved, ignore=shutil.ignore_patterns("runs", "ramps", "recordings", "figures"))
    q = next(q for q in summary["questions"] if q["criterion"] == "turn-limit" and q["metric"] == "onset_ratio")
    a = q["engines"]["mujoco"]
    a["value"] += 2 * a["tolerance"]
    (moved / "summary.json").write_text(json.dumps(summary))
    assert _run(moved, "--baseline", out) == 1
    assert f"turn-limit onset_ratio [{q['case']}]: mujoco value moved" in capsys.readouterr().err


def test_reports_are_never_written_over_a_study_or_another_file(tmp_path, capsys):
    """--junit and --summary refuse a file inside an output folder (a study's summary.json) and an
    existing file of another kind, before any check; they replace their own earlier report."""
    s = _study(tmp_path, "s")
    other = tmp_path / "notes.md"
    other.write_text("my notes\n")
    for option, path in (("--junit", s / "summary.json"), ("--summary", s / "check.md"), ("--summary", other)):
        assert _run(s, "--baseline", s, option, path) == 2
        err = capsys.readouterr().err
        assert option in err and len(err.strip().splitlines()) == 1, err
    assert other.read_text() == "my notes\n" and json.loads((s / "summary.json").read_text())["mode"] == "quick"
    junit, md = tmp_path / "r.xml", tmp_path / "r.md"
    for _ in range(2):  # the second run replaces the first one's reports
        assert _run(s, "--baseline", s, "--junit", junit, "--summary", md) == 0
    assert ET.parse(junit).getroot().tag == "testsuites" and md.read_text().startswith("### diffdrive check:")
