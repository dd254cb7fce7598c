"""Eqs. (5)-(8), (12), (13) and the instantaneous solve of eqs. (3)-(5)."""

import numpy as np
import pytest

from analytic import dynamics
from analytic import equations as eq

EXACT_TOL = 1e-9  # relative: closed forms evaluated two ways, only rounding error


def test_printed_eq5_agrees_where_defined(paper):
    rng = np.random.default_rng(5)
    V = rng.uniform(0.01, 5.0, 200)  # the printed form is defined for Omega != 0 and (correct) for V > 0
    Om = rng.uniform(-3, 3, 200)
    Omd = rng.uniform(-10, 10, 200)
    for p in (paper, paper.replace(h=0.375)):
        np.testing.assert_allclose(eq.normal_forces_printed(p, V, Om, Omd), eq.normal_forces(p, V, Om, Omd),
                                   rtol=EXACT_TOL)


def test_printed_eq5_wrong_for_reversing_and_undefined_at_zero_yaw_rate(paper):
    N1, N2 = eq.normal_forces(paper, -1.0, 1.0, 0.0)
    P1, P2 = eq.normal_forces_printed(paper, -1.0, 1.0, 0.0)
    # reversing and turning left: C1 accelerates to the right, so the left wheel 2 is loaded ...
    assert N2 > paper.Ns > N1
    # ... but cos(beta) >= 0 in the printed bracket loads wheel 1: the erratum of docs/model.md
    assert P1 == pytest.approx(N2) and P2 == pytest.approx(N1)
    assert np.isnan(eq.normal_forces_printed(paper, 1.0, 0.0, 0.0)[0])
    # the reformulation is finite everywhere, incl. V = 0, Omega = 0 and V < 0
    for V, Om in ((0.0, 0.0), (0.0, 2.0), (1.0, 0.0), (-2.0, -1.0)):
        assert np.all(np.isfinite(eq.normal_forces(paper, V, Om, 0.3)))


def test_boundaries_12_13_against_the_models_own_normal_forces(paper):
    for h in (paper.r, 0.375, 0.5):
        p = paper.replace(h=h)
        VOm = eq.liftoff_boundary_VOmega_eq13(p)
        for V in (0.5, 1.0, 3.0):
            Om = VOm / V
            N1, N2 = eq.normal_forces(p, V, Om, 0.0)  # steady turn, Omegadot = 0
            assert N2 == pytest.approx(0.0, abs=1e-9 * p.Ns)  # the inner wheel is just unloaded
            assert eq.liftoff_lhs_eq13(p, V, Om) == pytest.approx(p.Ns, rel=EXACT_TOL)
            assert eq.normal_forces(p, V, 1.01 * Om, 0.0)[1] < 0 < eq.normal_forces(p, V, 0.99 * Om, 0.0)[1]


def test_paper_fig6_claims(paper):
    """With the paper's f, lateral slip (eq. 8) comes before lift-off (eq. 13) for h = r, and
    lift-off comes first for h = 0.375 m (the paper's statement under Fig. 6)."""
    slip = eq.slip_boundary_VOmega_eq8(paper)
    assert slip < eq.liftoff_boundary_VOmega_eq13(paper)
    assert eq.liftoff_boundary_VOmega_eq13(paper.replace(h=0.375)) < slip
    # on the slip boundary the eq. (8) margin is exactly 1
    N1, N2 = eq.normal_forces(paper, 2.0, slip / 2.0, 0.0)
    assert eq.slip_margin_eq8(paper, 2.0, slip / 2.0, 0.0, N1, N2) == pytest.approx(1.0, rel=EXACT_TOL)


def test_statics_and_straight_motion(paper):
    for V in (0.0, 0.7, 4.0):
        sol = dynamics.solve(paper, V, 0.0, 1.0, 1.0, np.sign(V), np.sign(V))
        assert sol.N1 == pytest.approx(paper.Ns) and sol.N2 == pytest.approx(paper.Ns)
        assert sol.Omegadot == pytest.approx(0.0, abs=1e-12)


def test_coupled_solve_is_consistent(paper):
    """The solved Omegadot, N and Mfr satisfy eqs. (3), (4), (5) simultaneously."""
    for p in (paper.replace(delta=0.02), paper.replace(delta=0.02, gyroscopic="consistent")):
        V, Om, i1, i2 = 2.0, 0.8, 3.0, -1.0
        s = dynamics.solve(p, V, Om, i1, i2, 1.0, 1.0)
        N1, N2 = eq.normal_forces(p, V, Om, s.Omegadot)
        assert (s.N1, s.N2) == pytest.approx((N1, N2), rel=EXACT_TOL)
        assert s.Mfr1 == pytest.approx(-p.delta * N1) and s.Mfr2 == pytest.approx(-p.delta * N2)
        F, T = eq.drive_terms(p, V, Om, i1, i2)
        assert p.m * s.Vdot == pytest.approx(F + (s.Mfr1 + s.Mfr2) / p.r, rel=EXACT_TOL)
        assert p.J * s.Omegadot == pytest.approx(T + p.l / p.r * (s.Mfr1 - s.Mfr2), rel=EXACT_TOL)


def test_both_wheels_at_rest_reaction_is_papers_second_case(paper):
    i1, i2 = 0.1, -0.05  # n c |i| = 0.005, 0.0025 N m < delta Ns = 0.0146 N m
    s = dynamics.solve(paper, 0.0, 0.0, i1, i2, 0.0, 0.0)
    assert (s.Vdot, s.Omegadot) == pytest.approx((0.0, 0.0), abs=1e-15)
    assert s.Mfr1 == pytest.approx(-paper.n * paper.c * i1) and s.Mfr2 == pytest.approx(-paper.n * paper.c * i2)
    assert dynamics.choose_modes(paper, 0.0, 0.0, i1, i2) == (0.0, 0.0)
    # above the threshold the wheel starts rolling in the direction of its current (third case)
    assert dynamics.choose_modes(paper, 0.0, 0.0, 1.0, -1.0) == (1.0, -1.0)


def test_one_wheel_at_rest_pivots(paper):
    """Wheel 2 held at rest by rolling friction while wheel 1 drives: the robot pivots about wheel 2."""
    p = paper.replace(delta=0.01)  # delta Ns = 0.19 N m
    s1, s2 = dynamics.choose_modes(p, 0.0, 0.0, 5.0, 0.0)  # n c i1 = 0.25 N m > delta Ns
    assert (s1, s2) == (1.0, 0.0)
    sol = dynamics.solve(p, 0.0, 0.0, 5.0, 0.0, s1, s2)
    assert sol.Vdot - p.l * sol.Omegadot == pytest.approx(0.0, abs=1e-12) and sol.Vdot > 0
    assert abs(sol.Mfr2) <= p.delta * sol.N2
