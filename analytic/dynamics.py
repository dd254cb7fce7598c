"""The reduced model's instantaneous dynamics: eqs. (3), (4) and (5) solved together.

Eq. (5) gives N_k affine in Omegadot; eq. (3) gives Omegadot through the friction torques of
eq. (4), which depend on N_k. So at every instant the accelerations, the normal forces and the
friction torques are one linear system (4 unknowns: Vdot, Omegadot, Mfr1, Mfr2):

    m Vdot                 - (Mfr1 + Mfr2) / r = F          (eq. 3, row 1)
    J Omegadot             - l (Mfr1 - Mfr2) / r = T        (eq. 3, row 2)
    rolling wheel k:  Mfr_k + delta s_k (N_k0 + dN_k Omegadot) = 0     (eqs. 4 and 5)
    wheel k at rest:  Vdot + sigma_k l Omegadot = 0  (phi_k dot stays 0; Mfr_k is the reaction)

Each wheel's mode is s_k in {+1, -1} (rolling with sign(phi_k dot) = s_k) or 0 (at rest, held by
rolling friction while |Mfr_k| <= delta N_k). With both wheels at rest and V = Omega = 0 the
reaction is Mfr_k = -n c i_k, the paper's second case of eq. (4); with one wheel at rest the
robot pivots about it and the reaction follows from the constraint instead (docs/model.md).
Everything broadcasts over a leading batch shape.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from analytic import equations as eq
from robot.arrays import compilable, float_arrays
from robot.params import Params

# |phi_k dot| r below which a wheel counts as at rest when modes are chosen, m/s
REST_SPEED = 1e-9


@dataclass
class Instant:
    """The algebraic solution at one instant (arrays over the batch)."""

    Vdot: np.ndarray  # m/s^2
    Omegadot: np.ndarray  # rad/s^2
    Mfr1: np.ndarray  # N m
    Mfr2: np.ndarray  # N m
    N1: np.ndarray  # N
    N2: np.ndarray  # N


def solve_lu(p: Params, V, Omega, i1, i2, s1, s2) -> Instant:
    """The system of the module docstring assembled as written and solved by LU: the reference
    that `solve` (by elimination, several times faster) is tested against."""
    V, Omega, i1, i2, s1, s2 = np.broadcast_arrays(*(np.asarray(v, float) for v in (V, Omega, i1, i2, s1, s2)))
    F, T = eq.drive_terms(p, V, Omega, i1, i2)
    N10, N20, d1, d2 = eq.normal_forces_affine(p, V, Omega)
    shape = V.shape
    A = np.zeros(shape + (4, 4))
    b = np.zeros(shape + (4,))
    A[..., 0, 0] = p.m
    A[..., 0, 2] = A[..., 0, 3] = -1.0 / p.r
    b[..., 0] = F
    A[..., 1, 1] = p.J
    A[..., 1, 2] = -p.l / p.r
    A[..., 1, 3] = p.l / p.r
    b[..., 1] = T
    for k, (s, N0, dN) in enumerate(((s1, N10, d1), (s2, N20, d2))):
        row = 2 + k
        rolling = s != 0
        # rolling: Mfr_k = -delta s_k N_k (eq. 4, first case), N_k = N_k0 + dN_k Omegadot (eq. 5)
        A[..., row, 1] = np.where(rolling, p.delta * s * dN, eq.SIGMA[k] * p.l)
        A[..., row, 2 + k] = np.where(rolling, 1.0, 0.0)
        A[..., row, 0] = np.where(rolling, 0.0, 1.0)
        b[..., row] = np.where(rolling, -p.delta * s * N0, 0.0)
    z = np.linalg.solve(A, b[..., None])[..., 0]
    Vdot, Omegadot, Mfr1, Mfr2 = np.moveaxis(z, -1, 0)
    N1, N2 = eq.normal_forces(p, V, Omega, Omegadot)
    return Instant(Vdot, Omegadot, Mfr1, Mfr2, N1, N2)


def solve(p: Params, V, Om, i1, i2, s1, s2) -> Instant:
    """Solve eqs. (3)-(5) for the accelerations, friction torques and normal forces.

    The linear system of the module docstring, by elimination: each of the four mode combinations
    has a one-line solution in Omegadot (`both_rolling`, `pivot_on_1`, `pivot_on_2`, `both_held`),
    so an instant costs a few array operations (scalars or a batch) instead of an LU
    factorisation. Agrees with `solve_lu` to rounding (``tests/test_analytic_equations.py``);
    `solve_one` is the same for one item in plain floats (inside compiled kernels)."""
    V, Om, i1, i2, s1, s2 = float_arrays(V, Om, i1, i2, s1, s2)
    F, T = eq.drive_terms(p, V, Om, i1, i2)
    affine = eq.normal_forces_affine(p, V, Om)
    N10, N20, d1, d2 = affine
    a1, b1 = rolling_terms(p, s1, N10, d1)
    a2, b2 = rolling_terms(p, s2, N20, d2)
    roll1, roll2 = s1 != 0, s2 != 0
    if roll1.all() and roll2.all():  # the common case: both wheels rolling
        Vd, Od, M1, M2 = both_rolling(p, F, T, a1, b1, a2, b2)
        return Instant(Vd, Od, M1, M2, *eq.normal_forces_at(affine, Od))
    with np.errstate(divide="ignore", invalid="ignore"):
        cases = (both_rolling(p, F, T, a1, b1, a2, b2), pivot_on_2(p, F, T, a1, b1),
                 pivot_on_1(p, F, T, a2, b2), (0.0, 0.0) + both_held(p, F, T))
    Vd, Od, M1, M2 = (np.where(roll1, np.where(roll2, rr, r1), np.where(roll2, r2, hh))
                      for rr, r1, r2, hh in zip(*cases, strict=True))
    return Instant(Vd, Od, M1, M2, *eq.normal_forces_at(affine, Od))


@compilable
def solve_one(p, V, Om, i1, i2, s1, s2):
    """`solve` for one item in floats, inside compiled kernels: (Vdot, Omegadot, Mfr1, Mfr2, N1, N2)."""
    F, T = eq.drive_terms(p, V, Om, i1, i2)
    affine = eq.normal_forces_affine(p, V, Om)
    N10, N20, d1, d2 = affine
    a1, b1 = rolling_terms(p, s1, N10, d1)
    a2, b2 = rolling_terms(p, s2, N20, d2)
    if s1 != 0 and s2 != 0:
        Vd, Od, M1, M2 = both_rolling(p, F, T, a1, b1, a2, b2)
    elif s1 != 0:
        Vd, Od, M1, M2 = pivot_on_2(p, F, T, a1, b1)
    elif s2 != 0:
        Vd, Od, M1, M2 = pivot_on_1(p, F, T, a2, b2)
    else:
        M1, M2 = both_held(p, F, T)
        Vd, Od = 0.0, 0.0
    N1, N2 = eq.normal_forces_at(affine, Od)
    return Vd, Od, M1, M2, N1, N2


# ---- the elimination, one mode combination each: (Vdot, Omegadot, Mfr1, Mfr2) -------------------
@compilable
def rolling_terms(p, s, N0, dN):
    """Rolling wheel k (eqs. 4 and 5): Mfr_k = alpha_k + beta_k Omegadot; returns (alpha_k, beta_k)."""
    ds = p.delta * s
    return -ds * N0, -ds * dN


@compilable
def both_rolling(p, F, T, a1, b1, a2, b2):
    """Both wheels rolling, Mfr_k = a_k + b_k Omegadot (`rolling_terms`)."""
    l_r = p.l / p.r
    Od = (T + l_r * (a1 - a2)) / (p.J - l_r * (b1 - b2))
    M1, M2 = a1 + b1 * Od, a2 + b2 * Od
    return (F + (M1 + M2) / p.r) / p.m, Od, M1, M2


@compilable
def pivot_on_1(p, F, T, a2, b2):
    """Wheel 1 at rest, wheel 2 rolling: the robot pivots about wheel 1 (Vdot = -l Omegadot)."""
    r, l, m = p.r, p.l, p.m
    l_r = l / r
    Od = (T - l * F - 2 * l_r * a2) / (p.J + m * l * l + 2 * l_r * b2)
    M2 = a2 + b2 * Od
    return -l * Od, Od, -r * m * l * Od - r * F - M2, M2


@compilable
def pivot_on_2(p, F, T, a1, b1):
    """Wheel 2 at rest, wheel 1 rolling: the robot pivots about wheel 2 (Vdot = l Omegadot)."""
    r, l, m = p.r, p.l, p.m
    l_r = l / r
    Od = (T + l * F + 2 * l_r * a1) / (p.J + m * l * l - 2 * l_r * b1)
    M1 = a1 + b1 * Od
    return l * Od, Od, M1, r * m * l * Od - r * F - M1


@compilable
def both_held(p, F, T):
    """Both wheels at rest (Vdot = Omegadot = 0): the reactions (Mfr1, Mfr2) hold F and T."""
    return -0.5 * p.r * (F + T / p.l), -0.5 * p.r * (F - T / p.l)


def choose_modes(p: Params, V, Omega, i1, i2, hint=(0.0, 0.0)):
    """Modes (s1, s2) consistent with eq. (4) for a scalar state.

    A wheel that moves rolls in its direction of motion. A wheel at rest (|r phi dot| <
    REST_SPEED) stays at rest if the reaction that holds it is within delta N_k; otherwise it
    starts rolling opposite to that reaction (eq. 4, third case: sign(i_k) when at rest with both
    wheels). `hint` breaks ties for a wheel that is exactly at a reversal.
    """
    w = np.array([V + p.l * Omega, V - p.l * Omega])
    s = np.where(np.abs(w) > REST_SPEED, np.sign(w), 0.0)
    if p.delta == 0:  # no rolling friction holds a wheel: "rolling" with either sign is the same
        s = np.where(s == 0, [hint[0] or 1.0, hint[1] or 1.0], s)
        return float(s[0]), float(s[1])
    at_rest = [k for k in (0, 1) if s[k] == 0]
    for _ in range(4):
        sol = solve(p, V, Omega, i1, i2, s[0], s[1])
        Mfr = np.array([sol.Mfr1, sol.Mfr2])
        N = np.array([sol.N1, sol.N2])
        changed = False
        for k in at_rest:
            if s[k] == 0 and abs(Mfr[k]) > eq.stick_threshold(p, N[k]):
                s[k] = -np.sign(Mfr[k]) if Mfr[k] != 0 else (hint[k] or 1.0)
                changed = True
        if not changed:
            break
    return float(s[0]), float(s[1])


def accelerations_C1(p: Params, V, Omega, Vdot, Omegadot):
    """C1's acceleration in the body frame, (a_x, a_y), m/s^2, from rigid-body kinematics."""
    return Vdot - p.a * Omega**2, eq.lateral_acceleration(p, V, Omega, Omegadot)


def curvature_C1(p: Params, V, Omega, Vdot, Omegadot):
    """Signed curvature of C1's path (positive turning left), 1/m; 0 where C1 is at rest.

    C1 moves with (V, a Omega) and accelerates with (Vdot - a Omega^2, V Omega + a Omegadot) in
    the body frame; kappa = (v x a) / |v|^3 (for steady motion, 1/rho of eq. 6)."""
    vx, vy = V, p.a * Omega
    ax, ay = accelerations_C1(p, V, Omega, Vdot, Omegadot)
    speed2 = vx**2 + vy**2
    with np.errstate(divide="ignore", invalid="ignore"):
        k = (vx * ay - vy * ax) / speed2**1.5
    return np.where(speed2 > 1e-12, k, 0.0)
