"""The generator of docs/path_sensor_controller.md's blocks (`compare.convergence.controller_study`), on
constructed inputs: the blocks' form and the markers, never the measured numbers themselves."""

from pathlib import Path

import numpy as np
import pytest

from compare.convergence import controller_study as cd
from compare.convergence.__main__ import main
from robot.errors import UserError
from robot.params import Params
from robot.results import Event, RunResult

DOC = Path(__file__).resolve().parents[1] / "docs" / cd.DOC_NAME


def _run(gyroscopic: str, events=()) -> RunResult:
    t = np.linspace(0.0, 2.0, 5)
    cols = {"t_s": t, "Delta_m": np.array([0.0, 0.01, -0.02, np.nan, 0.01]),
            "N1_N": np.array([19.0, 19.5, 18.0, 20.0, 19.4]), "slip_margin_eq8": np.array([0.0, 0.1, 0.2, 0.1, 0.0]),
            "U1_V": np.array([3.2, 4.0, 5.0, 3.0, 3.2])}
    return RunResult("s-curve", "analytic", Params().replace(gyroscopic=gyroscopic), cols,
                     [Event(float(t[-1]), "end"), *events])


def test_row_from_a_constructed_run():
    row = cd.s_curve_row(_run("consistent", [Event(1.0, "line_lost"), Event(1.5, "wheel_mode")]), 14.05)
    assert row.gyroscopic == "consistent" and row.time_s == 2.0 and row.x_stop_m == 14.05
    assert row.max_abs_Delta_m == 0.02  # NaN (line missed) is left out
    assert (row.N1_min_N, row.N1_max_N, row.max_slip_margin_eq8, row.max_U1_V) == (18.0, 20.0, 0.2, 5.0)
    assert row.events == ("line_lost",)  # only the events the paper's run must not record
    assert row.to_dict()["events"] == ["line_lost"]


def test_block_is_a_well_formed_table():
    rows = [cd.s_curve_row(_run(g), 14.05) for g in cd.READINGS]
    lines = cd.s_curve_block(rows).splitlines()
    assert lines[0].startswith("| option | time to x = 14.05 m |")
    assert {line.count("|") for line in lines[:4]} == {8}  # header, rule, one row per reading
    assert [line.split("|")[1].strip() for line in lines[2:4]] == list(cd.READINGS)
    assert "| 2.000 s |" in lines[2] and "| 18.00 .. 20.00 N |" in lines[2]
    assert lines[-1] == "Neither run records `line_lost`, `liftoff` or `slip_onset`."
    recorded = [cd.s_curve_row(_run("as_printed", [Event(1.0, "liftoff")]), 14.05), rows[1]]
    assert cd.s_curve_block(recorded).splitlines()[-1] == "Recorded: as_printed: `liftoff`."


def test_block_refuses_runs_it_cannot_put_in_one_table():
    with pytest.raises(UserError, match="no s-curve run"):
        cd.s_curve_block([])
    with pytest.raises(UserError, match="different stop lines"):
        cd.s_curve_block([cd.s_curve_row(_run("as_printed"), 14.05), cd.s_curve_row(_run("consistent"), 10.0)])


def test_fill_replaces_only_between_the_markers():
    begin, end = cd.markers("s-curve")
    text = f"intro 1.5\n{begin}\nold 8.2 s\n{end}\noutro\n"
    assert cd.fill(text, "s-curve", "new") == f"intro 1.5\n{begin}\nnew\n{end}\noutro\n"
    assert cd.fill(cd.fill(text, "s-curve", "new"), "s-curve", "new") == cd.fill(text, "s-curve", "new")
    for broken in ("no markers", f"{end}\n{begin}", f"{begin}\n{begin}\n{end}"):
        with pytest.raises(UserError, match="no single"):
            cd.fill(broken, "s-curve", "x")


def test_missing_markers_fail_before_any_run(tmp_path, capsys):
    (tmp_path / cd.DOC_NAME).write_text("a document without its blocks\n")
    assert main(["--only", "controller", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "linear:begin" in err
    assert (tmp_path / cd.DOC_NAME).read_text() == "a document without its blocks\n"
    assert main(["--only", "controller", "--out", str(tmp_path / "missing")]) == 2


def test_the_document_has_both_blocks():
    text = DOC.read_text()
    for name in cd.BLOCKS:
        cd.fill(text, name, "")  # raises without exactly one pair of markers
