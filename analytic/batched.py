"""A fixed-step integrator of the reduced model, vectorised over a batch of parameter sets.

For sweeps: B parameter sets (and their open-loop inputs or the shared closed loop) advance
together, one NumPy operation per step for the whole batch. The scheme, per step dt:

1. inputs: eq. (9) from the sensor at the step's start (a controller sampled every dt), or the
   open-loop voltages at the step's start (zero-order hold);
2. currents: the circuit rows of eq. (3) are linear in i with the back-EMF held at its start
   value, so they are advanced *exactly*: i(t+dt) = i_ss + (i - i_ss) exp(-R dt / L), and the
   mechanics see the current's exact mean over the step. This is stable for any dt, however stiff
   (L/R = 0.2 ms), and needs no step below the mechanical time scales;
3. mechanics (V, Omega) with Heun's method (2nd order) under that mean current; pose and wheel
   angles with the trapezoid rule;
4. eq. (4): a rolling wheel whose speed would pass through zero is stopped at zero; a wheel at
   rest stays there while its reaction is within delta N_k (the same rule as the reference).

The error is first order in dt through the input hold; `DEFAULT_DT` keeps it well inside the
agreement tolerances tested in ``tests/test_analytic_integrators.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
import pandas as pd

from analytic import dynamics, model
from analytic import equations as eq
from analytic.model import II1, II2, IOM, IPHI1, IPHI2, IPSI, IV, IX, IY
from robot.errors import UserError
from robot.params import Params
from robot.results import RunResult
from robot.scenarios import Scenario

DEFAULT_DT = 1e-3  # s: 1 kHz, the control rate of the MuJoCo runs too


class ParamBatch:
    """B parameter sets, usable wherever a `Params` is (same attribute and property names), so the
    one implementation of each equation serves the batch as well. A field that varies across the
    batch is an array of shape (B,); a field that all sets share stays a float (it broadcasts the
    same, and the per-step arithmetic on it is then scalar instead of B-wide)."""

    def __init__(self, params: list[Params]):
        if not params:
            raise UserError("batched integrator: empty batch")
        gyro = {p.gyroscopic for p in params}
        if len(gyro) > 1:
            raise UserError("batched integrator: all parameter sets need the same `gyroscopic` option")
        self.gyroscopic = gyro.pop()
        self.items = list(params)
        for fl in fields(Params):
            if fl.name != "gyroscopic":
                values = np.array([getattr(p, fl.name) for p in params], float)
                same = np.all(values == values[0]) or np.all(np.isnan(values))
                setattr(self, fl.name, float(values[0]) if same else values)

    def __len__(self) -> int:
        return len(self.items)

    def __getattr__(self, name):  # derived quantities: reuse Params' property code on arrays
        prop = getattr(Params, name, None)
        if isinstance(prop, property):
            value = prop.fget(self)
            setattr(self, name, value)  # computed once per batch (the fields never change)
            return value
        raise AttributeError(name)


@dataclass
class BatchResult:
    """Logged signals of a batch run: ``columns[name]`` has shape (B, n_log); ``t_stop_s`` (B,)
    is when each item met the scenario's x_stop (NaN if it did not); ``first_s[kind]`` (B,) the
    first time of `liftoff`, `slip_onset`, `line_lost` (NaN: never)."""

    scenario: str
    params: list[Params]
    columns: dict[str, np.ndarray]
    t_stop_s: np.ndarray
    first_s: dict[str, np.ndarray]
    dt_s: float

    def to_pandas(self) -> pd.DataFrame:
        """Long format: one row per (item, logged instant); column ``item`` is the batch index,
        the others are those of `RunResult.to_pandas` (SI units in the names)."""
        B, n = self.columns["t_s"].shape
        data = {"item": np.repeat(np.arange(B), n)}
        data.update({c: v.reshape(-1) for c, v in self.columns.items()})
        return pd.DataFrame(data)

    def item(self, b: int) -> RunResult:
        """Item b as a single-run result (logged rows up to its stop time)."""
        t = self.columns["t_s"][b]
        keep = t <= (self.t_stop_s[b] if np.isfinite(self.t_stop_s[b]) else np.inf)
        cols = {c: v[b][keep] for c, v in self.columns.items()}
        return RunResult(self.scenario, "analytic", self.params[b], cols,
                         extra={"integrator": {"kind": "batched", "dt_s": self.dt_s}})


def simulate_batch(params: list[Params], scenario: Scenario, duration_s: float | None = None,
                   dt: float = DEFAULT_DT, log_every: int = 5) -> BatchResult:
    """Run `scenario` for every parameter set in `params` at once."""
    p = ParamBatch(params)
    B = len(p)
    t_end = float(scenario.duration_s if duration_s is None else duration_s)
    if not (dt > 0 and t_end > 0):
        raise UserError(f"batched integrator: need dt > 0 and duration > 0 (got {dt} s, {t_end} s)")
    n_steps = int(math.ceil(t_end / dt - 1e-9))
    Y = np.tile(model.initial_state(scenario), (B, 1))
    last_sign = np.ones(B)
    active = np.ones(B, bool)
    t_stop = np.full(B, np.nan)
    first = {k: np.full(B, np.nan) for k in ("liftoff", "slip_onset", "line_lost")}
    decay = np.exp(-p.R * dt / p.L)
    mean_factor = (1.0 - decay) * p.L / (p.R * dt)
    logs: list[dict] = []

    for step in range(n_steps + 1):
        t = step * dt
        U1, U2, reading = model.inputs(p, scenario, t, Y, last_sign)
        if step % log_every == 0 or step == n_steps:
            s1, s2 = _modes(p, Y[:, IV], Y[:, IOM], Y[:, II1], Y[:, II2])  # the logged modes
            logs.append(model.signals(p, scenario, t, Y, s1, s2, last_sign, known_inputs=(U1, U2, reading)))
            _first_crossings(p, logs[-1], t, first)
        if step == n_steps or not active.any():
            break
        last_sign = np.where(reading.Delta != 0, np.sign(reading.Delta), last_sign)
        Y_new = _step(p, Y, U1, U2, dt, decay, mean_factor)
        if scenario.x_stop is not None:
            crossed = active & (Y_new[:, IX] >= scenario.x_stop) & (Y[:, IX] < scenario.x_stop)
            if crossed.any():
                frac = (scenario.x_stop - Y[:, IX]) / np.where(crossed, Y_new[:, IX] - Y[:, IX], 1.0)
                t_stop = np.where(crossed, t + frac * dt, t_stop)
                active &= ~crossed
        Y = Y_new  # items past x_stop run on; their rows after t_stop are not part of their result
        if not np.isfinite(Y).all():
            bad = int(np.argmax(~np.all(np.isfinite(Y), axis=1)))
            raise UserError(f"batched integrator: non-finite state at t = {t + dt:.4f} s for item {bad}")
    columns = {c: np.stack([row[c] for row in logs], axis=1) for c in logs[0]}
    return BatchResult(scenario.name, list(params), columns, t_stop, first, dt)


def _modes(p, V, Om, i1, i2):
    """Wheel modes per item: the sign of each wheel's speed, or 0 (at rest) / breakaway at rest."""
    s = []
    for w in (V + p.l * Om, V - p.l * Om):
        sk = np.where(np.abs(w) > dynamics.REST_SPEED, np.sign(w), 0.0)
        s.append(np.where((sk == 0) & (p.delta == 0), 1.0, sk))  # nothing holds a wheel without rolling friction
    s1, s2 = s
    for _ in range(2):
        rest1, rest2 = s1 == 0, s2 == 0
        if not (rest1.any() or rest2.any()):
            break
        inst = dynamics.solve(p, V, Om, i1, i2, s1, s2)
        # a wheel at rest breaks away when its reaction exceeds what rolling friction holds
        s1 = np.where(rest1 & (np.abs(inst.Mfr1) > eq.stick_threshold(p, inst.N1)), -np.sign(inst.Mfr1), s1)
        s2 = np.where(rest2 & (np.abs(inst.Mfr2) > eq.stick_threshold(p, inst.N2)), -np.sign(inst.Mfr2), s2)
    return s1, s2


def _step(p, Y, U1, U2, dt, decay, mean_factor):
    V, Om = Y[:, IV], Y[:, IOM]
    e1, e2 = eq.back_emf(p, V, Om)  # eq. (3), held over the step
    i_new, i_mean = [], []
    for i, U, e in ((Y[:, II1], U1, e1), (Y[:, II2], U2, e2)):
        i_ss = (U - e) / p.R
        i_new.append(i_ss + (i - i_ss) * decay)
        i_mean.append(i_ss + (i - i_ss) * mean_factor)
    # eq. (4) decided with the step's mean current, so a wheel breaks away in the step it should
    s1, s2 = _modes(p, V, Om, i_mean[0], i_mean[1])

    def acc(V, Om):
        inst = dynamics.solve(p, V, Om, i_mean[0], i_mean[1], s1, s2)
        return inst.Vdot, inst.Omegadot

    a1, b1 = acc(V, Om)
    a2, b2 = acc(V + dt * a1, Om + dt * b1)
    V_new, Om_new = V + 0.5 * dt * (a1 + a2), Om + 0.5 * dt * (b1 + b2)
    # eq. (4): a rolling wheel does not pass through zero speed within a step; it stops there
    w1_old, w2_old = V + p.l * Om, V - p.l * Om
    w1, w2 = V_new + p.l * Om_new, V_new - p.l * Om_new
    w1 = np.where(s1 * w1 <= 0, 0.0, w1)  # s = 0 (at rest) stays at rest; s w < 0 stops
    w2 = np.where(s2 * w2 <= 0, 0.0, w2)
    V_new, Om_new = (w1 + w2) / 2, (w1 - w2) / (2 * p.l)
    out = Y.copy()
    psi_mid = Y[:, IPSI] + 0.25 * dt * (Om + Om_new)
    V_mid = 0.5 * (V + V_new)
    out[:, IX] += dt * V_mid * np.cos(psi_mid)  # eq. (2)
    out[:, IY] += dt * V_mid * np.sin(psi_mid)
    out[:, IPSI] += 0.5 * dt * (Om + Om_new)
    out[:, IPHI1] += 0.5 * dt * (w1_old + w1) / p.r  # eq. (1)
    out[:, IPHI2] += 0.5 * dt * (w2_old + w2) / p.r
    out[:, IV], out[:, IOM] = V_new, Om_new
    out[:, II1], out[:, II2] = i_new
    return out


def _first_crossings(p, row, t, first):
    for kind, hit in (("liftoff", (row["N1_N"] <= 0) | (row["N2_N"] <= 0)),
                      ("slip_onset", row["slip_margin_eq8"] >= 1.0),
                      ("line_lost", ~(np.abs(row["Delta_raw_m"]) < p.sensor_halfwidth))):
        first[kind] = np.where(np.isnan(first[kind]) & hit, t, first[kind])
