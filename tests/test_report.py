"""The report is rebuilt from a study folder alone, self-contained, with every figure and verdict."""

import json
import re

import pytest
from rerun.chunk import RrdReader

from diffdrive.cli import main
from reports.report import README_BEGIN, README_END, build_report
from robot import UserError


def test_report_files_and_figures(study):
    out, summary = study
    md = (out / "report.md").read_text()
    for fig in re.findall(r"\]\((figures/[^)]+\.png)\)", md):
        assert (out / fig).stat().st_size > 10_000
    assert len(re.findall(r"\]\((figures/[^)]+\.png)\)", md)) == 6
    for v in summary["verdicts"]:
        assert v["scenario"] in md
    for e in summary["errata"]:
        assert e["where"] in md


def test_html_is_self_contained(study):
    out, _ = study
    page = (out / "report.html").read_text()
    assert page.count("data:image/png;base64,") == 6
    assert not re.search(r"(src|href)=['\"](?!data:)", page)


def test_rebuild_from_folder_without_rerunning(study, tmp_path):
    out, _ = study
    before = (out / "report.md").read_text()
    assert main(["report", str(out)]) == 0
    assert (out / "report.md").read_text() == before  # deterministic, from the files only


def test_readme_block_is_generated(study, tmp_path):
    out, summary = study
    readme = tmp_path / "README.md"
    readme.write_text(f"# x\n\n{README_BEGIN}\nold\n{README_END}\n\nrest\n")
    build_report(out, readme=readme)
    text = readme.read_text()
    assert "old" not in text and "rest" in text and "| 5-ext |" in text
    assert (tmp_path / "docs" / "figures" / "fig6_boundaries.png").exists()


def test_not_a_study_folder(tmp_path):
    with pytest.raises(UserError, match="not a finished study folder"):
        build_report(tmp_path)


def test_study_recordings_open(study):
    out, _ = study
    files = sorted((out / "recordings").glob("*.rrd"))
    assert {f.stem for f in files} == {"static", "straight", "step-steer", "s-curve", "boundary-map"}
    reader = RrdReader(out / "recordings" / "s-curve.rrd")
    entities = {chunk.entity_path for chunk in reader.stream()}
    assert {"/mujoco/N/N1", "/analytic/N/N1", "/eq5_on_mujoco_state/N1_eq5"} <= entities
    assert reader.blueprints()
    steer = {chunk.entity_path for chunk in RrdReader(out / "recordings" / "step-steer.rrd").stream()}
    assert {"/mujoco/N/N1", "/drake/N/N1", "/world/drake/robot"} <= steer  # both engines, one timeline


def test_summary_is_strict_json(study):
    out, _ = study
    json.loads((out / "summary.json").read_text(), parse_constant=lambda c: pytest.fail(f"non-JSON {c}"))
