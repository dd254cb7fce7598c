"""Fig. 5: mean abs(Delta) against the rolling-friction coefficient delta, both models.

For every delta, U0 is recalibrated by root finding (secant) so that the s-curve run takes as long
as the paper-delta run of the analytic model (`T_target`), as the paper did ("the time to run the
path was the same for every delta, by varying U0"). The starting guess keeps the straight-line
top speed: U0 - R delta Ns / (n c) constant (the current that holds rolling friction, eq. 4).
"""

from __future__ import annotations

from scipy.optimize import root_scalar

from compare import metrics, runners
from diffdrive.errors import UserError
from diffdrive.params import Params
from diffdrive.scenarios import get

# the recalibrated run's traversal time must match the target to this, s: 1 ms is 1/8000 of the
# run and far below the mean-abs(Delta) sensitivity that Fig. 5 resolves
TIME_MATCH_TOL = 1e-3
MAX_ITER = 12


def factors(quick: bool) -> list[float]:
    """delta as multiples of the paper's value: 0 .. 10x (11 values; 3 in quick mode)."""
    return [0.0, 5.0, 10.0] if quick else [float(k) for k in range(11)]


def u0_guess(p: Params, delta: float) -> float:
    return p.U0 + p.R * (delta - p.delta) * p.Ns / (p.n * p.c)


def point(pt: dict) -> dict:
    """pt: {model, delta, T_target}: recalibrate U0, return the run's metrics."""
    base = Params()
    p = base.replace(delta=pt["delta"])
    scenario = get("s-curve")
    cache = {}

    def time_error(U0):
        res = runners.run(pt["model"], p.replace(U0=U0), scenario)
        cache[U0] = res
        return metrics.traversal_time(res, scenario.x_stop) - pt["T_target"]

    x0 = pt.get("U0_guess") or u0_guess(base, pt["delta"])
    sol = root_scalar(time_error, x0=x0, x1=x0 * 1.005, method="secant", xtol=1e-4, maxiter=MAX_ITER)
    U0 = sol.root
    res = cache.get(U0) or runners.run(pt["model"], p.replace(U0=U0), scenario)
    T = metrics.traversal_time(res, scenario.x_stop)
    if abs(T - pt["T_target"]) > TIME_MATCH_TOL:
        raise UserError(f"delta = {pt['delta']} m, {pt['model']}: U0 recalibration did not reach the target time "
                        f"({T:.4f} s vs {pt['T_target']:.4f} s after {sol.iterations} iterations)")
    return {"model": pt["model"], "delta_m": pt["delta"], "U0_V": float(U0), "T_s": T,
            "mean_abs_Delta_m": metrics.mean_abs_delta(res), "max_abs_Delta_m": float(abs(res["Delta_m"]).max()),
            "iterations": int(sol.iterations), "line_lost": bool(res.events_of("line_lost"))}
