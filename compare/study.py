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
from compare.executor import run_points
from compare.tolerances import EQ5_MAX_TOL, EQ5_RMS_TOL, ONSET_RATIO_TOL
from diffdrive.errors import UserError
from diffdrive.params import Params
from diffdrive.results import RunResult, atomic_dir, versions

RUN_SCENARIOS = ("static", "step-steer", "s-curve")
MODELS = ("mujoco", "analytic", "analytic-consistent")
EQ5_SCENARIOS = ("step-steer", "s-curve")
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
    return (f"{pt['family']} h = {pt['params'].get('h')} m, f = {pt['params'].get('f')}, "
            f"a = {pt['params'].get('a', 0.15)} m, R = {pt['radius']} m")


def run_study(out_dir: Path, quick: bool = False, jobs: int = 1, command: str = "diffdrive study") -> dict:
    """Run the whole study on the paper's parameters into `out_dir`; returns summary.json's content."""
    p = Params()
    t_start = time.perf_counter()
    mode = "quick" if quick else "full"
    print(f"diffdrive study ({mode}, {jobs} job(s)) -> {out_dir}", file=sys.stderr, flush=True)
    stage1 = [{"kind": "run", "scenario": s, "model": m} for s in RUN_SCENARIOS for m in MODELS
              if not (s == "static" and m == "analytic-consistent")]
    runs = run_points(_work, stage1, jobs, "runs", _describe)
    by = {(o.point["scenario"], o.point["model"]): o.value for o in runs if o.ok}
    ref = by.get(("s-curve", "analytic"))
    if ref is None:
        raise UserError("the analytic s-curve run failed; nothing to calibrate the delta sweep against")
    T_target = metrics.traversal_time(ref, ref["x_m"][-1])
    stage2 = [{"kind": "delta", "model": m, "delta": f * p.delta, "T_target": T_target}
              for f in delta_sweep.factors(quick) for m in ("analytic", "mujoco")]
    stage2 += boundaries.points(quick, p.r)
    sweeps = run_points(_work, stage2, jobs, "sweeps", _describe)
    failures = [{"point": o.point, "error": o.error} for o in runs + sweeps if not o.ok]

    verdicts, gyro, trajectory, eq5_rows, eq5_series = [], [], [], [], {}
    for scenario in EQ5_SCENARIOS:
        m, a, c = (by.get((scenario, k)) for k in MODELS)
        if m is None or a is None or c is None:
            continue
        eq5_rows += _eq5(p, scenario, m, a, verdicts)
        eq5_series[scenario] = eq5_on_state_table(p, m)
        gyro += _gyroscopic(scenario, m, a, c)
        trajectory.append({"scenario": scenario, **{f"{k}_vs_mujoco": metrics.trajectory_metrics(m, r)
                                                     for k, r in (("analytic", a), ("analytic-consistent", c))}})
    delta_rows = [o.value for o in sweeps if o.ok and o.point["kind"] == "delta"]
    ramps = [(o.point, o.value) for o in sweeps if o.ok and o.point["kind"] == "ramp"]
    boundary_rows = [v["row"] | {"series_file": f"ramps/ramp{i:02d}.parquet"} for i, (_, v) in enumerate(ramps)]
    verdicts += _onset_verdicts(boundary_rows)
    summary = {
        "mode": mode,
        "verdicts": verdicts,
        "boundaries": boundary_rows,
        "gyroscopic": gyro,
        "trajectory": trajectory,
        "delta_sweep": delta_rows,
        "failures": failures,
        "params": p.to_dict(),
        "mujoco_settings": next((r.extra.get("mujoco_settings") for (s, mdl), r in by.items() if mdl == "mujoco"),
                                None),
        "versions": versions(),
        "command": command,
        "wall_s": None,
    }
    with atomic_dir(out_dir) as tmp:
        for (scenario, model), res in by.items():
            res.write(tmp / "runs" / scenario / model)
        for scenario, table in eq5_series.items():
            table.to_parquet(tmp / "runs" / scenario / "eq5_on_mujoco_state.parquet", index=False)
        tables = {"verdicts": pd.DataFrame(verdicts), "eq5": pd.DataFrame(eq5_rows),
                  "gyroscopic": pd.DataFrame(gyro), "delta_sweep": pd.DataFrame(delta_rows),
                  "boundaries": pd.DataFrame(boundary_rows),
                  "onsets": pd.DataFrame([{"ramp": i, **o} for i, (_, v) in enumerate(ramps) for o in v["onsets"]])}
        (tmp / "tables").mkdir()
        for name, df in tables.items():
            df.to_csv(tmp / "tables" / f"{name}.csv", index=False)
            df.to_parquet(tmp / "tables" / f"{name}.parquet", index=False)
        (tmp / "ramps").mkdir()
        for row, (_, v) in zip(boundary_rows, ramps, strict=True):
            v["series"].to_parquet(tmp / row["series_file"], index=False)
        summary["wall_s"] = time.perf_counter() - t_start
        (tmp / "summary.json").write_text(json.dumps(_jsonable(summary), indent=2, allow_nan=False))
    passed = sum(v["passed"] for v in verdicts)
    print(f"study written to {out_dir}: {passed}/{len(verdicts)} verdicts passed, {len(failures)} failed point(s), "
          f"{summary['wall_s']:.0f} s", file=sys.stderr)
    if failures:
        raise UserError(f"{len(failures)} point(s) failed (recorded in {out_dir}/summary.json, key 'failures')")
    return summary


def _verdict(equation, scenario, metric, value, tolerance, unit, passed=None) -> dict:
    ok = (abs(value) <= tolerance) if passed is None else passed
    return {"equation": equation, "scenario": scenario, "metric": metric, "value": float(value),
            "tolerance": float(tolerance), "unit": unit, "passed": bool(ok)}


def _eq5(p: Params, scenario: str, m: RunResult, a: RunResult, verdicts: list) -> list[dict]:
    """Eq. (5) and 5-ext on MuJoCo's own state, and eq. (5) as the analytic run has it."""
    mask = m.t > SETTLE_S
    meas = (m["N1_N"], m["N2_N"])
    rows = []
    for eqn, label in (("5", "5"), ("5-ext", "5-ext")):
        err = metrics.force_errors(p, metrics.eq5_on_mujoco_state(p, m, label), meas, mask)
        rows.append({"scenario": scenario, "equation": eqn, "against": "mujoco_state", **err})
        verdicts.append(_verdict(eqn, scenario, "N_rms_over_Ns", err["N_rms_over_Ns"], EQ5_RMS_TOL, "1"))
        verdicts.append(_verdict(eqn, scenario, "N_max_over_Ns", err["N_max_over_Ns"], EQ5_MAX_TOL, "1"))
    run_pred = (metrics.on_grid(a, "N1_N", m.t), metrics.on_grid(a, "N2_N", m.t))
    err = metrics.force_errors(p, run_pred, meas, mask)
    rows.append({"scenario": scenario, "equation": "5", "against": "analytic_run", **err})
    verdicts.append(_verdict("5", scenario, "N_rms_over_Ns_run", err["N_rms_over_Ns"], EQ5_RMS_TOL, "1"))
    return rows


def eq5_on_state_table(p: Params, m: RunResult) -> pd.DataFrame:
    """Eq. (5) and 5-ext evaluated on MuJoCo's own state, beside MuJoCo's measured N (for plots
    and recordings): columns t_s, Omegadot_rad_s2, N1_mujoco_N, N2_mujoco_N, N1_eq5_N, N2_eq5_N,
    N1_ext_N, N2_ext_N."""
    state = metrics.mujoco_state(m)
    N5 = metrics.eq5_on_mujoco_state(p, m, "5")
    Next = metrics.eq5_on_mujoco_state(p, m, "5-ext")
    return pd.DataFrame({"t_s": m.t, "Omegadot_rad_s2": state["Omegadot"], "N1_mujoco_N": m["N1_N"],
                         "N2_mujoco_N": m["N2_N"], "N1_eq5_N": N5[0], "N2_eq5_N": N5[1],
                         "N1_ext_N": Next[0], "N2_ext_N": Next[1]})


def _gyroscopic(scenario: str, m: RunResult, a: RunResult, c: RunResult) -> list[dict]:
    rows = []
    for metric, fn in (("Omega_rms_rad_s", lambda r: metrics.signal_rms(m, r, "Omega_rad_s")),
                       ("V_rms_m_s", lambda r: metrics.signal_rms(m, r, "V_m_s")),
                       ("traversal_time_error_s", lambda r: abs(metrics.traversal_time(r, r["x_m"][-1])
                                                                - metrics.traversal_time(m, m["x_m"][-1])))):
        va, vc = fn(a), fn(c)
        rows.append({"scenario": scenario, "metric": metric, "as_printed": va, "consistent": vc,
                     "closer": "consistent" if vc < va else "as_printed"})
    return rows


def _onset_verdicts(rows: list[dict]) -> list[dict]:
    out = []
    for r in rows:
        obs = r["mujoco_onset_VOmega"]
        where = (f"{r['family']} h={r['h_m']:g} f={r['f']:g} a={r['a_m']:g} R={r['radius_m']:g}")
        slip_obs = r["first_slip_VOmega"]
        for eqn, pred in (("8", r["eq8_slip_VOmega"]), ("8-ext", r["ext_slip_VOmega"])):
            q = boundaries.ratio(pred, slip_obs)
            if q is not None:
                out.append(_verdict(eqn, where, "onset_ratio", q, ONSET_RATIO_TOL, "1", abs(q - 1) <= ONSET_RATIO_TOL))
        # lift-off: MuJoCo's trusted inner-wheel load extrapolated to zero (its raw contact loss
        # comes after the wheel starts to slide, when its normal force is not physical)
        lift_obs = r["liftoff_extrapolated_VOmega"]
        if r["family"] == "liftoff":
            for eqn, key in (("5", "inner_N_err_eq5_over_Ns"), ("5-ext", "inner_N_err_ext_over_Ns")):
                if r[key] is not None:
                    out.append(_verdict(eqn, where, "inner_N_max_over_Ns", r[key], EQ5_MAX_TOL, "1"))
        if r["family"] == "liftoff" and lift_obs:
            for eqn, pred in (("13", r["eq13_liftoff_VOmega"]), ("13-ext", r["ext_liftoff_VOmega"])):
                q = boundaries.ratio(pred, lift_obs)
                if q is not None:
                    out.append(_verdict(eqn, where, "onset_ratio", q, ONSET_RATIO_TOL, "1",
                                        abs(q - 1) <= ONSET_RATIO_TOL))
        if obs is not None:
            same = r["mujoco_onset_kind"] == r["extended_onset_kind"]
            out.append(_verdict("8-ext", where, "first_onset_kind_matches", float(same), 0.0, "1", same))
    return out


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not np.isfinite(obj):
        return None if np.isnan(obj) else ("inf" if obj > 0 else "-inf")
    return obj
