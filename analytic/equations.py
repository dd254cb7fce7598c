"""The paper's equations, each in exactly one place, in the paper's symbols.

Functions take a `Params` and NumPy arrays (they broadcast over a batch). Wheel 1 is the right
wheel (y1 = -l): r phi1dot = V + l Omega. Derivations and the reading of the printed formulas
are in ``docs/model.md``.
"""

from __future__ import annotations

import numpy as np

from robot.arrays import compilable
from robot.params import Params

# sigma_k: the side of wheel k in eq. (1): r phi_k dot = V + sigma_k l Omega
SIGMA = np.array([1.0, -1.0])


# ---- eqs. (1), (2): kinematics ---------------------------------------------------------------
def wheel_rates(p: Params, V, Omega):
    """phi1dot, phi2dot from the constraints (1): r phi1dot = V + l Omega, r phi2dot = V - l Omega."""
    return (V + p.l * Omega) / p.r, (V - p.l * Omega) / p.r  # eq. (1)


def pose_rates(V, Omega, psi):
    """xdot, ydot, psidot of A, eq. (2)."""
    return V * np.cos(psi), V * np.sin(psi), Omega  # eq. (2)


# ---- eq. (3): dynamics (Maggi form) and the motor circuits -------------------------------------
@compilable  # also compiled into the batched integrator's kernel
def drive_terms(p: Params, V, Omega, i1, i2):
    """The right sides of the two mechanical rows of eq. (3) without the friction torques.

    Returns (F, T) with  m Vdot = F + (Mfr1 + Mfr2)/r  and  J Omegadot = T + (l/r)(Mfr1 - Mfr2):
        F = (n c / r)(i1 + i2) + m_g a Omega^2,   T = (n c l / r)(i1 - i2) - m_g a V Omega,
    with m_g = m1 as printed, or m1 + 2 mk in the `consistent` reading (docs/model.md).
    """
    nc_r = p.n * p.c / p.r
    F = nc_r * (i1 + i2) + p.m_gyro * p.a * Omega**2  # eq. (3), first row
    T = nc_r * p.l * (i1 - i2) - p.m_gyro * p.a * V * Omega  # eq. (3), second row
    return F, T


@compilable  # also compiled into the batched integrator's kernel
def back_emf(p: Params, V, Omega):
    """(n c / r)(V + l Omega), (n c / r)(V - l Omega): the back-EMF of the circuits, eq. (3), V."""
    nc_r = p.n * p.c / p.r
    return nc_r * (V + p.l * Omega), nc_r * (V - p.l * Omega)  # eq. (3), rows 3 and 4


def current_rates(p: Params, V, Omega, i1, i2, U1, U2):
    """di1/dt, di2/dt from L di/dt + R i + (n c / r)(V +- l Omega) = U, eq. (3), A/s."""
    e1, e2 = back_emf(p, V, Omega)
    return (U1 - p.R * i1 - e1) / p.L, (U2 - p.R * i2 - e2) / p.L  # eq. (3)


# ---- eq. (4): rolling friction ---------------------------------------------------------------
def rolling_friction_rolling(p: Params, N, s):
    """Mfr_k = -delta N_k sign(phi_k dot) for a rolling wheel (first case of eq. 4), N m.

    `s` is sign(phi_k dot) of the current rolling mode. The second and third cases (wheel at rest)
    are the constraint reaction of the stuck wheel, bounded by delta N_k; see `analytic.dynamics`.
    """
    return -p.delta * N * s  # eq. (4), first case


@compilable  # also compiled into the batched integrator's kernel
def stick_threshold(p: Params, N):
    """delta N_k: the largest torque rolling friction can hold a wheel at rest with, eq. (4), N m."""
    return p.delta * N  # eq. (4), second/third case boundary


# ---- eqs. (5)-(7): normal forces -------------------------------------------------------------
def lateral_acceleration(p: Params, V, Omega, Omegadot):
    """Acceleration of C1 along y1 from rigid-body kinematics: a_y = V Omega + a Omegadot, m/s^2.

    This is what the bracket of eqs. (5) and (8) evaluates to for V > 0 (docs/model.md)."""
    return V * Omega + p.a * Omegadot


@compilable  # also compiled into the batched integrator's kernel
def normal_forces_affine(p: Params, V, Omega):
    """Eq. (5) as N_k = N_k0 + dN_k * Omegadot, finite for every V, Omega (incl. 0 and V < 0).

    N_{1,2} = Ns +- (m1 + 2 mk) h (V Omega + a Omegadot) / (2 l), with h for the printed r.
    Returns (N10, N20, dN1, dN2) in N and N s^2.
    """
    K = p.M * p.h / (2.0 * p.l)
    Ns = p.Ns  # eq. (11), defined once in Params.Ns
    base = K * V * Omega  # eq. (5), reformulated
    return Ns + base, Ns - base, K * p.a, -K * p.a


def normal_forces(p: Params, V, Omega, Omegadot):
    """N1, N2 of eq. (5) (reformulated, see `normal_forces_affine`), N."""
    return normal_forces_at(normal_forces_affine(p, V, Omega), Omegadot)


@compilable  # also compiled into the batched integrator's kernel
def normal_forces_at(affine, Omegadot):
    """N1, N2 of eq. (5) from its affine form (the tuple of `normal_forces_affine`) at Omegadot, N."""
    N10, N20, d1, d2 = affine
    return N10 + d1 * Omegadot, N20 + d2 * Omegadot  # eq. (5)


def beta_eq7(p: Params, V, Omega):
    """beta = pi/2 if V = 0 else arctan(Omega a / V), eq. (7), rad."""
    V = np.asarray(V, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(V == 0, np.pi / 2, np.arctan(Omega * p.a / np.where(V == 0, 1.0, V)))  # eq. (7)


def rho_eq6(p: Params, beta):
    """rho = a / |sin beta|, the radius of curvature of C1's path, eq. (6), m (inf where sin = 0)."""
    with np.errstate(divide="ignore"):
        return p.a / np.abs(np.sin(beta))  # eq. (6)


def normal_forces_printed(p: Params, V, Omega, Omegadot):
    """Eqs. (5)-(7) exactly as printed, with h for the printed r.

        N_{1,2} = (m1+2mk)/2 (g a1/(a+a1) +- h [ (V^2 + (Omega a)^2) cos(beta) sign(Omega)
                                                 + Omegadot a rho ] / (l rho))

    Reading: the printed r multiplies the whole bracket (the only dimensionally consistent
    reading; r only on the first term would add 1/s^2 to m/s^2). Defined where rho is finite and
    non-zero: Omega != 0 and a > 0 (NaN elsewhere). Agrees with `normal_forces` for V > 0 only:
    cos(beta) >= 0 always, so for V < 0 the printed bracket has the wrong sign (docs/model.md).
    """
    beta = beta_eq7(p, V, Omega)
    rho = rho_eq6(p, beta)
    with np.errstate(divide="ignore", invalid="ignore"):
        bracket = (V**2 + (Omega * p.a) ** 2) * np.cos(beta) * np.sign(Omega) + Omegadot * p.a * rho
        term = p.h * bracket / (p.l * rho)
        term = np.where(np.isfinite(rho) & (rho > 0), term, np.nan)
    base = p.g * p.a1 / (p.a + p.a1)
    return p.M / 2 * (base + term), p.M / 2 * (base - term)  # eq. (5) as printed


# ---- eq. (8): no lateral slip ----------------------------------------------------------------
def slip_margin_eq8(p: Params, V, Omega, Omegadot, N1, N2):
    """Left side over right side of eq. (8): (m1 + 2 mk) |a_y| / ((N1 + N2) f). >= 1: lateral slip.

    The printed left side divides `Omegadot a` by rho too, which is dimensionally inconsistent; we
    use the bracket's value a_y = V Omega + a Omegadot (see `lateral_acceleration`). f = 0 gives
    inf (any lateral demand slips) and 0/0 -> 0 at zero demand.
    """
    demand = p.M * np.abs(lateral_acceleration(p, V, Omega, Omegadot))
    capacity = (N1 + N2) * p.f
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(demand == 0, 0.0, demand / capacity)  # eq. (8)


def slip_boundary_VOmega_eq8(p: Params, f=None):
    """The steady (Omegadot = 0) slip boundary of eq. (8) in the (V, |Omega|) plane:
    V |Omega| = f (N1 + N2) / (m1 + 2 mk) = 2 f Ns / (m1 + 2 mk), m/s^2 (Fig. 6, dashed)."""
    f = p.f if f is None else f
    return 2.0 * f * p.Ns / p.M  # eq. (8) with Omegadot = 0, N1 + N2 = 2 Ns


# ---- eqs. (10)-(13): no lift-off (eq. 11, Ns, is `Params.Ns`) -----------------------------------
def liftoff_lhs_eq13(p: Params, V, Omega_abs, h=None):
    """Left side of eq. (13) (eq. 12 for h = r), N:

        (m1 + 2 mk) h / (2 a l) (V^2 + (Omega a)^2) cos(arctan(Omega a / V)) sin(arctan(|Omega a| / V))

    As printed, for V > 0 (the printed arctan is undefined at V = 0, where the value is 0).
    Equals (m1 + 2 mk) h V |Omega| / (2 l). No lift-off while it is <= Ns.
    """
    h = p.h if h is None else h
    V = np.asarray(V, float)
    Oa = np.abs(Omega_abs) * p.a
    with np.errstate(divide="ignore", invalid="ignore"):
        ang = np.arctan(Oa / V)
        val = p.M * h / (2 * p.a * p.l) * (V**2 + Oa**2) * np.cos(ang) * np.sin(ang)  # eq. (13)
    return np.where(V == 0, 0.0, val)


def liftoff_boundary_VOmega_eq13(p: Params, h=None):
    """The lift-off boundary of eq. (13) in the (V, |Omega|) plane: V |Omega| = 2 l Ns / ((m1+2mk) h)
    = g a1 l / ((a + a1) h), m/s^2 (Fig. 6)."""
    h = p.h if h is None else h
    return 2.0 * p.l * p.Ns / (p.M * h)  # eq. (13) = Ns solved for V |Omega|
