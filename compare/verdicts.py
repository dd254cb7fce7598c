"""The study's answers: each paper equation (and our extended criteria) against each engine's
observation, with its measured tolerance (`compare.outcomes.EngineAnswer`), and the questions with
their outcomes across the engines (`compare.outcomes.Question`).

`Answers` maps (criterion, metric, case, unit) to {engine: answer}. A verdict row (`VerdictRow`;
summary.json ``verdicts``, one per engine answer that has a value): ``{equation, engine, scenario,
metric, value, tolerance, tolerance_name, unit, passed, status}``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import pandas as pd

from compare import boundaries, metrics, outcomes, resolution, variants
from compare.metrics import ForceErrors, TrajectoryMetrics
from compare.observed import Observation
from compare.outcomes import EngineAnswer, judged
from compare.resolution import LOAD_UNIT, ONSET_UNIT, Component, Tolerance
from compare.rows import EngineEntry, RampPredictions, RampRow, RampTolerances
from compare.tolerances import engines_agree
from robot.params import Params
from robot.records import Record
from robot.results import RunResult
from robot.scenarios import get

ENGINES = ("mujoco", "drake")  # the engines whose answers are compared (outcomes across them)
EQ5_SCENARIOS = ("step-steer", "s-curve")
SETTLE_S = 0.1  # s: rows before this are left out of the eq. (5) metrics (the start transient)
Answers = dict[tuple[str, str, str, str], dict[str, EngineAnswer]]
Tolerances = Mapping[str, Tolerance]  # summary.json ``tolerances`` by name (compare.study.measured_tolerances)


@dataclass(frozen=True)
class Eq5Row(Record):
    """Eq. (5) or 5-ext on one scenario run of one engine (``tables/eq5``), ``against`` the engine's
    own state or the analytic run."""

    scenario: str
    engine: str
    equation: str
    against: str
    errors: ForceErrors

    def to_dict(self) -> dict:
        return {"scenario": self.scenario, "engine": self.engine, "equation": self.equation, "against": self.against,
                **self.errors.to_dict()}


@dataclass(frozen=True)
class GyroRow(Record):
    """Eq. (3)'s two readings against MuJoCo on one metric of one scenario (summary.json
    ``gyroscopic``): each reading's error and the ``closer`` one."""

    scenario: str
    metric: str
    as_printed: float
    consistent: float
    closer: str


@dataclass(frozen=True)
class TrajectoryRow(Record):
    """The analytic runs' trajectories against MuJoCo's on one scenario (summary.json ``trajectory``)."""

    scenario: str
    analytic: TrajectoryMetrics
    consistent: TrajectoryMetrics

    def to_dict(self) -> dict:
        return {"scenario": self.scenario, "analytic_vs_mujoco": self.analytic.to_dict(),
                "analytic-consistent_vs_mujoco": self.consistent.to_dict()}


@dataclass(frozen=True)
class VerdictRow(Record):
    """One engine's answer with a measured value (summary.json ``verdicts``)."""

    equation: str
    engine: str
    scenario: str
    metric: str
    value: float
    tolerance: float | None
    tolerance_name: str
    unit: str
    passed: bool | None
    status: str


@dataclass(frozen=True)
class ScenarioChecks(Record):
    """The scenario runs' checks (`scenario_checks`): the answers, the ``eq5`` rows and per-engine
    series (``eq5_series``: {(scenario, engine): table}), the ``gyroscopic`` and ``trajectory`` rows."""

    answers: Answers
    eq5_rows: tuple[Eq5Row, ...]
    eq5_series: Mapping[tuple[str, str], pd.DataFrame]
    gyroscopic: tuple[GyroRow, ...]
    trajectory: tuple[TrajectoryRow, ...]


def scenario_checks(p: Params, by: Mapping[tuple[str, str], RunResult], tolerances: Tolerances) -> ScenarioChecks:
    """Eq. (5) and 5-ext on each engine's own state, and eq. (3)'s two readings against MuJoCo, on
    the scenario runs `by` ({(scenario, model): RunResult}): the verdicts, the ``eq5`` rows and
    per-engine series, the ``gyroscopic`` and ``trajectory`` rows."""
    parts: list[Answers] = []
    gyro, trajectory, eq5_rows, eq5_series = [], [], [], {}
    for scenario in EQ5_SCENARIOS:
        a, c = by.get((scenario, "analytic")), by.get((scenario, "analytic-consistent"))
        if a is None or c is None:
            continue
        for engine in ENGINES:
            m = by.get((scenario, engine))
            if m is not None:
                rows, found = _eq5(p, scenario, m, a, engine, tolerances)
                eq5_rows += rows
                parts.append(found)
                eq5_series[(scenario, engine)] = eq5_on_state_table(p, m)
        m = by.get((scenario, "mujoco"))
        if m is None:
            continue
        x_stop = get(scenario, p).x_stop
        gyro += _gyroscopic(scenario, m, a, c, x_stop)
        trajectory.append(TrajectoryRow(scenario, metrics.trajectory_metrics(m, a, x_stop),
                                        metrics.trajectory_metrics(m, c, x_stop)))
    return ScenarioChecks(merged(*parts), tuple(eq5_rows), eq5_series, tuple(gyro), tuple(trajectory))


def _add(answers: Answers, criterion: str, metric: str, case: str, unit: str, engine: str,
         answer: EngineAnswer) -> None:
    answers.setdefault((criterion, metric, case, unit), {})[engine] = answer


def merged(*parts: Answers) -> Answers:
    """One `Answers` of several: each question's engines' answers joined."""
    out: Answers = {}
    for part in parts:
        for key, by in part.items():
            out.setdefault(key, {}).update(by)
    return out


def verdict_rows(answers: Answers) -> list[VerdictRow]:
    """summary.json ``verdicts``: one row per engine answer with a measured value."""
    return [VerdictRow(c, engine, case, metric, a.value, a.tolerance, a.tolerance_name, unit, a.passed, a.status)
            for (c, metric, case, unit), by in answers.items() for engine, a in by.items() if a.value is not None]


def questions(answers: Answers, cross: Tolerance | None) -> list[outcomes.Question]:
    """The questions with their outcomes; engines agree within the measured cross-engine bound."""
    return outcomes.questions(answers, lambda a, b, unit: engines_agree(a, b, cross, unit))


def _eq5(p: Params, scenario: str, m: RunResult, a: RunResult, engine: str,
         tolerances: Tolerances) -> tuple[list[Eq5Row], Answers]:
    """Eq. (5) and 5-ext on the engine's own state, and eq. (5) as the analytic run has it; the
    tolerances are the measured ``eq5_rms`` and ``eq5_max``."""
    mask = m.t > SETTLE_S
    meas = (m["N1_N"], m["N2_N"])
    rms, mx = tolerances[f"eq5_rms_{engine}"].value, tolerances[f"eq5_max_{engine}"].value
    rows, answers = [], {}
    for eqn, label in (("5", "5"), ("5-ext", "5-ext")):
        err = metrics.force_errors(p, metrics.eq5_on_engine_state(p, m, label), meas, mask)
        rows.append(Eq5Row(scenario, engine, eqn, "engine_state", err))
        _add(answers, eqn, "N_rms_over_Ns", scenario, LOAD_UNIT, engine,
            judged(err.N_rms_over_Ns, rms, tolerance_name=f"eq5_rms_{engine}"))
        _add(answers, eqn, "N_max_over_Ns", scenario, LOAD_UNIT, engine,
            judged(err.N_max_over_Ns, mx, tolerance_name=f"eq5_max_{engine}"))
    run_pred = (metrics.on_grid(a, "N1_N", m.t), metrics.on_grid(a, "N2_N", m.t))
    err = metrics.force_errors(p, run_pred, meas, mask)
    rows.append(Eq5Row(scenario, engine, "5", "analytic_run", err))
    _add(answers, "5", "N_rms_over_Ns_run", scenario, LOAD_UNIT, engine,
         judged(err.N_rms_over_Ns, rms, tolerance_name=f"eq5_rms_{engine}"))
    return rows, answers


def eq5_on_state_table(p: Params, m: RunResult) -> pd.DataFrame:
    """Eq. (5) and 5-ext evaluated on an engine's own state, beside the engine's measured N (for
    plots and recordings): columns t_s, Omegadot_rad_s2, N1_<engine>_N, N2_<engine>_N (engine:
    ``m.model``, "mujoco" or "drake"), N1_eq5_N, N2_eq5_N, N1_ext_N, N2_ext_N."""
    state = metrics.engine_state(m)
    N5 = metrics.eq5_on_engine_state(p, m, "5")
    Next = metrics.eq5_on_engine_state(p, m, "5-ext")
    return pd.DataFrame({"t_s": m.t, "Omegadot_rad_s2": state.Omegadot, f"N1_{m.model}_N": m["N1_N"],
                         f"N2_{m.model}_N": m["N2_N"], "N1_eq5_N": N5[0], "N2_eq5_N": N5[1],
                         "N1_ext_N": Next[0], "N2_ext_N": Next[1]})


def _gyroscopic(scenario: str, m: RunResult, a: RunResult, c: RunResult, x_stop: float | None) -> list[GyroRow]:
    rows = []
    checks = [("Omega_rms_rad_s", lambda r: metrics.signal_rms(m, r, "Omega_rad_s")),
              ("V_rms_m_s", lambda r: metrics.signal_rms(m, r, "V_m_s"))]
    if x_stop is not None:
        checks.append(("traversal_time_error_s", lambda r: abs(metrics.traversal_time(r, x_stop)
                                                               - metrics.traversal_time(m, x_stop))))
        checks.append(("mean_abs_Delta_error_m", lambda r: abs(metrics.mean_abs_delta(r) - metrics.mean_abs_delta(m))))
    for metric, fn in checks:
        va, vc = fn(a), fn(c)
        rows.append(GyroRow(scenario, metric, va, vc, "consistent" if vc < va else "as_printed"))
    return rows


COMMON_TOLERANCES = ("onset", "liftoff_detected", "liftoff_extrapolation")  # per verdict engine, by name


def ramp_tolerances(entry: EngineEntry, common: Mapping[str, Sequence[Component]]) -> RampTolerances:
    """One engine's tolerances on one ramp (relative V |Omega|, by `compare.resolution.combine`):
    each onset's own components, measured on this run, and the engine's `common` ones (contact
    variants, ramp rate; by tolerance name, `COMMON_TOLERANCES`). The sliding onset's own: the
    detector's circle margin and sustain time halved or doubled and the log rate halved; the
    detected lift-off's: its sustain time halved or doubled; the extrapolated lift-off's: the fit
    window halved or doubled and the trusted margin doubled."""
    o, inner = entry.obs, entry.inner
    own = [resolution.component("detector: circle margin halved or doubled", o.sliding_onset_margin_spread or 0.0,
                                "this run"),
           resolution.component("detector: sustain time halved or doubled", o.sliding_onset_sustain_spread or 0.0,
                                "this run"),
           resolution.component("pipeline: log rate halved", o.sliding_onset_log_rate_move or 0.0, "this run")]
    onset = resolution.combine((own if o.slid_first else []) + list(common.get("onset", ())))
    detected = extrapolated = None
    if o.liftoff_detected_VOmega is not None:
        detected = resolution.combine([resolution.component(
            "detector: lift-off sustain time halved or doubled", o.liftoff_detected_sustain_spread or 0.0,
            "this run"), *common.get("liftoff_detected", ())])
    if inner.liftoff_extrapolated_VOmega is not None:
        extrapolated = resolution.combine([
            resolution.component("fit window halved or doubled", inner.liftoff_fit_spread, "this run"),
            resolution.component("trusted margin doubled", inner.liftoff_margin_spread, "this run"),
            *common.get("liftoff_extrapolation", ())])
    return RampTolerances(onset, detected, extrapolated)


def _entering(family: str, components: Sequence[Component]) -> list[Component]:
    """The common components that enter a ramp of `family`: on a family without a ramp rate
    (`boundaries.RATE_FAMILIES`), not the rate variants' (measured on other manoeuvres)."""
    rate_names = {v.component_name for v in variants.RATES}
    return [c for c in components if family in boundaries.RATE_FAMILIES or c.name not in rate_names]


def with_tolerances(rows: Sequence[RampRow], tolerances: Tolerances) -> list[RampRow]:
    """The rows with each verdict engine's entry carrying its measured tolerances (`ramp_tolerances`,
    with the engine's common components ``<name>_<engine>`` of `tolerances`)."""
    out = []
    for r in rows:
        engines = dict(r.engines)
        for engine in set(engines) & set(boundaries.VERDICT_ENGINES):
            common = {n: _entering(r.family, tolerances[f"{n}_{engine}"].components) for n in COMMON_TOLERANCES}
            engines[engine] = engines[engine].replace(tolerances=ramp_tolerances(engines[engine], common))
        out.append(r.replace(engines=engines))
    return out


def ramp_answers(rows: Sequence[RampRow], tolerances: Tolerances) -> Answers:
    """Per ramp and verdict engine (rows from `with_tolerances`): eq. (8) and the determinate limit
    against the sliding onset, the limit's binding constraint against the observed mode, and on the
    lift-off family eq. (5), 5-ext on the inner wheel's trusted load and eqs. (13), 13-ext against a
    real lift-off and the extrapolated one."""
    parts: list[Answers] = []
    for i, r in enumerate(rows):
        for engine, e in r.engines.items():
            if engine not in boundaries.VERDICT_ENGINES:
                continue
            at = f"boundaries[{i}].engines.{engine}"
            parts.append(sliding_answers(r.pred, e, r.label, engine, at))
            match = boundaries.binding_matches(r.pred, e.obs)
            if match is not None:
                o = e.obs
                why = "" if match else (f"observed {o.sliding_onset_criterion} (wheel {o.sliding_onset_wheel}), "
                                        f"predicted {r.pred.limit_binding}")
                parts.append({("turn-limit", "binding_matches", r.label, "1 (1 = yes)"):
                              {engine: judged(float(match), 0.0, match, why, "exact")}})
            if r.family in boundaries.LIFTOFF_FAMILIES:
                parts.append(liftoff_answers(r.pred, e, r.label, engine, at, tolerances[f"eq5_max_{engine}"]))
    return merged(*parts)


def onset_status(pred: float, obs: float | None, until: float, lifted_first: bool, tol: float) -> str:
    """The status of a predicted sliding onset `pred` (V |Omega|) against the observed one `obs`:
    preempted where a wheel really lifted first, holds or fails by the ratio's distance from 1
    against `tol`; without an onset, fails where the robot held the turn beyond the prediction up to
    the ramp's end `until`, else censored."""
    if lifted_first:
        return "preempted"
    if obs is not None:
        return "holds" if abs(pred / obs - 1) <= tol else "fails"
    return "fails" if pred / until < 1 - tol else "censored"


def sliding_answers(pred: RampPredictions, e: EngineEntry, case: str, engine: str, at: str) -> Answers:
    """Eq. (8) and the determinate limit against the engine's sliding onset (`e` with its tolerances;
    `at`: where its tolerance is written)."""
    answers: Answers = {}
    o: Observation = e.obs
    obs, until = o.sliding_onset_VOmega, o.observed_until_VOmega
    tol = e.tolerances.onset.value
    for eqn, q in (("8", pred.eq8_slip_VOmega), ("turn-limit", pred.limit_VOmega)):
        if q is None:
            continue
        status = onset_status(q, obs, until, o.lifted_first, tol)
        if status == "preempted":
            ans = EngineAnswer("preempted", detail=f"wheel {o.liftoff_wheel} lost its contact at V|Omega| = "
                               f"{o.liftoff_VOmega:.4g} m/s^2 before any wheel slid", margin=o.liftoff_VOmega / q)
        elif obs is not None:
            ans = judged(q / obs, tol, status == "holds", f"slid ({o.sliding_onset_criterion}) at "
                         f"V|Omega| = {obs:.4g} m/s^2", f"{at}.onset_tolerance")
        elif status == "fails":  # the robot held the turn beyond the prediction
            ans = judged(q / until, tol, False, f"held the turn without sliding up to V|Omega| = {until:.4g} "
                         f"m/s^2, where the ramp ended (the ratio is an upper bound)", f"{at}.onset_tolerance")
        else:
            ans = EngineAnswer("censored", detail=f"the ramp ended at V|Omega| = {until:.4g} m/s^2 without a sliding "
                               f"onset, before the predicted {q:.4g} m/s^2")
        _add(answers, eqn, "onset_ratio", case, ONSET_UNIT, engine, ans)
    return answers


def liftoff_answers(pred: RampPredictions, e: EngineEntry, case: str, engine: str, at: str,
                    eq5_max: Tolerance) -> Answers:
    """Eq. (5) and 5-ext on the inner wheel's trusted load; eqs. (13) and 13-ext against a real
    lift-off and the extrapolated one, preempted where the robot slid first."""
    o, inner, tols = e.obs, e.inner, e.tolerances
    answers: Answers = {}
    for eqn, err in (("5", inner.inner_N_err_eq5_over_Ns), ("5-ext", inner.inner_N_err_ext_over_Ns)):
        if err is not None:
            _add(answers, eqn, "inner_N_max_over_Ns", case, LOAD_UNIT, engine,
                judged(err, eq5_max.value, tolerance_name=f"eq5_max_{engine}"))
    slide = o.sliding_onset_VOmega if o.slid_first else None
    for metric, obs, tol, tol_key in (
            ("onset_ratio", o.liftoff_VOmega, tols.liftoff_detected, "liftoff_detected_tolerance"),
            ("onset_ratio_extrapolated", inner.liftoff_extrapolated_VOmega, tols.liftoff_extrapolation,
             "liftoff_extrapolation_tolerance")):
        for eqn, q in (("13", pred.eq13_liftoff_VOmega), ("13-ext", pred.ext_liftoff_VOmega)):
            if q is None:
                continue
            if slide is not None:
                extra = f"; the trusted load extrapolates to zero at {obs:.4g} m/s^2" if obs is not None else ""
                ans = EngineAnswer("preempted", detail=f"the robot slid ({o.sliding_onset_criterion}) at "
                                   f"V|Omega| = {slide:.4g} m/s^2, {slide / q:.3f}x the predicted lift-off{extra}",
                                   margin=slide / q)
            elif obs is not None and tol is not None:
                ans = judged(q / obs, tol.value, abs(q / obs - 1) <= tol.value, f"lift-off at V|Omega| = {obs:.4g} "
                             "m/s^2", f"{at}.{tol_key}")
            else:
                ans = EngineAnswer("censored", detail=f"the ramp ended at V|Omega| = {o.observed_until_VOmega:.4g} "
                                   "m/s^2 without a lift-off or a sliding onset")
            _add(answers, eqn, metric, case, ONSET_UNIT, engine, ans)
    return answers
