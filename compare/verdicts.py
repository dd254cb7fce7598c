"""The study's verdicts: each paper equation (and our extended criteria) against each engine's
observation, with its tolerance; the cross-engine confirmation.

A verdict row (summary.json ``verdicts``): ``{equation, engine, scenario, metric, value, tolerance,
unit, passed, confirmed}``.
"""

from __future__ import annotations

import pandas as pd

from compare import boundaries, metrics, resolution
from compare.tolerances import engines_agree
from robot.params import Params
from robot.results import RunResult
from robot.scenarios import get

ENGINES = ("mujoco", "drake")  # the engines whose verdicts are compared (confirmed where both agree)
EQ5_SCENARIOS = ("step-steer", "s-curve")
SETTLE_S = 0.1  # s: rows before this are left out of the eq. (5) metrics (the start transient)


def scenario_checks(p: Params, by: dict, tolerances: dict) -> dict:
    """Eq. (5) and 5-ext on each engine's own state, and eq. (3)'s two readings against MuJoCo, on
    the scenario runs `by` ({(scenario, model): RunResult}): the verdicts, the ``eq5`` rows and
    per-engine series, the ``gyroscopic`` and ``trajectory`` rows."""
    verdicts, gyro, trajectory, eq5_rows, eq5_series = [], [], [], [], {}
    for scenario in EQ5_SCENARIOS:
        a, c = by.get((scenario, "analytic")), by.get((scenario, "analytic-consistent"))
        if a is None or c is None:
            continue
        for engine in ENGINES:
            m = by.get((scenario, engine))
            if m is not None:
                eq5_rows += _eq5(p, scenario, m, a, verdicts, engine, tolerances)
                eq5_series[(scenario, engine)] = eq5_on_state_table(p, m)
        m = by.get((scenario, "mujoco"))
        if m is None:
            continue
        gyro += _gyroscopic(scenario, m, a, c)
        x_stop = get(scenario).x_stop
        trajectory.append({"scenario": scenario, **{f"{k}_vs_mujoco": metrics.trajectory_metrics(m, r, x_stop)
                                                     for k, r in (("analytic", a), ("analytic-consistent", c))}})
    return {"verdicts": verdicts, "gyroscopic": gyro, "trajectory": trajectory, "eq5_rows": eq5_rows,
            "eq5_series": eq5_series}


def verdict(equation, scenario, metric, value, tolerance, unit, passed=None, engine="mujoco",
            tolerance_name: str = "") -> dict:
    """A verdict row; `tolerance_name` says where its tolerance and its components are written
    (a key of summary.json ``tolerances``, or a ramp entry's key)."""
    ok = (abs(value) <= tolerance) if passed is None else passed
    return {"equation": equation, "engine": engine, "scenario": scenario, "metric": metric, "value": float(value),
            "tolerance": float(tolerance), "tolerance_name": tolerance_name, "unit": unit, "passed": bool(ok),
            "confirmed": None}


def _eq5(p: Params, scenario: str, m: RunResult, a: RunResult, verdicts: list, engine: str,
         tolerances: dict) -> list[dict]:
    """Eq. (5) and 5-ext on the engine's own state, and eq. (5) as the analytic run has it; the
    tolerances are the measured ``eq5_rms`` and ``eq5_max``."""
    mask = m.t > SETTLE_S
    meas = (m["N1_N"], m["N2_N"])
    rms, mx = tolerances["eq5_rms"]["value"], tolerances["eq5_max"]["value"]
    rows = []
    for eqn, label in (("5", "5"), ("5-ext", "5-ext")):
        err = metrics.force_errors(p, metrics.eq5_on_engine_state(p, m, label), meas, mask)
        rows.append({"scenario": scenario, "engine": engine, "equation": eqn, "against": "engine_state", **err})
        verdicts.append(verdict(eqn, scenario, "N_rms_over_Ns", err["N_rms_over_Ns"], rms, "1", engine=engine,
                                tolerance_name="eq5_rms"))
        verdicts.append(verdict(eqn, scenario, "N_max_over_Ns", err["N_max_over_Ns"], mx, "1", engine=engine,
                                tolerance_name="eq5_max"))
    run_pred = (metrics.on_grid(a, "N1_N", m.t), metrics.on_grid(a, "N2_N", m.t))
    err = metrics.force_errors(p, run_pred, meas, mask)
    rows.append({"scenario": scenario, "engine": engine, "equation": "5", "against": "analytic_run", **err})
    verdicts.append(verdict("5", scenario, "N_rms_over_Ns_run", err["N_rms_over_Ns"], rms, "1", engine=engine,
                            tolerance_name="eq5_rms"))
    return rows


def confirm(verdicts: list[dict], cross: dict | None) -> None:
    """Mark each verdict ``confirmed``: True where both engines judged the same question and agree
    (`compare.tolerances.engines_agree` with the measured cross-engine tolerance), False where both
    did and disagree, None where one engine alone did."""
    by_question: dict[tuple, dict[str, dict]] = {}
    for v in verdicts:
        by_question.setdefault((v["equation"], v["scenario"], v["metric"]), {})[v["engine"]] = v
    for group in by_question.values():
        both = all(e in group for e in ENGINES)
        ok = both and cross is not None and engines_agree(group[ENGINES[0]], group[ENGINES[1]], cross["value"])
        for v in group.values():
            v["confirmed"] = ok if both else None


def eq5_on_state_table(p: Params, m: RunResult) -> pd.DataFrame:
    """Eq. (5) and 5-ext evaluated on an engine's own state, beside the engine's measured N (for
    plots and recordings): columns t_s, Omegadot_rad_s2, N1_<engine>_N, N2_<engine>_N (engine:
    ``m.model``, "mujoco" or "drake"), N1_eq5_N, N2_eq5_N, N1_ext_N, N2_ext_N."""
    state = metrics.engine_state(m)
    N5 = metrics.eq5_on_engine_state(p, m, "5")
    Next = metrics.eq5_on_engine_state(p, m, "5-ext")
    return pd.DataFrame({"t_s": m.t, "Omegadot_rad_s2": state["Omegadot"], f"N1_{m.model}_N": m["N1_N"],
                         f"N2_{m.model}_N": m["N2_N"], "N1_eq5_N": N5[0], "N2_eq5_N": N5[1],
                         "N1_ext_N": Next[0], "N2_ext_N": Next[1]})


def _gyroscopic(scenario: str, m: RunResult, a: RunResult, c: RunResult) -> list[dict]:
    rows = []
    checks = [("Omega_rms_rad_s", lambda r: metrics.signal_rms(m, r, "Omega_rad_s")),
              ("V_rms_m_s", lambda r: metrics.signal_rms(m, r, "V_m_s"))]
    if get(scenario).x_stop is not None:
        x_stop = get(scenario).x_stop
        checks.append(("traversal_time_error_s", lambda r: abs(metrics.traversal_time(r, x_stop)
                                                               - metrics.traversal_time(m, x_stop))))
        checks.append(("mean_abs_Delta_error_m", lambda r: abs(metrics.mean_abs_delta(r) - metrics.mean_abs_delta(m))))
    for metric, fn in checks:
        va, vc = fn(a), fn(c)
        rows.append({"scenario": scenario, "metric": metric, "as_printed": va, "consistent": vc,
                     "closer": "consistent" if vc < va else "as_printed"})
    return rows


def ramp_label(r: dict) -> str:
    return f"{r['family']} h={r['h_m']:g} f={r['f']:g} a={r['a_m']:g} R={r['radius_m']:g}"


def onset_tolerance(row: dict, entry: dict, common: dict) -> dict:
    """A ramp's onset tolerance in one engine (relative), by `compare.resolution.combine`: the ramp's
    own resolution, the detector's threshold spread and log-rate move on this run, and the common
    contact-model and cross-engine components."""
    own = [{"name": "ramp resolution", "value": row["onset_resolution"], "unit": "1",
            "source": "compare.boundaries.onset_resolution"},
           {"name": "detector threshold halved or doubled", "value": entry["sliding_onset_threshold_spread"] or 0.0,
            "unit": "1", "source": "this run"},
           {"name": "log rate halved", "value": entry.get("sliding_onset_log_rate_move") or 0.0, "unit": "1",
            "source": "this run"}]
    return resolution.combine(own + common["components"])


def onset_verdicts(rows: list[dict], tolerances: dict) -> list[dict]:
    """Per ramp and engine: eq. (8) and the determinate limit against the sliding onset (tolerance:
    `onset_tolerance`, written into the entry as ``onset_tolerance``), whether the sliding mode is the
    one the limit's binding constraint predicts, and on the lift-off family eq. (5), 5-ext on the
    inner wheel's trusted load and eqs. (13), 13-ext against its detected lift-off (if any) and its
    extrapolated lift-off (tolerances in the entry: ``liftoff_detected_tolerance``,
    ``liftoff_extrapolation_tolerance``)."""
    out = []
    for i, r in enumerate(rows):
        where = ramp_label(r)
        for engine, e in r["engines"].items():
            if engine not in boundaries.VERDICT_ENGINES:
                continue
            at = f"boundaries[{i}].engines.{engine}"
            obs = e["sliding_onset_VOmega"] if e["sliding_onset_kind"] != "liftoff" else None
            if obs is not None:
                e["onset_tolerance"] = onset_tolerance(r, e, tolerances["onset_common"])
                tol = e["onset_tolerance"]["value"]
                for eqn, pred in (("8", r["eq8_slip_VOmega"]), ("turn-limit", r["limit_VOmega"])):
                    q = boundaries.ratio(pred, obs)
                    if q is not None:
                        out.append(verdict(eqn, where, "onset_ratio", q, tol, "1", abs(q - 1) <= tol, engine,
                                           f"{at}.onset_tolerance"))
            match = boundaries.binding_matches(r, e)
            if match is not None:
                out.append(verdict("turn-limit", where, "binding_matches", float(match), 0.0, "1", match, engine,
                                   "exact"))
            if r["family"] == "liftoff":
                out += _liftoff_verdicts(r, e, where, engine, at, tolerances)
    return out


def _liftoff_verdicts(r: dict, e: dict, where: str, engine: str, at: str, tolerances: dict) -> list[dict]:
    out = []
    mx = tolerances["eq5_max"]["value"]
    for eqn, key in (("5", "inner_N_err_eq5_over_Ns"), ("5-ext", "inner_N_err_ext_over_Ns")):
        if e[key] is not None:
            out.append(verdict(eqn, where, "inner_N_max_over_Ns", e[key], mx, "1", engine=engine,
                               tolerance_name="eq5_max"))
    common = tolerances["onset_common"]["components"]
    for metric, obs_key, tol_key in (("onset_ratio", "liftoff_detected_VOmega", "liftoff_detected_tolerance"),
                                     ("onset_ratio_extrapolated", "liftoff_extrapolated_VOmega",
                                      "liftoff_extrapolation_tolerance")):
        if e.get(obs_key) is None or e.get(tol_key) is None:
            continue
        e[tol_key] = resolution.combine(e[tol_key]["components"] + common)
        tol = e[tol_key]["value"]
        for eqn, pred in (("13", r["eq13_liftoff_VOmega"]), ("13-ext", r["ext_liftoff_VOmega"])):
            q = boundaries.ratio(pred, e[obs_key])
            if q is not None:
                out.append(verdict(eqn, where, metric, q, tol, "1", abs(q - 1) <= tol, engine, f"{at}.{tol_key}"))
    return out
