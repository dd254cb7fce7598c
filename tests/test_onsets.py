"""The shared onset definitions (robot.onsets) on synthetic contact signals with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from robot.errors import UserError
from robot.onsets import DEFAULT, OnsetSettings, classify_direction, debounce, detect
from robot.params import Params

DT = 0.002  # s: the engines' 500 Hz log
COMPLIANCE = 2e-4  # m/s per N: a soft contact's creep (MuJoCo's lateral creep is 1.5e-4 to 3e-4)


def test_debounce_needs_minimum_duration():
    t = np.arange(0, 0.1, DT)
    x = np.ones_like(t)
    x[10] = 0.0  # a one-sample dip is not a lift-off
    x[30:40] = 0.0  # a 20 ms dip is
    state, ons, offs = debounce(t, x < 0.01, x > 0.05, 0.005)
    assert ons == [pytest.approx(t[30])] and offs == [pytest.approx(t[40])]
    assert not state[10] and state[30:40].all() and not state[41:].any()


@pytest.mark.parametrize(("long", "lat", "kind"), [(1.0, 0.0, "longitudinal"), (1.0, 0.4, "longitudinal"),
                                                   (1.0, 1.0, "combined"), (0.3, 1.0, "lateral"),
                                                   (-1.0, -0.1, "longitudinal"), (0.0, -2.0, "lateral")])
def test_classify_direction(long, lat, kind):
    assert classify_direction(long, lat) == kind


def _contact(p: Params, t, Fy, v_extra_long=None, v_extra_lat=None, c=COMPLIANCE, N=None):
    """Both wheels rolling with a lateral force Fy(t) each and the creep of a linear soft contact
    (v = c F), plus extra (sliding) velocity on wheel 2, whose force is then on its friction circle
    (utilisation 1, Coulomb)."""
    N = np.full_like(t, p.Ns) if N is None else N
    N = np.where(N > 0, N, 1e-9)  # a lost contact: no load (utilisation finite)
    zero = np.zeros_like(t)
    cols = {"t_s": t}
    for k in (1, 2):
        vlat = c * Fy + (v_extra_lat if (k == 2 and v_extra_lat is not None) else 0.0)
        vlong = c * 0.1 * Fy + (v_extra_long if (k == 2 and v_extra_long is not None) else 0.0)
        cols |= {f"N{k}_N": N.copy(), f"Fx{k}_N": 0.1 * Fy, f"Fy{k}_N": Fy + zero,
                 f"util{k}": np.hypot(0.1 * Fy, Fy) / (p.f * N), f"vslip_long{k}_m_s": vlong,
                 f"vslip_lat{k}_m_s": vlat}
    sliding = np.zeros(len(t), bool)
    for extra in (v_extra_long, v_extra_lat):
        if extra is not None:
            sliding |= np.asarray(extra) != 0
    cols["util2"] = np.where(sliding, 1.0, cols["util2"])
    return cols


def test_creep_at_the_full_friction_budget_is_not_sliding(paper):
    """A contact that creeps in proportion to its force, up to its whole budget f N, never slides."""
    t = np.arange(0, 2.0, DT)
    Fy = paper.f * paper.Ns * np.linspace(0.1, 0.99, len(t))
    found = detect(paper, _contact(paper, t, Fy))
    assert not [e for e in found.events if e.kind == "sliding_onset"]
    assert found.creep["wheel1_lat_m_s_per_N"] == pytest.approx(COMPLIANCE, rel=1e-9)


def test_a_slide_below_a_soft_contacts_creep_budget_is_creep(paper):
    """The threshold follows the contact's own creep: 5 cm/s is sliding on the stiff contact (its
    creep at the full budget is 2.7 mm/s) but creep on one 10 times softer."""
    t = np.arange(0, 2.0, DT)
    Fy = np.full_like(t, 0.5 * paper.f * paper.Ns)
    slide = np.where(t >= 1.0, 0.05, 0.0)
    hits = [detect(paper, _contact(paper, t, Fy, v_extra_long=slide, c=c)).first("sliding_onset")
            for c in (COMPLIANCE, 10 * COMPLIANCE)]
    assert hits[0] is not None and hits[1] is None


@pytest.mark.parametrize("softer", [1.0, 5.0])
def test_threshold_follows_the_contacts_own_creep(paper, softer):
    """A five times softer contact creeps five times faster and still shows no false onset; a slide
    of 0.5 m/s along wheel 2's rolling direction from t = 1 s is found at 1 s, longitudinal."""
    t = np.arange(0, 2.0, DT)
    Fy = np.full_like(t, 0.5 * paper.f * paper.Ns)
    slide = np.where(t >= 1.0, 0.5, 0.0)
    found = detect(paper, _contact(paper, t, Fy, v_extra_long=slide, c=softer * COMPLIANCE))
    onsets = [e for e in found.events if e.kind == "sliding_onset"]
    assert len(onsets) == 1 and onsets[0].t_s == pytest.approx(1.0, abs=DT), found.events
    assert onsets[0].data["wheel"] == 2 and onsets[0].data["kind"] == "longitudinal"
    assert onsets[0].data["criterion"] == "slip_over_creep_longitudinal"


def test_kind_from_the_sliding_velocity_not_the_creep(paper):
    """A wheel that already creeps sideways near its friction limit (no rolling rows: the creep is
    not measurable, only the speed floor applies) and then slides along its rolling direction
    slides longitudinally (the creep before the onset is taken off); creep inside the friction
    circle is never sliding."""
    t = np.arange(0, 2.0, DT)
    Fy = np.full_like(t, 0.9 * paper.f * paper.Ns)
    slide = np.where(t >= 1.0, 0.3 * (t - 1.0) + 0.01, 0.0)
    found = detect(paper, _contact(paper, t, Fy, v_extra_long=slide))
    e = found.first("sliding_onset")
    assert e is not None and e.data["kind"] == "longitudinal" and e.data["wheel"] == 2


def test_a_chattering_contact_is_not_a_liftoff(paper):
    """Contact lost for 3 rows (6 ms) is not a lift-off; lost for 50 ms it is, once, with touchdown."""
    t = np.arange(0, 1.0, DT)
    N = np.full_like(t, paper.Ns)
    N[100:103] = 0.0
    N[300:325] = 0.0
    cols = _contact(paper, t, np.full_like(t, 1.0), N=N)
    found = detect(paper, cols)
    lifts = [e for e in found.events if e.kind == "liftoff"]
    downs = [e for e in found.events if e.kind == "touchdown"]
    assert [e.t_s for e in lifts if e.data["wheel"] == 2] == [pytest.approx(t[300])]
    assert [e.t_s for e in downs if e.data["wheel"] == 2] == [pytest.approx(t[325])]


def test_saturation_carries_the_lateral_share(paper):
    t = np.arange(0, 1.0, DT)
    Fy = np.full_like(t, 0.3 * paper.f * paper.Ns)
    cols = _contact(paper, t, Fy)
    cols["util2"] = np.where(t >= 0.5, 1.0, cols["util2"])
    cols["Fy2_N"] = np.where(t >= 0.5, 2.0, cols["Fy2_N"])
    cols["Fy1_N"] = np.where(t >= 0.5, 6.0, cols["Fy1_N"])
    e = detect(paper, cols).first("saturation")
    assert e.t_s == pytest.approx(0.5, abs=DT) and e.data["wheel"] == 2
    assert e.data["lateral_share"] == pytest.approx(0.25) and e.data["solver_dependent"] is True


def test_settings_validation():
    assert DEFAULT.replace(creep_factor=5.0).creep_factor == 5.0
    with pytest.raises(UserError, match="unknown onset setting"):
        DEFAULT.replace(creep_facto=5.0)
    with pytest.raises(UserError, match="must be a finite number > 0"):
        OnsetSettings(sustain_s=0.0)
    with pytest.raises(UserError, match="lift_off_frac < lift_on_frac"):
        OnsetSettings(lift_off_frac=0.1, lift_on_frac=0.05)
