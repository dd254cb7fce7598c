"""One model on one scenario, from a picklable description (so sweeps can run in other processes)."""

from __future__ import annotations

import math

from analytic.extended import steady_onsets
from analytic.reference import simulate
from compare.ramp import Ramp, ramp_rate, ramp_scenario
from diffdrive.errors import UserError
from diffdrive.params import Params
from diffdrive.results import RunResult
from diffdrive.scenarios import Scenario, get
from drake_model.run import run as run_drake
from mujoco_model.run import run as run_mujoco  # imported here: forked sweep workers inherit its compiled kernel

ANALYTIC_MODELS = {"analytic": "as_printed", "analytic-consistent": "consistent"}


def run(model: str, p: Params, scenario: Scenario, duration_s: float | None = None) -> RunResult:
    """`model` is "mujoco", "drake", "analytic" (eq. 3 as printed) or "analytic-consistent"."""
    if model in ANALYTIC_MODELS:
        res = simulate(p.replace(gyroscopic=ANALYTIC_MODELS[model]), scenario, duration_s)
        res.model = model
        return res
    if model == "mujoco":
        return run_mujoco(p, scenario.path, voltages=scenario.open_loop,
                          duration_s=scenario.duration_s if duration_s is None else duration_s,
                          x_stop=scenario.x_stop, start=scenario.start,
                          initial_velocity=scenario.initial_velocity, name=scenario.name)
    if model == "drake":
        return run_drake(p, scenario.path, voltages=scenario.open_loop,
                         duration_s=scenario.duration_s if duration_s is None else duration_s,
                         x_stop=scenario.x_stop, start=scenario.start,
                         initial_velocity=scenario.initial_velocity, name=scenario.name)
    raise UserError(f"unknown model {model!r}")


def named(point: dict) -> RunResult:
    """point: {scenario, model, params (overrides of the paper's)}."""
    p = Params().replace(**point.get("params", {}))
    return run(point["model"], p, get(point["scenario"]))


def ramp_for(p: Params, radius: float) -> tuple[Ramp, dict]:
    """The ramp that brackets every predicted onset at `radius`, and the predictions."""
    pred = steady_onsets(p, radius)
    candidates = [v for k, v in pred.items() if k in ("eq8_slip", "eq13_liftoff", "ext_slip", "ext_liftoff")
                  and v is not None and math.isfinite(v)]
    first = min(candidates)
    last = max(v for v in candidates if v <= 2.5 * first)
    return Ramp(radius, 0.6 * first, 1.2 * last, ramp_rate(p, radius)), pred


def ramp(point: dict) -> dict:
    """point: {params, radius}: the MuJoCo ramp run and the predictions it is judged against."""
    p = Params().replace(**point.get("params", {}))
    rp, pred = ramp_for(p, point["radius"])
    res = run("mujoco", p, ramp_scenario(p, rp, name="ramp"))
    return {"result": res, "ramp": rp, "predictions": pred}
