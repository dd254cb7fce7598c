"""Fig. 6 and the lift-off family: MuJoCo's observed onsets on quasi-static ramps against eqs. (8),
(13) and the extended criteria.

Families (`points(quick)`):

* ``boundary``: h in {r, 0.375, 0.5} m, f in {0.4, 0.7}, radii {0.5, 1, 2} m (quick: 1 m), the
  paper's a = 0.15 m;
* ``liftoff``: a real wheel lift-off. With a = 0.15 m the inner wheel must brake to supply the yaw
  moment a (m1 + 2 mk) a_y while its load vanishes, so it always slips first (8-ext); with the
  centre of mass near the axle (a = 0.02 m, 0.05 m) and a grippy floor the braking demand is small
  and the ramp reaches N_k = 0 (h = 0.5 m, R = 1 m, f in {1.0, 1.5}; quick: a = 0.02 m, f = 1.0).
"""

from __future__ import annotations

import math

import numpy as np

from compare import metrics, runners

KINDS = ("lateral_slip", "longitudinal_slip", "liftoff")


def points(quick: bool, r: float) -> list[dict]:
    radii = (1.0,) if quick else (0.5, 1.0, 2.0)
    out = [{"kind": "ramp", "family": "boundary", "params": {"h": h, "f": f}, "radius": R}
           for h in (r, 0.375, 0.5) for f in (0.4, 0.7) for R in radii]
    lift = [(0.02, 1.0)] if quick else [(0.02, 1.0), (0.02, 1.5), (0.05, 1.5)]
    out += [{"kind": "ramp", "family": "liftoff", "params": {"h": 0.5, "f": f, "a": a}, "radius": 1.0}
            for a, f in lift]
    return out


def evaluate(point: dict) -> dict:
    """Run one ramp (in a worker) and reduce it to its boundary row and a 50 Hz time series."""
    out = runners.ramp(point)
    res, rp, pred = out["result"], out["ramp"], out["predictions"]
    p = res.params
    onsets = metrics.mujoco_onsets(res)
    first = onsets[0] if onsets else None
    row = {
        "family": point["family"], "h_m": p.h, "f": p.f, "a_m": p.a, "radius_m": rp.radius,
        "eq8_slip_VOmega": pred["eq8_slip"], "eq13_liftoff_VOmega": pred["eq13_liftoff"],
        "mujoco_onset_VOmega": first["VOmega_m_s2"] if first else None,
        "mujoco_onset_kind": first["kind"] if first else "none",
        "mujoco_onset_wheel": first["wheel"] if first else None,
        "mujoco_onset_radius_m": first["radius_m"] if first else None,
        "extended_onset_VOmega": _nanmin(pred["ext_slip"], pred["ext_liftoff"]),
        "extended_onset_kind": _ext_kind(pred),
        "ext_slip_VOmega": pred["ext_slip"], "ext_liftoff_VOmega": pred["ext_liftoff"],
        "ext_slip_wheel": pred["ext_slip_wheel"],
        "ramp_VOmega_start": rp.q_start, "ramp_VOmega_end": rp.q_end, "ramp_rate_m_s3": rp.alpha,
        "ramp_duration_s": rp.duration_s,
    }
    slips = [o for o in onsets if o["kind"] != "liftoff"]
    row["first_slip_VOmega"] = slips[0]["VOmega_m_s2"] if slips else None  # earliest slip of any kind
    for kind in KINDS:  # the first onset of each kind, separately, and its wheel
        hit = next((o for o in onsets if o["kind"] == kind), None)
        row[f"first_{kind}_VOmega"] = hit["VOmega_m_s2"] if hit else None
        row[f"first_{kind}_wheel"] = hit["wheel"] if hit else None
    row.update(_inner_wheel(p, res, onsets))
    step = max(1, int(round(len(res.t) / max(res.t[-1], 1e-9) / 50.0)))
    series = res.to_pandas().iloc[::step].reset_index(drop=True)
    return {"row": row, "onsets": onsets, "series": series}


# the inner wheel's load is trusted until this long before it first slides along its rolling
# direction or loses contact: MuJoCo's normal force of a sliding contact chatters (docs/mujoco_model.md)
RELIABLE_MARGIN_S = 0.05
# lift-off is extrapolated from the last EXTRAP_FRACTION of the trusted V|Omega| range, and only
# when the trusted data come within NEAR_ZERO_FRACTION * Ns of zero load
EXTRAP_FRACTION = 0.2
CONTACT_LOST_FRACTION = 0.01  # a logged N2 below 1 % Ns: the contact has started to chatter
# a rolling wheel creeps along its rolling direction at <= 1.6e-6 m/s (docs/mujoco_model.md); 600x
# that marks the start of sliding, 20x below the 0.02 m/s at which a slip onset is declared
SLIDE_SPEED = 1e-3  # m/s
NEAR_ZERO_FRACTION = 0.25


def _inner_wheel(p, res, onsets) -> dict:
    """Eq. (5) where it matters: the inner (left, 2) wheel's load as it falls towards zero.

    Returns the largest error of eq. (5) and of 5-ext on MuJoCo's own state over the trusted part
    of the ramp (as a fraction of Ns), and the V|Omega| at which MuJoCo's trusted N2(V|Omega|),
    extrapolated linearly, reaches zero (`liftoff_extrapolated_VOmega`)."""
    stops = [o["t_s"] for o in onsets if o["wheel"] == 2 and o["kind"] in ("longitudinal_slip", "liftoff")]
    lost = res.t[res["N2_N"] < CONTACT_LOST_FRACTION * p.Ns]  # single-sample losses count here
    sliding = res.t[np.abs(res["vslip_long2_m_s"]) > SLIDE_SPEED]  # sliding starts below the event threshold
    stops += [float(x[0]) for x in (lost, sliding) if len(x)]
    t_stop = (min(stops) if stops else res.t[-1]) - RELIABLE_MARGIN_S
    sel = (res.t <= t_stop) & (res.t > 0.05)
    out = {"inner_trusted_until_s": float(t_stop), "inner_N_err_eq5_over_Ns": None,
           "inner_N_err_ext_over_Ns": None, "inner_N_min_trusted_N": None, "liftoff_extrapolated_VOmega": None}
    if sel.sum() < 10:
        return out
    N2 = res["N2_N"][sel]
    for key, model in (("inner_N_err_eq5_over_Ns", "5"), ("inner_N_err_ext_over_Ns", "5-ext")):
        pred = metrics.eq5_on_mujoco_state(p, res, model)[1][sel]
        out[key] = float(np.max(np.abs(pred - N2)) / p.Ns)
    q = np.abs(res["V_m_s"] * res["Omega_rad_s"])[sel]
    out["inner_N_min_trusted_N"] = float(N2.min())
    window = q >= q.max() - EXTRAP_FRACTION * (q.max() - q.min())
    slope, icpt = np.polyfit(q[window], N2[window], 1)
    if N2[-1] < NEAR_ZERO_FRACTION * p.Ns and slope < 0:
        out["liftoff_extrapolated_VOmega"] = float(-icpt / slope)
    return out


def _nanmin(*values):
    finite = [v for v in values if v is not None and math.isfinite(v)]
    return min(finite) if finite else None


def _ext_kind(pred: dict) -> str:
    s, lo = pred["ext_slip"], pred["ext_liftoff"]
    if not math.isfinite(s) and not math.isfinite(lo):
        return "none"
    if math.isfinite(lo) and (not math.isfinite(s) or lo < s):
        return "liftoff"
    return pred["ext_slip_kind"]  # the larger force component of the wheel that slips first


def ratio(pred, obs) -> float | None:
    if pred is None or obs is None or not np.isfinite(pred) or not obs:
        return None
    return float(pred / obs)
