"""`diffdrive study`: both models on the same work, agreement metrics, verdicts, tables.

Stages (each a list of independent points, run in parallel processes by `compare.executor`):

1. scenario runs: `static`, `step-steer`, `s-curve` with MuJoCo and the analytic model in both
   readings of eq. (3) (`analytic` = as printed, `analytic-consistent`);
2. sweeps: Fig. 5's delta sweep (U0 recalibrated per point, both models), Fig. 6's boundary map and
   the lift-off family (quasi-static MuJoCo ramps against eqs. 8, 13 and the extended criteria).

Output folder (schema in ``docs/schema.md``): ``summary.json``, ``tables/*.csv|parquet``,
``runs/<scenario>/<model>/`` (the run files of ``diffdrive run``), ``ramps/<id>.parquet``.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from compare import boundaries, delta_sweep, metrics, runners
from compare.costs import point_cost
from compare.executor import run_points
from compare.tolerances import EQ5_MAX_TOL, EQ5_RMS_TOL, ONSET_RATIO_TOL, cross_engine, engines_agree
from robot.errors import UserError
from robot.params import Params
from robot.results import RunResult, atomic_dir, json_ready, versions
from robot.scenarios import get

# which models run which scenario: MuJoCo and the reduced model in both readings of eq. (3) the
# paper's runs; Drake, the second engine, the runs the cross-engine tolerance (static, straight) and
# eq. (5)'s step-steer check need (it costs about 7x MuJoCo)
SCENARIO_MODELS = {
    "static": ("mujoco", "drake", "analytic"),
    "straight": ("mujoco", "drake"),
    "step-steer": ("mujoco", "drake", "analytic", "analytic-consistent"),
    "s-curve": ("mujoco", "analytic", "analytic-consistent"),
}
MODELS = ("mujoco", "analytic", "analytic-consistent")  # the delta sweep's models
ENGINES = ("mujoco", "drake")  # the engines whose verdicts are compared (confirmed where both agree)
EQ5_SCENARIOS = ("step-steer", "s-curve")
PATH_SAMPLE_M = 0.02  # m: spacing of the reference-path samples written for the reports
SETTLE_S = 0.1  # s: rows before this are left out of the eq. (5) metrics (the start transient)


def _work(point: dict):
    kind = point["kind"]
    if kind == "run":
        return runners.named(point)
    if kind == "delta":
        return delta_sweep.point(point)
    if kind == "ramp":
        return boundaries.evaluate(point)
    raise ValueError(kind)


def _describe(pt: dict) -> str:
    if pt["kind"] == "run":
        return f"{pt['scenario']} / {pt['model']}"
    if pt["kind"] == "delta":
        return f"delta-sweep {pt['model']} delta = {pt['delta']:.5g} m"
    return (f"{pt['family']} ramp ({pt.get('engine', 'mujoco')}) h = {pt['params'].get('h')} m, "
            f"f = {pt['params'].get('f')}, a = {pt['params'].get('a', 0.15)} m, R = {pt['radius']} m")


def run_study(out_dir: Path, quick: bool = False, jobs: int = 1, command: str = "diffdrive study",
              executor: str = "local", scheduler: str | None = None) -> dict:
    """Run the whole study on the paper's parameters into `out_dir`; returns summary.json's content.
    (`diffdrive study` then renders the report and the recordings from the folder: `reports`.)"""
    p = Params()
    t_start = time.perf_counter()
    mode = "quick" if quick else "full"
    print(f"diffdrive study ({mode}, {jobs} job(s)) -> {out_dir}", file=sys.stderr, flush=True)
    stage1 = [{"kind": "run", "scenario": s, "model": m} for s, models in SCENARIO_MODELS.items() for m in models]
    pool = {"executor": executor, "scheduler": scheduler}
    runs = run_points(_work, stage1, jobs, "runs", _describe, cost=point_cost, **pool)
    by = {(o.point["scenario"], o.point["model"]): o.value for o in runs if o.ok}
    ref = by.get(("s-curve", "analytic"))
    if ref is None:
        raise UserError("the analytic s-curve run failed; nothing to calibrate the delta sweep against")
    T_target = metrics.traversal_time(ref, ref["x_m"][-1])
    stage2 = [{"kind": "delta", "model": m, "delta": f * p.delta, "T_target": T_target}
              for f in delta_sweep.factors(quick) for m in MODELS]
    stage2 += boundaries.points(quick, p.r)
    sweeps = run_points(_work, stage2, jobs, "sweeps", _describe, cost=point_cost, **pool)
    failures = [{"point": o.point, "error": o.error} for o in runs + sweeps if not o.ok]

    verdicts, gyro, trajectory, eq5_rows, eq5_series = [], [], [], [], {}
    for scenario in EQ5_SCENARIOS:
        a, c = by.get((scenario, "analytic")), by.get((scenario, "analytic-consistent"))
        if a is None or c is None:
            continue
        for engine in ENGINES:
            m = by.get((scenario, engine))
            if m is not None:
                eq5_rows += _eq5(p, scenario, m, a, verdicts, engine)
                eq5_series[(scenario, engine)] = eq5_on_state_table(p, m)
        m = by.get((scenario, "mujoco"))
        if m is None:
            continue
        gyro += _gyroscopic(scenario, m, a, c)
        x_stop = get(scenario).x_stop
        trajectory.append({"scenario": scenario, **{f"{k}_vs_mujoco": metrics.trajectory_metrics(m, r, x_stop)
                                                     for k, r in (("analytic", a), ("analytic-consistent", c))}})
    tolerances = {}
    if all((s, e) in by for s in ("static", "straight") for e in ENGINES):
        tolerances["cross_engine"] = cross_engine(p, {e: by[("static", e)] for e in ENGINES},
                                                  {e: by[("straight", e)] for e in ENGINES})
    delta_rows = [o.value for o in sweeps if o.ok and o.point["kind"] == "delta"]
    ramps = [(o.point, o.value) for o in sweeps if o.ok and o.point["kind"] == "ramp"]
    boundary_rows = boundaries.merge(ramps)
    keys = list(dict.fromkeys(boundaries.ramp_key(pt) for pt, _ in ramps))
    series_files = {}
    for pt, v in ramps:
        i = keys.index(boundaries.ramp_key(pt))
        series_files[(i, v["engine"])] = f"ramps/ramp{i:02d}_{v['engine']}.parquet"
        boundary_rows[i]["engines"][v["engine"]]["series_file"] = series_files[(i, v["engine"])]
    verdicts += _onset_verdicts(boundary_rows)
    _confirm(verdicts, tolerances.get("cross_engine"))
    ext_curves = extended_curves(p, boundary_rows)
    summary = {
        "mode": mode,
        "errata": errata(p, gyro, boundary_rows),
        "verdicts": verdicts,
        "boundaries": boundary_rows,
        "gyroscopic": gyro,
        "trajectory": trajectory,
        "delta_sweep": delta_rows,
        "paths": {s: get(s).path.describe() for s in SCENARIO_MODELS},
        "tolerances": tolerances,
        "failures": failures,
        "params": p.to_dict(),
        "mujoco_settings": next((r.extra.get("mujoco_settings") for (s, mdl), r in by.items() if mdl == "mujoco"),
                                None),
        "drake_settings": {e: runners.ENGINE_SETTINGS[e].to_dict() if runners.ENGINE_SETTINGS[e] else
                           next((r.extra.get("drake_settings") for (s, mdl), r in by.items() if mdl == e), None)
                           for e in ("drake", "drake-sap")},
        "onset_settings": next((r.extra.get("onset_settings") for r in by.values() if "onset_settings" in r.extra),
                               None),
        "versions": versions(),
        "command": command,
        "wall_s": None,
    }
    with atomic_dir(out_dir) as tmp:
        for (scenario, model), res in by.items():
            res.write(tmp / "runs" / scenario / model)
        for scenario in {s for s, _ in by}:  # the reference path, for reports that must not rebuild it
            xy = get(scenario).path.sample(PATH_SAMPLE_M)
            pd.DataFrame({"x_m": xy[:, 0], "y_m": xy[:, 1]}).to_parquet(
                tmp / "runs" / scenario / "reference_path.parquet", index=False)
        for (scenario, engine), table in eq5_series.items():
            table.to_parquet(tmp / "runs" / scenario / f"eq5_on_{engine}_state.parquet", index=False)
        tables = {"verdicts": pd.DataFrame(verdicts), "eq5": pd.DataFrame(eq5_rows),
                  "gyroscopic": pd.DataFrame(gyro), "delta_sweep": pd.DataFrame(delta_rows),
                  "boundaries": _flat_boundaries(boundary_rows),
                  "onsets": pd.DataFrame([{"ramp": keys.index(boundaries.ramp_key(pt)), "engine": v["engine"], **o}
                                          for pt, v in ramps for o in v["onsets"]]),
                  "extended_curves": ext_curves, "trajectory": pd.json_normalize(trajectory)}
        (tmp / "tables").mkdir()
        for name, df in tables.items():
            df.to_csv(tmp / "tables" / f"{name}.csv", index=False)
            df.to_parquet(tmp / "tables" / f"{name}.parquet", index=False)
        (tmp / "ramps").mkdir()
        for pt, v in ramps:
            v["series"].to_parquet(tmp / series_files[(keys.index(boundaries.ramp_key(pt)), v["engine"])],
                                   index=False)
        summary["wall_s"] = time.perf_counter() - t_start
        (tmp / "summary.json").write_text(json.dumps(json_ready(summary), indent=2, allow_nan=False))
    passed = sum(v["passed"] for v in verdicts)
    print(f"study written to {out_dir}: {passed}/{len(verdicts)} verdicts passed, {len(failures)} failed point(s), "
          f"{summary['wall_s']:.0f} s", file=sys.stderr)
    if failures:
        raise UserError(f"{len(failures)} point(s) failed (recorded in {out_dir}/summary.json, key 'failures')")
    return summary


CURVE_RADII = np.geomspace(0.3, 5.0, 25)  # m: the turn radii of Fig. 6's predicted curves


def extended_curves(p: Params, rows: list[dict]) -> pd.DataFrame:
    """Fig. 6's predicted curves for every (h, f, a) of the ramps, over turn radii, as points of the
    (V, |Omega|) plane: the determinate limit (``limit``, with its binding constraint), the
    first-saturation band (``equal_split``, ``proportional_split``: solver-dependent) and 13-ext's
    lift-off (``ext_liftoff``), all for steady turns."""
    from analytic.extended import steady_onsets
    from analytic.turn_limit import first_saturation, turn_limit

    out = []
    for h, f, a in sorted({(r["h_m"], r["f"], r["a_m"]) for r in rows}):
        q = p.replace(h=h, f=f, a=a)
        for radius in CURVE_RADII:
            lim = turn_limit(q, float(radius))
            values = {"limit": (lim["VOmega"], lim["binding"]),
                      "equal_split": (first_saturation(q, float(radius), split="equal")["VOmega"], None),
                      "proportional_split": (first_saturation(q, float(radius), split="proportional")["VOmega"], None),
                      "ext_liftoff": (steady_onsets(q, float(radius))["ext_liftoff"], None)}
            for criterion, (vo, binding) in values.items():
                if np.isfinite(vo):
                    V = float(np.sqrt(vo * radius))
                    out.append({"h_m": h, "f": f, "a_m": a, "radius_m": float(radius), "criterion": criterion,
                                "binding": binding, "VOmega_m_s2": float(vo), "V_m_s": V, "Omega_rad_s": V / radius})
    return pd.DataFrame(out)


def errata(p: Params, gyro: list[dict], rows: list[dict]) -> list[dict]:
    """The paper's errata and ambiguities the study found, each with numbers computed here."""
    from analytic import equations as eq
    from analytic import linear

    N = eq.normal_forces(p, -1.0, 1.0, 0.0)
    P = eq.normal_forces_printed(p, -1.0, 1.0, 0.0)
    items = [
        {"where": "eq. (5)", "what": "r must multiply the whole bracket (the only dimensionally consistent reading); "
         "r is the centre-of-mass height, so h replaces it (as the paper does itself in eq. 13)",
         "evidence": "with r on the first term only, the Omegadot term would add 1/s^2 to m/s^2"},
        {"where": "eqs. (5)-(7)", "what": "for V < 0 the printed bracket has the wrong sign (cos beta >= 0 for all V)",
         "evidence": f"reversing at V = -1 m/s, Omega = 1 rad/s: printed N1, N2 = {P[0]:.2f}, {P[1]:.2f} N; "
                     f"rigid-body balance {N[0]:.2f}, {N[1]:.2f} N"},
        {"where": "eqs. (5)-(7)", "what": "undefined (0/0) at Omega = 0 and for a = 0; the reformulation "
         "Ns +- (m1+2mk) h (V Omega + a Omegadot) / (2 l) is finite everywhere",
         "evidence": "tests/test_analytic_equations.py"},
        {"where": "eq. (8)", "what": "Omegadot a is divided by rho (dimensionally inconsistent); read as "
         "(m1+2mk) |V Omega + a Omegadot| < f (N1+N2)", "evidence": "dimensional analysis"},
        {"where": "eq. (10)", "what": "sign(Omega + Omega a) adds a rate to a speed (garbled); eqs. (12)-(13) "
         "reduce to (m1+2mk) h V |Omega| / (2 l) <= Ns, the N_k = 0 boundary of eq. (5)", "evidence":
         "tests/test_analytic_equations.py::test_boundaries_12_13_against_the_models_own_normal_forces"},
    ]
    for r in gyro:
        if r["metric"] == "Omega_rms_rad_s":
            items.append({"where": "eq. (3)", "what": "the Omega^2 and V Omega terms carry m1; with C1 the whole "
                          "robot's centre of mass (as J and eq. 5 take it) they carry m1 + 2 mk",
                          "evidence": f"{r['scenario']}: yaw-rate rms difference to MuJoCo {r['as_printed']:.4f} rad/s "
                                      f"as printed vs {r['consistent']:.5f} rad/s consistent"})
    items.append({"where": "eq. (4)", "what": "with one wheel at rest the reaction -n c i_k does not keep it at rest; "
                  "the implementation takes the constraint reaction (equal to -n c i_k when both wheels are at rest)",
                  "evidence": "docs/model.md, tests/test_analytic_equations.py::test_one_wheel_at_rest_pivots"})
    dmax = max(linear.critical_sensor_distance(p, V) for V in np.linspace(0.3, 4.5, 43))
    items.append({"where": "eq. (9)", "what": "proportional line following on this robot is stable only with the "
                  "sensor bar far ahead of the axle, whatever the gain; the paper gives neither the sensor position "
                  "nor the unit of k", "evidence": f"Routh-Hurwitz bound d > {dmax:.2f} m at the run's speeds "
                  "(eq. 3 as printed); we use d = 2 m and k per centimetre (docs/path_sensor_controller.md)"})
    items += _onset_errata(rows)
    return items


def _onset_errata(rows: list[dict]) -> list[dict]:
    """Eq. (8) and Fig. 6's lift-off remark against every engine's sliding onsets (computed)."""
    eq8, lim, h0375 = {}, {}, {}
    for engine in sorted({e for r in rows for e in r["engines"]}, key=lambda e: (e != "mujoco", e)):
        obs = [(r, r["engines"][engine]) for r in rows if engine in r["engines"] and r["family"] == "boundary"
               and r["engines"][engine]["sliding_onset_VOmega"]]
        if obs:
            eq8[engine] = [r["eq8_slip_VOmega"] / e["sliding_onset_VOmega"] for r, e in obs]
            lim[engine] = [r["limit_VOmega"] / e["sliding_onset_VOmega"] for r, e in obs if r["limit_VOmega"]]
            h0375[engine] = [(r, e) for r, e in obs if abs(r["h_m"] - 0.375) < 1e-9]
    if not eq8:
        return []
    every = [q for qs in eq8.values() for q in qs]
    verdict = "non-conservative" if min(every) > 1 else ("conservative" if max(every) < 1 else "either way")
    items = [{"where": "eq. (8) / Fig. 6", "what": f"eq. (8) is {verdict}: it predicts sliding at "
              f"{100 * (min(every) - 1):+.0f} % to {100 * (max(every) - 1):+.0f} % of the V |Omega| at which the "
              "robot starts to slide, in every engine; it ignores the traction the yaw moment (m1+2mk) a a_y needs, "
              "which shares each wheel's friction circle. The determinate turn limit (analytic/turn_limit.py) "
              "predicts the sliding onset instead",
              "evidence": "; ".join(f"{e}, {len(q)} ramps: eq. (8) / sliding onset {min(q):.3f} to {max(q):.3f}, "
                                    f"limit / sliding onset {min(lim[e]):.4f} to {max(lim[e]):.4f}"
                                    for e, q in eq8.items())}]
    tall = {e: v for e, v in h0375.items() if v}
    if tall:
        lifted_first = any(e["sliding_onset_kind"] == "liftoff" for v in tall.values() for _, e in v)
        a = next(iter(tall.values()))[0][0]["a_m"]
        kinds = sorted({e["sliding_onset_kind"] for v in tall.values() for _, e in v})
        wheels = sorted({str(e["sliding_onset_wheel"]) for v in tall.values() for _, e in v})
        items.append({"where": "Fig. 6 text", "what": "'lift-off can happen with h = 0.375 m': on the paper's robot "
                      f"(a = {a:g} m) " + ("a wheel lifts first on some ramps" if lifted_first else
                                          f"wheel {' or '.join(wheels)} slides ({', '.join(kinds)}) before any wheel "
                                          "lifts, in every engine"),
                      "evidence": "; ".join(
                          f"{eng}: first onset on the h = 0.375 m ramps at "
                          + ", ".join(f"{e['sliding_onset_VOmega']:.3f}" for _, e in v)
                          + f" m/s^2 ({', '.join(sorted({e['sliding_onset_kind'] for _, e in v}))}, wheel "
                          + ", ".join(sorted({str(e['sliding_onset_wheel']) for _, e in v}))
                          + f"), eq. (13) lift-off at {v[0][0]['eq13_liftoff_VOmega']:.3f}"
                          for eng, v in tall.items())})
    return items


def _verdict(equation, scenario, metric, value, tolerance, unit, passed=None, engine="mujoco") -> dict:
    ok = (abs(value) <= tolerance) if passed is None else passed
    return {"equation": equation, "engine": engine, "scenario": scenario, "metric": metric, "value": float(value),
            "tolerance": float(tolerance), "unit": unit, "passed": bool(ok), "confirmed": None}


def _eq5(p: Params, scenario: str, m: RunResult, a: RunResult, verdicts: list, engine: str) -> list[dict]:
    """Eq. (5) and 5-ext on the engine's own state, and eq. (5) as the analytic run has it."""
    mask = m.t > SETTLE_S
    meas = (m["N1_N"], m["N2_N"])
    rows = []
    for eqn, label in (("5", "5"), ("5-ext", "5-ext")):
        err = metrics.force_errors(p, metrics.eq5_on_engine_state(p, m, label), meas, mask)
        rows.append({"scenario": scenario, "engine": engine, "equation": eqn, "against": "engine_state", **err})
        verdicts.append(_verdict(eqn, scenario, "N_rms_over_Ns", err["N_rms_over_Ns"], EQ5_RMS_TOL, "1",
                                 engine=engine))
        verdicts.append(_verdict(eqn, scenario, "N_max_over_Ns", err["N_max_over_Ns"], EQ5_MAX_TOL, "1",
                                 engine=engine))
    run_pred = (metrics.on_grid(a, "N1_N", m.t), metrics.on_grid(a, "N2_N", m.t))
    err = metrics.force_errors(p, run_pred, meas, mask)
    rows.append({"scenario": scenario, "engine": engine, "equation": "5", "against": "analytic_run", **err})
    verdicts.append(_verdict("5", scenario, "N_rms_over_Ns_run", err["N_rms_over_Ns"], EQ5_RMS_TOL, "1",
                             engine=engine))
    return rows


def _confirm(verdicts: list[dict], cross: dict | None) -> None:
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
    """Eq. (5) and 5-ext evaluated on MuJoCo's own state, beside MuJoCo's measured N (for plots
    and recordings): columns t_s, Omegadot_rad_s2, N1_mujoco_N, N2_mujoco_N, N1_eq5_N, N2_eq5_N,
    N1_ext_N, N2_ext_N."""
    state = metrics.engine_state(m)
    N5 = metrics.eq5_on_engine_state(p, m, "5")
    Next = metrics.eq5_on_engine_state(p, m, "5-ext")
    return pd.DataFrame({"t_s": m.t, "Omegadot_rad_s2": state["Omegadot"], "N1_mujoco_N": m["N1_N"],
                         "N2_mujoco_N": m["N2_N"], "N1_eq5_N": N5[0], "N2_eq5_N": N5[1],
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


def _flat_boundaries(rows: list[dict]) -> pd.DataFrame:
    """The boundaries rows as a flat table: an engine's key ``k`` becomes ``{engine}_{k}``."""
    flat = []
    for r in rows:
        out = {k: v for k, v in r.items() if k != "engines"}
        for engine, entry in r["engines"].items():
            out.update({f"{engine}_{k}": (json.dumps(json_ready(v)) if isinstance(v, dict | list) else v)
                        for k, v in entry.items()})
        flat.append(out)
    return pd.DataFrame(flat)


def ramp_label(r: dict) -> str:
    return f"{r['family']} h={r['h_m']:g} f={r['f']:g} a={r['a_m']:g} R={r['radius_m']:g}"


def _onset_verdicts(rows: list[dict]) -> list[dict]:
    """Per ramp and engine: eq. (8) and the determinate limit against the sliding onset (tolerance:
    the ramp's resolution plus the detector's threshold spread on this run), whether the sliding
    mode is the one the limit's binding constraint predicts, and on the lift-off family eq. (5),
    5-ext on the inner wheel's trusted load and eqs. (13), 13-ext against its extrapolated lift-off."""
    out = []
    for r in rows:
        where = ramp_label(r)
        for engine, e in r["engines"].items():
            if engine not in boundaries.VERDICT_ENGINES:
                continue
            obs = e["sliding_onset_VOmega"] if e["sliding_onset_kind"] != "liftoff" else None
            if obs is not None:
                tol = r["onset_resolution"] + (e["sliding_onset_threshold_spread"] or 0.0)
                for eqn, pred in (("8", r["eq8_slip_VOmega"]), ("turn-limit", r["limit_VOmega"])):
                    q = boundaries.ratio(pred, obs)
                    if q is not None:
                        out.append(_verdict(eqn, where, "onset_ratio", q, tol, "1", abs(q - 1) <= tol, engine))
            match = boundaries.binding_matches(r, e)
            if match is not None:
                out.append(_verdict("turn-limit", where, "binding_matches", float(match), 0.0, "1", match, engine))
            if r["family"] != "liftoff":
                continue
            for eqn, key in (("5", "inner_N_err_eq5_over_Ns"), ("5-ext", "inner_N_err_ext_over_Ns")):
                if e[key] is not None:
                    out.append(_verdict(eqn, where, "inner_N_max_over_Ns", e[key], EQ5_MAX_TOL, "1", engine=engine))
            lift_obs = e["liftoff_extrapolated_VOmega"]
            for eqn, pred in (("13", r["eq13_liftoff_VOmega"]), ("13-ext", r["ext_liftoff_VOmega"])):
                q = boundaries.ratio(pred, lift_obs)
                if q is not None:
                    out.append(_verdict(eqn, where, "onset_ratio", q, ONSET_RATIO_TOL, "1",
                                        abs(q - 1) <= ONSET_RATIO_TOL, engine))
    return out
