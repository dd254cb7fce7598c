"""The determinate turn limit (analytic.turn_limit): exact cases, invariants, and its binding constraint."""

from __future__ import annotations

import math

import numpy as np
import pytest

from analytic.extended import normal_forces_ext, wheel_floor_forces
from analytic.turn_limit import first_saturation, turn_limit, turn_state
from robot.params import Params

# the root finder's tolerance (brentq xtol 1e-10 on V|Omega| of order 1) with margin for the
# round-off of the force balance
ROOT_RTOL = 1e-8


def test_centre_of_mass_on_the_axle_reduces_to_eq8():
    """a = 0, delta = 0: no yaw-moment demand (Fx1 = Fx2 = 0 in a steady turn), the wheels' loads sum
    to M g, so the turn holds until f (N1 + N2) = M V Omega: V|Omega| = f g exactly, eq. (8)'s
    boundary 2 f Ns / M with Ns = M g / 2 (hand value for f = 0.7: 0.7 * 9.81 = 6.867 m/s^2)."""
    p = Params().replace(a=0.0, delta=0.0, h=0.075)
    lim = turn_limit(p, 1.0)
    assert lim.VOmega == pytest.approx(6.867, rel=ROOT_RTOL)
    assert lim.binding == "lateral_capacity"
    assert lim.Fx1_N == pytest.approx(0.0, abs=1e-9) and lim.Fx2_N == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize(("h", "f", "R"), [(0.075, 0.7, 1.0), (0.075, 0.4, 0.5), (0.375, 0.7, 1.0), (0.5, 0.4, 2.0)])
def test_at_the_limit_the_binding_constraint_is_exactly_full(h, f, R):
    """At the limit the binding constraint's margin is zero and the others are not negative; just
    below it some split (each wheel's lateral capacity, scaled) keeps both wheels inside their circles."""
    p = Params().replace(h=h, f=f)
    lim = turn_limit(p, R)
    m = turn_state(p, R, lim.VOmega).margins()
    assert m[lim.binding] == pytest.approx(0.0, abs=1e-7)
    assert min(m.values()) >= -1e-7
    st = turn_state(p, R, lim.VOmega * (1 - 1e-3))
    c1, c2 = st.capacities
    share = c1 / (c1 + c2)
    for Fx, Fy, N in ((st.Fx1, share * st.Fy, st.N1), (st.Fx2, (1 - share) * st.Fy, st.N2)):
        assert math.hypot(Fx, Fy) < p.f * N


@pytest.mark.parametrize(("h", "f", "R"), [(0.075, 0.7, 1.0), (0.375, 0.4, 1.0), (0.5, 0.7, 0.5), (0.5, 1.0, 1.0)])
def test_limit_is_never_below_a_fixed_split(h, f, R):
    """The determinate limit is the best split's: no fixed split (equal, proportional) holds longer."""
    p = Params().replace(h=h, f=f, a=0.02 if f == 1.0 else 0.15)
    q = turn_limit(p, R).VOmega
    for split in ("equal", "proportional"):
        assert first_saturation(p, R, split=split).VOmega <= q * (1 + ROOT_RTOL)


def test_binding_constraint_by_height():
    """A low robot loses the lateral force as a whole; a tall one loses the inner wheel's traction
    first (its load, and with it its friction circle, falls while it must still brake)."""
    p = Params()
    assert turn_limit(p.replace(h=p.r), 1.0).binding == "lateral_capacity"
    tall = turn_limit(p.replace(h=0.5), 1.0)
    assert tall.binding == "inner_traction" and tall.wheel == 2 and tall.kind2 == "longitudinal"
    assert tall.c2_N == pytest.approx(0.0, abs=1e-6)


def test_forces_are_the_rigid_body_ones():
    """turn_state is the balance of analytic.extended (one implementation): the traction pair and the
    lateral total of a steady turn, checked by hand against l (Fx1 - Fx2) = a M a_y (Omegadot = 0)
    and Fx1 + Fx2 = -M a Omega^2."""
    p = Params()
    R, q = 1.0, 2.0
    st = turn_state(p, R, q)
    V = math.sqrt(q * R)
    Om = V / R
    ay = V * Om  # a_y of C1 in a steady turn: V Omega (+ a Omegadot = 0)
    assert p.l * (st.Fx1 - st.Fx2) == pytest.approx(p.a * p.M * ay, rel=1e-12)
    assert st.Fx1 + st.Fx2 == pytest.approx(-p.M * p.a * Om**2, rel=1e-12)
    assert st.Fy == pytest.approx(p.M * ay, rel=1e-12)
    N1, N2, _ = normal_forces_ext(p, V, Om, 0.0, 0.0)
    assert (st.N1, st.N2) == pytest.approx((float(N1), float(N2)))
    Fx1, _, Fx2, _ = wheel_floor_forces(p, V, Om, 0.0, 0.0, N1, N2)
    assert (st.Fx1, st.Fx2) == pytest.approx((float(Fx1), float(Fx2)))


def test_mirror_symmetry_of_the_margins():
    """The margins do not depend on which wheel is called inner: swapping N1, N2 and Fx1, Fx2 swaps
    nothing in the lateral capacity and keeps inner/outer traction."""
    p = Params()
    st = turn_state(p, 1.0, 2.0)
    from analytic.turn_limit import TurnState

    mirrored = TurnState(st.N2, st.N1, st.Fx2, st.Fx1, -st.Fy, st.f)
    assert mirrored.margins() == pytest.approx(st.margins())
    assert np.isfinite(list(st.margins().values())).all()
