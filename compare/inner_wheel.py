"""Eq. (5) where it matters: the inner wheel's load on a quasi-static ramp as it falls towards zero.

On the lift-off family the inner wheel's load comes close to zero before the robot slides. Over
the trusted part of the ramp (after the contacts have taken up their loads, and before any wheel
slides or lifts) eq. (5) and 5-ext are judged on the engine's own state, and the trusted load is
extrapolated to zero: the lift-off the ramp would have shown had nothing slid first (eq. 13 and
13-ext are judged against it where a real lift-off is missing).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from compare import metrics
from compare.observed import Observation
from robot.params import Params
from robot.records import Record
from robot.results import RunResult

# the inner wheel's load is trusted until this long before it first slides or loses contact ...
RELIABLE_MARGIN_S = 0.05
# ... and from this long after the ramp's rolling start: the soft contacts take up their new loads
# within it (measured, lift-off ramp: |5-ext - N2| 1.5 % Ns at 0.05-0.1 s, 0.1 % at 0.1-0.2 s,
# below 0.04 % from 0.2 s to 1 s)
RAMP_SETTLE_S = 0.2
# lift-off is extrapolated from the last EXTRAP_FRACTION of the trusted V|Omega| range, and only
# when the trusted data come within NEAR_ZERO_FRACTION * Ns of zero load
EXTRAP_FRACTION = 0.2
NEAR_ZERO_FRACTION = 0.25


@dataclass(frozen=True)
class InnerWheel(Record):
    """Eq. (5) on the inner wheel of one engine's ramp (`inner_wheel`); None where not measured."""

    inner_trusted_until_s: float | None = None
    inner_N_err_eq5_over_Ns: float | None = None
    inner_N_err_ext_over_Ns: float | None = None
    inner_N_min_trusted_N: float | None = None
    liftoff_extrapolated_VOmega: float | None = None
    liftoff_fit_VOmega: tuple[float, float] | None = None
    liftoff_fit_slope_N_per_m_s2: float | None = None
    liftoff_fit_spread: float | None = None
    liftoff_margin_spread: float | None = None


def inner_wheel(p: Params, res: RunResult, obs: Observation) -> InnerWheel:
    """Eq. (5) where it matters: the inner (left, 2) wheel's load as it falls towards zero.

    The largest error of eq. (5) and of 5-ext on the engine's own state over the trusted
    part of the ramp (as a fraction of Ns; trusted: from RAMP_SETTLE_S until RELIABLE_MARGIN_S
    before the first sliding or lift-off of any wheel), and the V|Omega| at which the trusted
    N2(V|Omega|), extrapolated linearly over its last EXTRAP_FRACTION, reaches zero
    (`liftoff_extrapolated_VOmega`, with its fit window and slope, and how far it moves when the
    fit window is halved or doubled and when the trusted margin is doubled)."""
    out = {}
    stops = [t for t in (obs.sliding_onset_t_s,) if t is not None]
    stops += [e.t_s for e in res.events if e.kind == "liftoff"][:1]
    t_first = min(stops) if stops else float(res.t[-1])
    sel = (res.t <= t_first - RELIABLE_MARGIN_S) & (res.t > RAMP_SETTLE_S)
    out["inner_trusted_until_s"] = float(t_first - RELIABLE_MARGIN_S)
    if sel.sum() < 10:
        return InnerWheel(**out)
    N2 = res["N2_N"][sel]
    for key, model in (("inner_N_err_eq5_over_Ns", "5"), ("inner_N_err_ext_over_Ns", "5-ext")):
        pred = metrics.eq5_on_engine_state(p, res, model)[1][sel]
        out[key] = float(np.max(np.abs(pred - N2)) / p.Ns)
    out["inner_N_min_trusted_N"] = float(N2.min())
    q_all, N2_all = np.abs(res["V_m_s"] * res["Omega_rad_s"]), res["N2_N"]
    fit = _extrapolate(p, q_all[sel], N2)
    if fit is None:
        return InnerWheel(**out)
    out["liftoff_extrapolated_VOmega"], out["liftoff_fit_VOmega"], out["liftoff_fit_slope_N_per_m_s2"] = fit
    moved = [_extrapolate(p, q_all[sel], N2, EXTRAP_FRACTION * k) for k in (0.5, 2.0)]
    out["liftoff_fit_spread"] = max(abs(m[0] / fit[0] - 1) for m in moved if m is not None) if any(moved) else 0.0
    narrower = (res.t <= t_first - 2 * RELIABLE_MARGIN_S) & (res.t > RAMP_SETTLE_S)
    m = _extrapolate(p, q_all[narrower], N2_all[narrower]) if narrower.sum() >= 10 else None
    out["liftoff_margin_spread"] = abs(m[0] / fit[0] - 1) if m is not None else 0.0
    return InnerWheel(**out)


def _extrapolate(p: Params, q: np.ndarray, N2: np.ndarray,
                 fraction: float = EXTRAP_FRACTION) -> tuple[float, tuple[float, float], float] | None:
    """(V|Omega| at N2 = 0, fit window [lo, hi], slope) of a straight line through the last `fraction`
    of the trusted V|Omega| range, or None when the data do not come near zero load or do not fall."""
    lo = q.max() - fraction * (q.max() - q.min())
    window = q >= lo
    if window.sum() < 3:
        return None
    slope, icpt = np.polyfit(q[window], N2[window], 1)
    if not (N2[-1] < NEAR_ZERO_FRACTION * p.Ns and slope < 0):
        return None
    return float(-icpt / slope), (float(lo), float(q.max())), float(slope)
