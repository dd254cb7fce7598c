"""CI agreement checks: the quick study, run once, must keep the two models in agreement.

These fail when an agreement metric of the extended criteria leaves its tolerance (a change in
either model broke their agreement), or when the boundary ordering (which onset comes first)
changes. The paper's own criteria (eqs. 5, 8, 13) are reported, not asserted: their failures are
findings of the study, explained in docs/validation.md.
"""

import json

import pandas as pd
import pytest

from compare.delta_sweep import TIME_MATCH_TOL
from compare.executor import run_points


def _verdicts(summary, equation):
    return [v for v in summary["verdicts"] if v["equation"] == equation]


def test_outputs_and_summary_keys(study):
    out, summary = study
    on_disk = json.loads((out / "summary.json").read_text())
    for key in ("verdicts", "boundaries", "gyroscopic", "params", "mujoco_settings", "versions", "command"):
        assert key in on_disk
    for v in on_disk["verdicts"]:
        assert set(v) == {"equation", "scenario", "metric", "value", "tolerance", "unit", "passed"}
    for b in on_disk["boundaries"]:
        assert b["mujoco_onset_kind"] in ("lateral_slip", "longitudinal_slip", "liftoff", "none")
        assert (out / b["series_file"]).exists()
    for name in ("verdicts", "eq5", "gyroscopic", "delta_sweep", "boundaries", "onsets"):
        assert (out / "tables" / f"{name}.csv").exists() and (out / "tables" / f"{name}.parquet").exists()
    for scenario in ("static", "step-steer", "s-curve"):
        assert (out / "runs" / scenario / "mujoco" / "timeseries.parquet").exists()
    assert not summary["failures"]
    assert {"5", "5-ext", "8", "8-ext", "13", "13-ext"} <= {v["equation"] for v in summary["verdicts"]}


def test_extended_normal_forces_agree_with_mujoco(study):
    _, summary = study
    ext = _verdicts(summary, "5-ext")
    on_scenarios = [v for v in ext if v["scenario"] in ("step-steer", "s-curve")]
    assert len(on_scenarios) == 4 and all(v["passed"] for v in ext), ext


def test_extended_onsets_agree_with_mujoco(study):
    _, summary = study
    for eqn in ("8-ext", "13-ext"):
        vs = [v for v in _verdicts(summary, eqn) if v["metric"] == "onset_ratio"]
        assert vs and all(v["passed"] for v in vs), vs


def test_boundary_ordering(study):
    """MuJoCo's first onset is the one the extended criteria predict (kind and wheel), on every ramp."""
    _, summary = study
    for b in summary["boundaries"]:
        assert b["mujoco_onset_kind"] == b["extended_onset_kind"], b
        if b["extended_onset_kind"] != "liftoff":
            assert b["mujoco_onset_wheel"] == b["ext_slip_wheel"], b
    lift = [b for b in summary["boundaries"] if b["family"] == "liftoff"]
    assert lift and all(b["first_liftoff_VOmega"] for b in lift)  # a real lift-off was reached


def test_gyroscopic_terms_consistent_reading_matches_mujoco(study):
    _, summary = study
    row = next(r for r in summary["gyroscopic"] if r["scenario"] == "step-steer" and r["metric"] == "Omega_rms_rad_s")
    assert row["closer"] == "consistent" and row["consistent"] < 0.1 * row["as_printed"]


def test_delta_sweep_matches_times_and_trends(study):
    _, summary = study
    df = pd.DataFrame(summary["delta_sweep"])
    target = df["T_s"].median()
    assert (abs(df["T_s"] - target) <= 2 * TIME_MATCH_TOL).all()
    for _, g in df.groupby("model"):
        g = g.sort_values("delta_m")
        assert g["mean_abs_Delta_m"].is_monotonic_increasing and not g["line_lost"].any()


def _maybe_fail(point):
    if point["x"] == 2:
        raise RuntimeError("boom")
    return point["x"] * 10


@pytest.mark.parametrize("jobs", [1, 2])
def test_failed_point_is_recorded_and_others_finish(jobs):
    outs = run_points(_maybe_fail, [{"x": i} for i in range(4)], jobs=jobs, label="t")
    assert [o.value for o in outs] == [0, 10, None, 30]
    assert outs[2].error.startswith("RuntimeError: boom")


# the straight-line model of `time_slope` against the s-curve's finite-difference slope: it leaves
# out the turns, so it is an estimate (measured within 1 %); its only use is the first step of the
# U0 recalibration, where 5 % costs at most one more run
TIME_SLOPE_REL_TOL = 0.05


@pytest.mark.parametrize("delta_factor", [0.0, 10.0])
def test_time_slope_predicts_the_runs(paper, delta_factor):
    from compare import metrics, runners
    from compare.delta_sweep import time_slope, u0_guess
    from diffdrive.scenarios import get

    sc, delta = get("s-curve"), delta_factor * paper.delta
    U0 = u0_guess(paper, delta)
    T = [metrics.traversal_time(runners.run("analytic-consistent", paper.replace(delta=delta, U0=u), sc), sc.x_stop)
         for u in (U0, U0 + 0.01)]
    measured = (T[1] - T[0]) / 0.01
    assert time_slope(paper.replace(delta=delta), U0, delta, T[0]) == pytest.approx(measured, rel=TIME_SLOPE_REL_TOL)
