"""The free-wheel turn: a dynamic turn that lifts the inner wheel before either wheel slides.

No quasi-static turn of this robot lifts a wheel first (`compare.errata`): where the inner wheel's
load reaches zero it must still brake, against the yaw moment of the lateral force at the axle, a
behind the centre of mass. A dynamic turn need not. With a frictionless support the floor forces
follow from the motion (`analytic.extended`):

    Fx2 = [ M a_x - (J1 Omegadot + a M a_y) / l ] / 2,
    a_x = Vdot - a Omega^2,   a_y = V Omega + a Omegadot

so the inner wheel (wheel 2 in a left turn) transmits no traction when the speed follows

    Vdot = a Omega^2 + (J1 Omegadot / M + a a_y) / l        (the free-wheel rise)

and the outer wheel alone drives and turns the robot. The inner wheel then carries only its share
of the lateral force, which the outer wheel can take over, and its load falls as a_y rises against
the longitudinal load transfer a_x = (j + a a_y) / l, j = J1 Omegadot / M, that eq. (13) leaves out.
From 5-ext without its small terms (Jky, delta, I_xz), N1 + N2 = M (g a1 + h a_x) / (a + a1) and
N2 = (N1 + N2) / 2 - M h a_y / (2 l), so

    N2 = 0  at  a_y = g l / h + j / a1,     where the support carries  Nc = -M h j / (l a1)

At a constant yaw rate (j = 0) the support unloads together with the inner wheel (the robot would
stand on its outer wheel alone); a decelerating yaw rate (Omegadot = -w < 0) keeps it loaded:
`yaw_deceleration` takes the w that leaves the support CASTER_SHARE of its static load at the
predicted lift-off. A larger w also slows the rise of V Omega (the yaw rate falls while the speed
grows): where the rise does not reach the lift-off, `compare.runners` halves the share. Eq. (13),
which takes a_x = 0 and Omegadot = 0, puts the lift-off at V Omega = g l a1 / (h (a + a1)).

The manoeuvre (`FreeWheelTurn`): a quasi-static ramp (as `compare.ramp.Ramp`) on `radius` from
V |Omega| = q_start to q_rise, then the free-wheel rise with Omegadot = -w, blended in smoothly
over BLEND_S (a step in Vdot would be a step in the currents), until V |Omega| = q_end. It has the
interface of `compare.ramp.Ramp`: its voltages come from the same inversion of the reduced model
(`compare.ramp.ramp_scenario`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from analytic.extended import SteadyOnsets, normal_forces_ext, steady_onsets, wheel_floor_forces
from analytic.turn_limit import TurnLimit, TurnState
from robot.params import Params

# s: the ramp's accelerations blended into the free-wheel rise's (with 0.1 s, the jerk at the blend's
# ends set off load transients of 0.7 % (MuJoCo) and 2.1 % (Drake) of Ns against 5-ext)
BLEND_S = 0.5
RISE_MAX_S = 20.0  # s: the longest free-wheel rise searched for q_end
# the support's share of its static load M g a / (a + a1) left at the predicted lift-off: a design
# choice of the manoeuvre (the support must stay loaded for the lift-off to be the inner wheel's alone)
CASTER_SHARE = 0.1
GRID_N = 2001  # samples of the manoeuvre searched for the predicted onsets (each refined by brentq)
ODE_RTOL, ODE_ATOL = 1e-11, 1e-13  # the speed's integration: far below the engines' resolution


def yaw_deceleration(p: Params, share: float = CASTER_SHARE) -> float:
    """w (rad/s^2) that leaves the support `share` of its static load where the inner wheel's load
    reaches zero: Nc = h J1 w / (l a1) (module docstring)."""
    return share * p.M * p.g * p.a / (p.a + p.a1) * p.l * p.a1 / (p.h * p.J1)


@dataclass(frozen=True)
class FreeWheelTurn:
    """A left turn on `radius` (m) whose speed first ramps quasi-statically at `alpha` (m/s^2, as
    `compare.ramp.Ramp`) from V |Omega| = `q_start` to `q_rise`, then rises so that the inner wheel
    transmits no traction, the yaw rate falling at `w` rad/s^2 (the module docstring), until
    V |Omega| = `q_end`; `a_m`, `l_m` (m), `J1` (kg m^2), `M` (kg): the robot's."""

    radius: float
    q_start: float
    q_rise: float
    q_end: float
    alpha: float
    w: float
    a_m: float
    l_m: float
    J1: float
    M: float

    def __post_init__(self) -> None:
        if not (self.radius > 0 and 0 < self.q_start <= self.q_rise < self.q_end and self.alpha > 0
                and self.w >= 0 and self.l_m > 0):
            raise ValueError(f"free-wheel turn needs radius, alpha, l > 0, w >= 0 and 0 < q_start <= q_rise < "
                             f"q_end: {self}")

    @classmethod
    def of(cls, p: Params, radius: float, q_start: float, q_rise: float, q_end: float, alpha: float,
           share: float = CASTER_SHARE) -> FreeWheelTurn:
        """The manoeuvre for robot `p`, its yaw deceleration by `yaw_deceleration` (`share`)."""
        return cls(radius, q_start, q_rise, q_end, alpha, yaw_deceleration(p, share), p.a, p.l, p.J1, p.M)

    @property
    def V0(self) -> float:
        return math.sqrt(self.q_start * self.radius)

    @property
    def rise_s(self) -> float:
        """When the free-wheel rise begins (the quasi-static ramp reaches q_rise), s."""
        return (math.sqrt(self.q_rise * self.radius) - self.V0) / self.alpha

    def _accelerations(self, t, V, Om):
        """Vdot, Omegadot: the ramp's, blended over BLEND_S into the free-wheel rise's."""
        u = np.clip((np.asarray(t, float) - self.rise_s) / BLEND_S, 0.0, 1.0)
        s = u * u * (3 - 2 * u)  # smoothstep: no step in the accelerations' rate at either end
        Omd = (1 - s) * self.alpha / self.radius - s * self.w
        free = self.a_m * Om**2 + (self.J1 * Omd / self.M + self.a_m * (V * Om + self.a_m * Omd)) / self.l_m
        return (1 - s) * self.alpha + s * free, Omd

    @cached_property
    def _solution(self):
        """The motion (dense solution of V, Omega) and the time it reaches q_end."""
        t_max = self.rise_s + BLEND_S + RISE_MAX_S
        sol = solve_ivp(lambda t, y: self._accelerations(t, y[0], y[1]), (0.0, t_max),
                        [self.V0, self.V0 / self.radius], dense_output=True, rtol=ODE_RTOL, atol=ODE_ATOL,
                        max_step=BLEND_S / 4)
        q = lambda t: float(sol.sol(t)[0] * sol.sol(t)[1]) - self.q_end  # noqa: E731
        ts = np.linspace(self.rise_s, sol.t[-1], GRID_N)
        above = np.nonzero([q(t) >= 0 for t in ts])[0]
        if not len(above) or not np.all(sol.sol(ts[: above[0] + 1])[1] > 0):
            raise ValueError(f"the free-wheel turn does not reach V|Omega| = {self.q_end:.4g} m/s^2 within "
                             f"{RISE_MAX_S:g} s of its rise with the yaw rate positive")
        i = int(above[0])
        return sol, float(brentq(q, ts[i - 1], ts[i], xtol=1e-12)) if i else float(ts[0])

    @property
    def duration_s(self) -> float:
        return self._solution[1]

    def motion(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """V, Omega, Vdot, Omegadot of the manoeuvre at time t (s)."""
        sol = self._solution[0]
        V, Om = sol.sol(np.clip(np.asarray(t, float), 0.0, sol.t[-1]))
        Vd, Omd = self._accelerations(t, V, Om)
        return V, Om, Vd, Omd

    def describe(self) -> str:
        return (f"free-wheel turn on R = {self.radius:g} m: V|Omega| {self.q_start:.3g} -> {self.q_rise:.3g} m/s^2 "
                f"quasi-static, then -> {self.q_end:.3g} m/s^2 with no traction on the inner wheel and the yaw "
                f"rate falling at {self.w:.3g} rad/s^2")


def state(p: Params, turn: FreeWheelTurn, t: float) -> TurnState:
    """The determinate forces of the manoeuvre at time t: 5-ext loads and the floor forces."""
    V, Om, Vd, Omd = turn.motion(t)
    N1, N2, _ = normal_forces_ext(p, V, Om, Vd, Omd)
    Fx1, Fy1, Fx2, Fy2 = wheel_floor_forces(p, V, Om, Vd, Omd, N1, N2, "equal")
    return TurnState(float(N1), float(N2), float(Fx1), float(Fx2), float(Fy1 + Fy2), p.f)


def _first_root(fn, t0: float, t1: float) -> float:
    """The first t in [t0, t1] where fn falls to zero or below (NaN if none)."""
    ts = np.linspace(t0, t1, GRID_N)
    vals = np.array([fn(t) for t in ts])
    neg = np.nonzero(vals <= 0)[0]
    if len(neg) == 0:
        return float("nan")
    i = int(neg[0])
    return float(ts[0]) if i == 0 else float(brentq(fn, ts[i - 1], ts[i], xtol=1e-12))


def predicted(p: Params, turn: FreeWheelTurn) -> tuple[SteadyOnsets, TurnLimit]:
    """The predictions the manoeuvre is judged against, as V |Omega| (m/s^2): eqs. (8) and (13) (the
    paper's, which leave out a_x and Omegadot), the 5-ext lift-off along the manoeuvre (the inner
    wheel's load reaches zero) and the determinate limit along it (the first instant no split of
    the lateral force keeps both wheels rolling while the inner wheel still has a load: NaN where it
    lifts first)."""
    steady = steady_onsets(p, turn.radius)

    def q_at(t: float) -> float:
        V, Om, _, _ = turn.motion(t)
        return float(V * Om)

    end = turn.duration_s
    t_lift = _first_root(lambda t: state(p, turn, t).N2, 0.0, end)
    t_slide = _first_root(lambda t: min(state(p, turn, t).margins().values()), 0.0,
                          t_lift * (1 - 1e-9) if math.isfinite(t_lift) else end)
    onsets = SteadyOnsets(steady.eq8_slip, steady.eq13_liftoff, q_at(t_lift) if math.isfinite(t_lift) else math.nan,
                          math.nan)
    if not math.isfinite(t_slide):
        return onsets, TurnLimit(math.nan)
    st = state(p, turn, t_slide)
    m = st.margins()
    binding = min(m, key=m.get)
    return onsets, TurnLimit(q_at(t_slide), binding, 2 if binding == "inner_traction" else 1, N1_N=st.N1,
                             N2_N=st.N2, Fx1_N=st.Fx1, Fx2_N=st.Fx2, Fy_N=st.Fy)
