"""Outcomes of questions across engines (compare.outcomes) and the ramp answers that feed them
(compare.verdicts), on constructed answers and constructed ramp entries with known outcomes."""

from __future__ import annotations

import dataclasses

import pytest

from compare import verdicts
from compare.inner_wheel import InnerWheel
from compare.observed import Observation
from compare.outcomes import OUTCOMES, EngineAnswer, counts, judged, outcome_of, questions
from compare.resolution import LOAD_UNIT, ONSET_UNIT, Component, Tolerance, combine, component
from compare.rows import EngineEntry, RampPredictions
from compare.tolerances import SPEED_UNIT, agreement_bound, engines_agree

CROSS = Tolerance(2e-4, "1", "the largest component", (Component("straight V", 1e-3, SPEED_UNIT, "constructed"),
                                                       Component("static N1", 1e-5, LOAD_UNIT, "constructed")))


def _agree(a, b):
    return engines_agree(a, b, CROSS, ONSET_UNIT)


@pytest.mark.parametrize(("answers", "outcome"), [
    ({"mujoco": judged(1.001, 0.01, True), "drake": judged(1.002, 0.01, True)}, "holds"),
    ({"mujoco": judged(1.30, 0.01, False), "drake": judged(1.301, 0.01, False)}, "fails"),
    ({"mujoco": judged(1.005, 0.01, True), "drake": judged(1.02, 0.01, False)}, "engines_disagree"),
    ({"mujoco": judged(1.30, 0.01, False), "drake": judged(1.50, 0.01, False)}, "engines_disagree"),
    ({"mujoco": EngineAnswer("preempted", margin=0.94), "drake": EngineAnswer("preempted", margin=0.95)},
     "preempted"),
    ({"mujoco": EngineAnswer("censored"), "drake": EngineAnswer("censored")}, "censored"),
    ({"mujoco": EngineAnswer("preempted"), "drake": judged(1.0, 0.01, True)}, "engines_disagree"),
    ({"mujoco": judged(1.30, 0.01, False)}, "fails"),
])
def test_outcome_across_engines(answers, outcome):
    assert outcome_of(answers, _agree)[0] == outcome


def test_agreement_bound_is_converted_to_the_verdicts_unit():
    """A speed difference dV / V is 2 dV / V in V |Omega| on a circle; loads stay fractions of Ns;
    an exact verdict has no slack."""
    assert agreement_bound(CROSS, ONSET_UNIT) == pytest.approx(2e-3)
    assert agreement_bound(CROSS, "1 (of Ns)") == pytest.approx(1e-5)
    assert agreement_bound(CROSS, "1 (1 = yes)") == 0.0


def test_combine_refuses_a_component_in_another_unit_or_not_measured():
    ok = component("detector: circle margin halved or doubled", 0.002, "this run")
    assert combine([ok, ok]).value == pytest.approx(0.004)
    with pytest.raises(ValueError, match="not measured in"):
        combine([ok, ok.replace(unit=SPEED_UNIT)])
    with pytest.raises(ValueError, match="not measured in"):
        combine([ok.replace(measured=False)])


def test_questions_count_every_outcome():
    qs = questions({("8", "onset_ratio", "a", ONSET_UNIT): {"mujoco": judged(1.3, 0.01, False)},
                    ("13", "onset_ratio", "a", ONSET_UNIT): {"mujoco": EngineAnswer("preempted")}},
                   lambda a, b, unit: True)
    assert counts(qs) == {o: {"fails": 1, "preempted": 1}.get(o, 0) for o in OUTCOMES}
    assert qs[1].to_dict()["engines"]["mujoco"]["passed"] is None


def _row(**kw):
    """A lift-off ramp's predictions (V |Omega| in m/s^2), constructed."""
    row = dict(h_m=0.5, f=1.0, a_m=0.02, radius_m=1.0, eq8_slip_VOmega=9.0, eq13_liftoff_VOmega=3.6,
               ext_liftoff_VOmega=3.5, limit_VOmega=3.0, limit_binding="inner_traction", limit_wheel=2,
               limit_kind1=None, limit_kind2="longitudinal", equal_split_VOmega=None, equal_split_wheel=None,
               proportional_split_VOmega=None, proportional_split_wheel=None, ramp_VOmega_start=1.8,
               ramp_VOmega_end=3.96, ramp_dVdt_m_s2=0.05, ramp_duration_s=10.0)
    return RampPredictions(**{**row, **kw})


COMMON = [component("ramp: ramp rate times 2", 0.005, "constructed")]
_INNER = {f.name for f in dataclasses.fields(InnerWheel)}


def _entry(**kw):
    """An engine's entry, constructed (keys of `Observation` and `InnerWheel`), with its tolerances
    (`COMMON` as every tolerance's common component)."""
    obs = dict(sliding_onset_margin_spread=0.001, sliding_onset_sustain_spread=0.0, sliding_onset_log_rate_move=0.0005,
               observed_until_VOmega=3.3)
    obs.update({k: v for k, v in kw.items() if k not in _INNER})
    e = EngineEntry(Observation(**obs), InnerWheel(**{k: v for k, v in kw.items() if k in _INNER}))
    common = {name: COMMON for name in verdicts.COMMON_TOLERANCES}
    return e.replace(tolerances=verdicts.ramp_tolerances(e, common))


def _answers(row, entry):
    answers = verdicts.sliding_answers(row, entry, "case", "mujoco", "here")
    return {c: a["mujoco"] for (c, *_), a in answers.items()}


def test_a_ramp_without_onset_is_censored_and_fails_a_limit_it_passed():
    """The ramp ran to 1.1 x the limit without an onset: the limit fails (the robot held the turn
    beyond it), eq. (8)'s prediction lies beyond the ramp's end: censored, not a missing row."""
    got = _answers(_row(), _entry())
    assert got["turn-limit"].status == "fails" and got["turn-limit"].value == pytest.approx(3.0 / 3.3)
    assert got["8"].status == "censored" and "3.3" in got["8"].detail


def test_sliding_criteria_are_preempted_by_a_real_liftoff():
    got = _answers(_row(), _entry(sliding_onset_kind="liftoff", liftoff_VOmega=2.9, liftoff_wheel=2))
    assert got["turn-limit"].status == "preempted" and got["turn-limit"].margin == pytest.approx(2.9 / 3.0)


def test_an_onset_judges_with_its_measured_tolerance():
    got = _answers(_row(), _entry(sliding_onset_VOmega=3.01, sliding_onset_kind="longitudinal",
                                  sliding_onset_criterion="traction"))
    tol = 0.001 + 0.0005 + 0.005
    assert got["turn-limit"].status == "holds" and got["turn-limit"].tolerance == pytest.approx(tol)
    assert got["8"].status == "fails" and got["8"].value == pytest.approx(9.0 / 3.01)


def test_eq13_is_preempted_where_the_robot_slid_first():
    """No eq. (13) question holds on a ramp where the robot slid first: both the detected and the
    extrapolated lift-off are preempted, with the margin sliding onset / predicted lift-off."""
    row = _row()
    e = _entry(sliding_onset_VOmega=3.0, sliding_onset_kind="longitudinal", sliding_onset_criterion="traction",
               liftoff_extrapolated_VOmega=3.55, liftoff_fit_spread=0.0, liftoff_margin_spread=0.0)
    answers = verdicts.liftoff_answers(row, e, "case", "mujoco", "here", combine([], LOAD_UNIT))
    got = {(c, m): a["mujoco"] for (c, m, *_), a in answers.items()}
    for key in (("13", "onset_ratio"), ("13", "onset_ratio_extrapolated"), ("13-ext", "onset_ratio")):
        assert got[key].status == "preempted"
    assert got[("13", "onset_ratio")].margin == pytest.approx(3.0 / 3.6)


def test_eq13_is_judged_where_a_wheel_really_lifted_first():
    row = _row()
    e = _entry(sliding_onset_kind="liftoff", liftoff_VOmega=3.58, liftoff_wheel=2, liftoff_detected_VOmega=3.58,
               liftoff_detected_sustain_spread=0.001)
    answers = verdicts.liftoff_answers(row, e, "case", "mujoco", "here", combine([], LOAD_UNIT))
    got = answers[("13", "onset_ratio", "case", ONSET_UNIT)]["mujoco"]
    assert got.status == "holds" and got.value == pytest.approx(3.6 / 3.58) and got.tolerance == pytest.approx(0.006)
