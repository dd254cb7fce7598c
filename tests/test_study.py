"""CI agreement checks: the quick study, run once, must keep the models in agreement.

These fail when an agreement metric of the extended criteria leaves its tolerance (a change in
either model broke their agreement), when an engine's sliding onset leaves the determinate turn
limit by more than the ramp's resolution, or when the sliding mode stops being the one the
limit's binding constraint predicts. The paper's own criteria (eqs. 5, 8, 13) are reported, not
asserted: their failures are findings of the study, explained in docs/validation.md.
"""

import json

import pandas as pd
import pytest

from compare.delta_sweep import TIME_MATCH_TOL
from compare.executor import run_points


def _verdicts(summary, equation):
    return [v for v in summary["verdicts"] if v["equation"] == equation]


ENGINE_KEYS = {"sliding_onset_VOmega", "sliding_onset_kind", "sliding_onset_wheel", "first_saturation_VOmega",
               "first_saturation_wheel"}


def test_outputs_and_summary_keys(study):
    out, summary = study
    on_disk = json.loads((out / "summary.json").read_text())
    for key in ("verdicts", "boundaries", "gyroscopic", "params", "mujoco_settings", "versions", "command"):
        assert key in on_disk
    for v in on_disk["verdicts"]:
        assert set(v) == {"equation", "engine", "scenario", "metric", "value", "tolerance", "tolerance_name", "unit",
                          "passed", "confirmed"}
    for b in on_disk["boundaries"]:
        assert {"limit_VOmega", "limit_binding", "equal_split_VOmega", "proportional_split_VOmega"} <= set(b)
        assert "mujoco" in b["engines"] and ("drake" in b["engines"]) == (b["radius_m"] == 1.0)
        for entry in b["engines"].values():
            assert ENGINE_KEYS <= set(entry)
            assert entry["sliding_onset_kind"] in ("longitudinal", "lateral", "combined", "liftoff", "none")
            assert entry["sliding_onset_wheel"] in (1, 2, None)
            assert (out / entry["series_file"]).exists()
    for name in ("verdicts", "eq5", "gyroscopic", "delta_sweep", "boundaries", "onsets"):
        assert (out / "tables" / f"{name}.csv").exists() and (out / "tables" / f"{name}.parquet").exists()
    for scenario in ("static", "step-steer", "s-curve"):
        assert (out / "runs" / scenario / "mujoco" / "timeseries.parquet").exists()
    assert not summary["failures"]
    assert {"5", "5-ext", "8", "turn-limit", "13", "13-ext"} <= {v["equation"] for v in summary["verdicts"]}


# 5-ext's residual on the scenario runs over its measured resolution: measured 1.2 to 1.6 (rms);
# what is left is the engines' contact-compliance transients, which no rigid-body balance has
# (docs/validation.md). A regression of 5-ext or of either engine's loads pushes it past 2.
EXT_RESIDUAL_OVER_RESOLUTION_MAX = 2.0


def test_extended_normal_forces_agree_with_both_engines(study):
    """5-ext follows MuJoCo on both scenarios and Drake on step-steer to within twice the measured
    resolution (rms and max), and the engines confirm each other's eq. (5) verdicts (rms)."""
    _, summary = study
    ext = [v for v in _verdicts(summary, "5-ext") if v["scenario"] in ("step-steer", "s-curve")]
    assert sorted({(v["engine"], v["scenario"]) for v in ext}) == [("drake", "step-steer"), ("mujoco", "s-curve"),
                                                                    ("mujoco", "step-steer")]
    assert all(v["value"] <= EXT_RESIDUAL_OVER_RESOLUTION_MAX * v["tolerance"] for v in ext), ext
    steer = [v for v in summary["verdicts"] if v["scenario"] == "step-steer" and v["metric"] == "N_rms_over_Ns"]
    assert steer and all(v["confirmed"] for v in steer), steer


def test_tolerances_are_measured(study):
    """Every verdict names its tolerance; the common ones are in summary.json with their measured
    components (none of them the residual of a criterion) and add up by the rule."""
    _, summary = study
    tol = summary["tolerances"]
    assert {"cross_engine", "eq5_rms", "eq5_max", "onset_common"} <= set(tol)
    for name in ("eq5_rms", "eq5_max", "onset_common"):
        t = tol[name]
        assert t["rule"] == "sum" and t["value"] == pytest.approx(sum(c["value"] for c in t["components"]))
        assert all(c["value"] >= 0 and c["source"] for c in t["components"])
    names = {c["name"] for c in tol["eq5_rms"]["components"]}
    assert {"contact: engine timestep halved", "contact: contact time constant doubled",
            "pipeline: derivative window halved or doubled", "pipeline: log rate halved"} <= names
    for v in summary["verdicts"]:
        assert v["tolerance_name"], v
        if v["tolerance_name"] in tol:
            assert v["tolerance"] == tol[v["tolerance_name"]]["value"]


def test_assumptions_table(study):
    """The extended criteria's assumptions, with whether the engines share them and how far 5-ext's
    and 13-ext's values move without them (the rolling-resistance lever matters most on step-steer)."""
    _, summary = study
    rows = summary["assumptions"]
    assert {r["assumption"] for r in rows} == {"rotor_gyroscopics", "yaw_pitch_moment", "rolling_lever",
                                                "lateral_split"}
    lever = next(r for r in rows if r["assumption"] == "rolling_lever" and r["verdict"].startswith("5-ext"))
    assert lever["value_dropped"] > 3 * lever["value_as_used"]


def test_liftoff_is_detected_and_13ext_agrees(study):
    """The lift-off family's a = 0.005 m ramp: both engines detect the inner wheel's contact loss
    (after it slides: the determinate limit comes first for every a > 0) and eq. (13) and 13-ext
    agree with it within its measured tolerance, as with the extrapolated trusted load."""
    _, summary = study
    for metric in ("onset_ratio", "onset_ratio_extrapolated"):
        vs = [v for v in _verdicts(summary, "13-ext") if v["metric"] == metric]
        assert vs and all(v["passed"] and v["confirmed"] for v in vs), vs
    lift = [b for b in summary["boundaries"] if b["family"] == "liftoff" and b["a_m"] == pytest.approx(0.005)]
    assert lift
    for e in (lift[0]["engines"][k] for k in ("mujoco", "drake")):
        assert e["liftoff_detected_wheel"] == 2 and e["liftoff_after_sliding"] is True, e
        assert e["liftoff_detected_VOmega"] >= lift[0]["limit_VOmega"] * (1 - e["onset_tolerance"]["value"])


def _ramp(summary, h, f):
    return next(b for b in summary["boundaries"] if b["family"] == "boundary" and b["h_m"] == pytest.approx(h)
                and b["f"] == pytest.approx(f) and b["radius_m"] == 1.0)


@pytest.mark.parametrize("engine", ["mujoco", "drake", "drake-sap"])
@pytest.mark.parametrize(("h", "binding", "mode"), [(0.075, "lateral_capacity", "both_wheels"),
                                                    (0.5, "inner_traction", "one_wheel")])
def test_sliding_onset_at_the_determinate_limit(study, engine, h, binding, mode):
    """h = r and h = 0.5 m, f = 0.7, R = 1 m, in MuJoCo and in Drake with both of its contact
    approximations: the sliding onset is the determinate limit within the ramp's resolution plus
    the detector's threshold spread (both measured on the ramp, not on the residual), and it slides
    the way the binding constraint predicts (inner wheel 2 first)."""
    _, summary = study
    b = _ramp(summary, h, 0.7)
    e = b["engines"][engine]
    tol = b["onset_resolution"] + e["sliding_onset_threshold_spread"]
    assert 0 < tol < 0.05, b  # a resolution, not a catch-all
    assert e["sliding_onset_VOmega"] / b["limit_VOmega"] == pytest.approx(1.0, abs=tol), (b, e)
    assert b["limit_binding"] == binding and e["sliding_mode"] == mode and e["sliding_onset_wheel"] == 2, e
    if binding == "inner_traction":
        assert e["sliding_onset_kind"] == "longitudinal" == b["limit_kind2"], e


def test_paper_eq8_verdicts_pinned(study):
    """Eq. (8) is non-conservative on every ramp (a regression that flips it fails here): it predicts
    sliding 25 % to 200 % later than MuJoCo's robot slides (quick study: 1.29 to 2.83)."""
    _, summary = study
    ratios = [v["value"] for v in _verdicts(summary, "8") if v["metric"] == "onset_ratio"]
    assert ratios and all(1.2 < q < 3.0 for q in ratios), ratios
    assert not any(v["passed"] for v in _verdicts(summary, "8"))


def test_two_engines_confirm_the_onset_verdicts(study):
    """Every onset verdict both engines judged is confirmed: same pass/fail, values within the
    measured cross-engine tolerance plus each one's resolution; that tolerance comes from the static
    and straight runs (where the lateral split is not in play) and is small."""
    _, summary = study
    cross = summary["tolerances"]["cross_engine"]
    assert 0 < cross["value"] < 1e-3 and {c["name"] for c in cross["components"]} >= {"static N1", "straight V"}
    both = [v for v in summary["verdicts"] if v["equation"] in ("8", "turn-limit")
            and (v["metric"] == "onset_ratio" or v["scenario"].startswith("boundary"))]
    assert {v["engine"] for v in both} == {"mujoco", "drake"}
    assert all(v["confirmed"] for v in both), [v for v in both if not v["confirmed"]]


def test_paper_eq5_and_eq13_verdicts_pinned(study):
    """The paper's eq. (5) fails on the scenario runs by a factor it cannot hide (its rms error is
    1.3 to 1.4 % of Ns, about 100 times the measured resolution: the longitudinal load transfer it
    leaves out), in both engines; eq. (13)'s lift-off is at most 1 % early and 5 % late against the
    detected and the extrapolated lift-off (quick study: 0.999 to 1.017). A regression that moves
    either past that fails here."""
    _, summary = study
    rms = [v for v in _verdicts(summary, "5") if v["metric"] == "N_rms_over_Ns"]
    assert rms and all(0.01 < v["value"] < 0.02 and not v["passed"] for v in rms), rms
    lift = [v for v in _verdicts(summary, "13") if v["metric"].startswith("onset_ratio")]
    assert lift and all(0.99 < v["value"] < 1.05 for v in lift), lift


def test_first_saturation_is_the_solvers_choice(study):
    """Where the first wheel reaches its friction circle depends on how the contact solver splits
    the lateral force, which rigid-body mechanics leaves open: on the same ramp (h = r, f = 0.7,
    R = 1 m) Drake's "sap" splits it equally (first saturation at the equal-split prediction),
    MuJoCo between equal and load-proportional, Drake's "lagged" beyond proportional (the outer
    wheel takes more than its load share) — while all three slide at the determinate limit
    (test_sliding_onset_at_the_determinate_limit). None saturates after the limit."""
    _, summary = study
    b = _ramp(summary, 0.075, 0.7)
    tol = b["onset_resolution"]
    sat = {e: b["engines"][e]["first_saturation_VOmega"] for e in ("mujoco", "drake", "drake-sap")}
    assert sat["drake-sap"] == pytest.approx(b["equal_split_VOmega"], rel=tol)
    assert b["equal_split_VOmega"] * (1 + tol) < sat["mujoco"] < b["proportional_split_VOmega"] * (1 - tol)
    assert b["proportional_split_VOmega"] * (1 + tol) < sat["drake"] <= b["limit_VOmega"] * (1 + tol)
    assert b["engines"]["drake-sap"]["first_saturation_lateral_share"] == pytest.approx(0.5, abs=0.01)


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
    from robot.scenarios import get

    sc, delta = get("s-curve"), delta_factor * paper.delta
    U0 = u0_guess(paper, delta)
    T = [metrics.traversal_time(runners.run("analytic-consistent", paper.replace(delta=delta, U0=u), sc), sc.x_stop)
         for u in (U0, U0 + 0.01)]
    measured = (T[1] - T[0]) / 0.01
    assert time_slope(paper.replace(delta=delta), U0, delta, T[0]) == pytest.approx(measured, rel=TIME_SLOPE_REL_TOL)
