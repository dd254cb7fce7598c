"""Convergence study of the MuJoCo model's solver settings: ``python -m mujoco_model.convergence``.

Prints a table and writes ``docs/mujoco_convergence.md``. Each row changes one setting of the
defaults (`MujocoSettings()`) and measures:

* statics: the relative error of the wheel and caster loads against p.Ns and p.N_caster_static;
* a quasi-steady turn (open loop U1 = 2.6 V, U2 = -1.2 V from a rolling start; averages over
  t = 4..5 s): the roll-moment balance of the rigid robot, N1 - N2 = M h a_y / l with a_y the
  measured lateral acceleration of C1 (our reference, written here; not the analytic package),
  also with the wheels' spin gyroscopic moment Omega Jky (phi1dot + phi2dot) / l that the simple
  balance leaves out; the contact points' creep (slip) speeds; normal-force chatter (standard
  deviation about a quadratic trend); contacts per wheel;
* speed: MuJoCo steps per second of ``mj_step`` alone, and of a whole run (Python control loop,
  sensor, controller, logging included);
* for the timestep rows, the change of V and N1 at t = 5 s against the finest timestep;
* single measurements quoted in docs/mujoco_model.md, among them the normal-force chatter after a
  wheel starts to slide (a quasi-static turn ramp at h = 0.075 m, f = 0.7, R ~ 1 m; `ramp_voltages`),
  for the default contact law and the former one (`FORMER_SOLIMP`).

Onsets (sliding, saturation, lift-off) are the shared definitions of ``robot.onsets``; the
events' structured ``data`` is read, never their text. Nothing here uses the paper's equations
of motion.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path as FsPath

import mujoco
import numpy as np

from mujoco_model.run import Simulation, run, run_scenario
from mujoco_model.settings import MujocoSettings
from robot.onsets import OnsetSettings
from robot.params import Params
from robot.path import s_curve, straight_line
from robot.scenarios import SCENARIOS

TURN_U = (2.6, -1.2)  # V
TURN_START = (0.5, 1.0)  # V (m/s), Omega (rad/s) of the rolling start
TURN_WINDOW = (4.0, 5.0)  # s
# the contact law before commit 86f0b54: the force jumps to dmin = 95 % at first touch
FORMER_SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)
# quasi-static turn ramp at h = 0.075 m, f = 0.7: open-loop voltages (quadratic in t), rolling start
# V = 1.2574 m/s on R = 1 m; the coefficients were tuned by hand so that MuJoCo's measured radius
# V / Omega stays within 1 % of 1 m up to the first sliding onset (reported with the result); they
# bring V |Omega| from 1.58 to ~3.5 m/s^2 at 0.16 m/s^2 per s, so that a wheel starts to slide
RAMP_PARAMS = {"h": 0.075, "f": 0.7}
RAMP_START = (1.2574, 1.2574)  # V (m/s), Omega (rad/s)
RAMP_DURATION_S = 4.07


RAMP_FORMER_VARIANTS: list[tuple[str, dict]] = [
    ("timestep 2.5e-4 s", {"timestep": 2.5e-4}), ("integrator implicit", {"integrator": "implicit"}),
    ("integrator euler", {"integrator": "euler"}), ("cone pyramidal", {"cone": "pyramidal"}),
    ("impratio 1", {"impratio": 1.0}), ("noslip 10", {"noslip_iterations": 10}),
    ("iterations 1000", {"iterations": 1000}), ("solref 0.004 s", {"solref": (0.004, 1.0)}),
    ("solref 0.01 s", {"solref": (0.01, 1.0)}), ("solref dampratio 2", {"solref": (0.002, 2.0)}),
    ("rolling none", {"rolling": "none"}), ("rolling condim6", {"rolling": "condim6"}),
    ("wheel ellipsoid", {"wheel_geom": "ellipsoid"}), ("wheel cylinder", {"wheel_geom": "cylinder"}),
]


def ramp_voltages(p: Params, t: float) -> tuple[float, float]:
    return 7.2 + 1.3 * t + 0.08 * t * t, -5.55 - 1.68 * t - 0.115 * t * t



VARIANTS: list[tuple[str, dict]] = [
    ("default", {}),
    ("timestep 1e-4 s", {"timestep": 1e-4}),
    ("timestep 2.5e-4 s", {"timestep": 2.5e-4}),
    ("timestep 1e-3 s", {"timestep": 1e-3}),
    ("integrator euler", {"integrator": "euler"}),
    ("integrator implicit", {"integrator": "implicit"}),
    ("cone pyramidal", {"cone": "pyramidal"}),
    ("impratio 1", {"impratio": 1.0}),
    ("impratio 100", {"impratio": 100.0}),
    ("noslip 10", {"noslip_iterations": 10}),
    ("solref 0.001 s", {"solref": (0.001, 1.0)}),
    ("solref 0.004 s", {"solref": (0.004, 1.0)}),
    ("solref 0.02 s (MuJoCo default)", {"solref": (0.02, 1.0)}),
    ("solimp MuJoCo default", {"solimp": (0.9, 0.95, 0.001, 0.5, 2.0)}),
    ("solimp former (0.95, 0.99, 0.001)", {"solimp": FORMER_SOLIMP}),
    ("wheel ellipsoid", {"wheel_geom": "ellipsoid"}),
    ("wheel cylinder", {"wheel_geom": "cylinder"}),
    ("wheel cylinder, former solimp", {"wheel_geom": "cylinder", "solimp": FORMER_SOLIMP}),
    ("rolling condim6", {"rolling": "condim6"}),
    ("rolling condim6, former solimp", {"rolling": "condim6", "solimp": FORMER_SOLIMP}),
    ("rolling reaction on chassis", {"rolling_reaction": "chassis"}),
]


def static_errors(p: Params, s: MujocoSettings) -> dict:
    sim = Simulation(p, straight_line(), s)
    for _ in range(200):
        sim.tick(0.0, 0.0)
    mujoco.mj_forward(sim.m, sim.d)
    N1, N2 = sim.normal_forces()
    Nc = sim.d.sensordata[sim.ix.contact[2]][3]
    return {"static_wheel_err": max(abs(N1 - p.Ns), abs(N2 - p.Ns)) / p.Ns,
            "static_caster_err": abs(Nc - p.N_caster_static) / p.N_caster_static}


def _detrended_std(t: np.ndarray, x: np.ndarray) -> float:
    c = np.polyfit(t - t.mean(), x, 2)
    return float(np.std(x - np.polyval(c, t - t.mean())))


def turn(p: Params, s: MujocoSettings) -> dict:
    t0 = time.perf_counter()
    r = run(p, straight_line(), voltages=lambda p, t: TURN_U, duration_s=TURN_WINDOW[1],
            initial_velocity=TURN_START, settings=s)
    wall = time.perf_counter() - t0
    t = r["t_s"]
    sel = (t > TURN_WINDOW[0]) & (t <= TURN_WINDOW[1] + 1e-9)

    def mean(c):
        return float(np.mean(r[c][sel]))

    ay = mean("ay_C1_m_s2")
    dN = mean("N1_N") - mean("N2_N")
    ref = p.M * p.h * ay / p.l
    gyro = mean("Omega_rad_s") * p.Jky * (mean("phi1dot_rad_s") + mean("phi2dot_rad_s")) / p.l
    return {
        "V": mean("V_m_s"), "Omega": mean("Omega_rad_s"), "ay": ay, "dN": dN,
        "roll_err": (dN - ref) / ref, "roll_gyro_err": (dN - ref - gyro) / (ref + gyro),
        "creep_lat": float(np.max(np.abs(np.r_[r["vslip_lat1_m_s"][sel], r["vslip_lat2_m_s"][sel]]))),
        "creep_lat_mean": float(np.mean(np.abs(r["vslip_lat1_m_s"][sel]))),
        "creep_pred": mean("V_m_s") * mean("Omega_rad_s") * s.solimp[1] * s.solref[0] / 2,
        "creep_long": float(np.max(np.abs(np.r_[r["vslip_long1_m_s"][sel], r["vslip_long2_m_s"][sel]]))),
        "chatter": max(_detrended_std(t[sel], r["N1_N"][sel]), _detrended_std(t[sel], r["N2_N"][sel])),
        "contacts": (int(min(r["ncontact1"][sel].min(), r["ncontact2"][sel].min())),
                     int(max(r["ncontact1"][sel].max(), r["ncontact2"][sel].max()))),
        "util_max": float(np.nanmax(np.r_[r["util1"][sel], r["util2"][sel]])),
        "V_end": float(r["V_m_s"][-1]), "N1_end": float(r["N1_N"][-1]),
        "run_steps_per_s": r.extra["mujoco"]["steps_per_second"], "run_wall_s": wall,
        "creep_compliance": r.extra["creep_compliance"],
        "events": [e.kind for e in r.events],
    }


def step_rate(p: Params, s: MujocoSettings, n: int = 4000, repeats: int = 3) -> float:
    """Best of `repeats` timings of ``mj_step`` alone in the turning state (steps per second)."""
    sim = Simulation(p, straight_line(), s)
    sim.place(sim.start, *TURN_START)
    sim.d.ctrl[:2] = TURN_U
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        mujoco.mj_step(sim.m, sim.d, n)
        best = min(best, time.perf_counter() - t0)
    return n / best


def logging_overhead(p: Params, repeats: int = 5) -> dict:
    """Wall time of the stepping loop with the 500 Hz log against the same run without logging
    (best of `repeats`, the two interleaved so that machine load affects both alike)."""
    out = {}
    for label, kw in (("straight (open loop, 5 s)", dict(voltages=lambda p, t: (p.U0, p.U0), duration_s=5.0)),
                      ("s-curve (closed loop, 5 s)", dict(voltages=None, duration_s=5.0))):
        path = straight_line() if label.startswith("straight") else s_curve()
        best = {False: np.inf, True: np.inf}
        for _ in range(repeats):
            for rec in (False, True):
                res = run(p, path, record=rec, **kw)
                best[rec] = min(best[rec], res.extra["mujoco"]["wall_s"])
        out[label] = (best[False], best[True], best[True] / best[False])
    return out


def study(p: Params | None = None) -> dict:
    p = p or Params()
    rows = []
    for name, change in VARIANTS:
        s = MujocoSettings().replace(**change)
        row = {"name": name}
        try:
            row.update(static_errors(p, s))
            row.update(turn(p, s))
            row["mj_steps_per_s"] = step_rate(p, s)
        except Exception as exc:  # a failing variant is a result too
            row["error"] = str(exc)
        rows.append(row)
        print(_fmt_row(row), flush=True)
    finest = next(r for r in rows if r["name"] == "timestep 1e-4 s")
    for r in rows:
        if r["name"].startswith("timestep") or r["name"] == "default":
            r["dV_finest"] = r["V_end"] - finest["V_end"]
            r["dN1_finest"] = r["N1_end"] - finest["N1_end"]
    t0 = time.perf_counter()
    sc = run_scenario(p, SCENARIOS["s-curve"])
    s_curve_wall = time.perf_counter() - t0
    sc_stats = {"max_abs_roll_rad": float(np.abs(sc["roll_rad"]).max()),
                "max_util": float(np.nanmax(np.r_[sc["util1"], sc["util2"]])),
                "max_slip_margin": float(np.nanmax(sc["slip_margin_eq8"])),
                "N_range": (float(min(sc["N1_N"].min(), sc["N2_N"].min())),
                            float(max(sc["N1_N"].max(), sc["N2_N"].max()))),
                "max_abs_vslip_lat": float(np.abs(np.r_[sc["vslip_lat1_m_s"], sc["vslip_lat2_m_s"]]).max()),
                "events": [e.kind for e in sc.events]}
    return {"rows": rows, "logging": logging_overhead(p), "s_curve_wall_s": s_curve_wall, "s_curve": sc_stats,
            "ms": measurements(p),
            "s_curve_sim_s": float(sc["t_s"][-1]), "settings": MujocoSettings().to_dict(),
            "onset_settings": OnsetSettings().to_dict()}


def _first(r, kind: str, wheel: int | None = None):
    """The run's first event of `kind` (of `wheel` if given), or None."""
    return next((e for e in r.events if e.kind == kind and (wheel is None or e.data.get("wheel") == wheel)), None)


def _first_t(r, kind: str, wheel: int | None = None) -> float | None:
    e = _first(r, kind, wheel)
    return None if e is None else e.t_s


def _ev(x) -> str:
    return "none" if x is None else f"t = {x[0]:.3f} s ({x[1]})"


def ramp_chatter(p: Params | None = None) -> dict:
    """Normal-force chatter after the sliding onset on the quasi-static turn ramp (`ramp_voltages`,
    h = 0.075 m, f = 0.7, R ~ 1 m), for the default contact law and the former one. The window
    starts at the default run's first `sliding_onset` (either wheel) and runs to the ramp's end,
    the same for both: with the former law the sliding wheel's contact comes and goes, so that
    the debounced sliding detector may not fire at all. Per wheel: fraction of logged rows with
    N_k < 1 % Ns and the largest N_k in the window."""
    p = (p or Params()).replace(**RAMP_PARAMS)
    runs, walls = {}, {}
    for label, s in (("default", MujocoSettings()), ("former solimp", MujocoSettings(solimp=FORMER_SOLIMP))):
        t0 = time.perf_counter()
        runs[label] = run(p, straight_line(), voltages=ramp_voltages, duration_s=RAMP_DURATION_S,
                          initial_velocity=RAMP_START, settings=s)
        walls[label] = time.perf_counter() - t0
    ref = _first(runs["default"], "sliding_onset")
    t_ref = ref.t_s if ref is not None else float("nan")
    out: dict = {"t_ref": t_ref, "ref_wheel": None if ref is None else ref.data["wheel"],
                 "ref_kind": None if ref is None else ref.data["kind"], "variants": {}}
    for label, r in runs.items():
        t = r["t_s"]
        k = min(int(np.searchsorted(t, t_ref)), len(t) - 1)
        w = t >= t_ref
        low = np.flatnonzero((r["N1_N"] < 0.01 * p.Ns) | (r["N2_N"] < 0.01 * p.Ns))
        out["variants"][label] = {
            "zero_frac": tuple(float(np.mean(r[f"N{j}_N"][w] < 0.01 * p.Ns)) for j in (1, 2)),
            "N_max": tuple(float(r[f"N{j}_N"][w].max()) for j in (1, 2)),
            "N_at_ref": tuple(float(r[f"N{j}_N"][k]) for j in (1, 2)),
            "rows": int(w.sum()), "first_low": float(t[low[0]]) if len(low) else None,
            "radius_at_ref": float(r["V_m_s"][k] / r["Omega_rad_s"][k]), "VOmega_at_ref":
                float(r["V_m_s"][k] * r["Omega_rad_s"][k]),
            "events": [(e.t_s, e.kind, e.data.get("wheel"), e.data.get("kind")) for e in r.events
                       if e.kind in ("saturation", "sliding_onset", "liftoff", "touchdown")],
            "penetration": float(p.r - np.median(r["z_A_m"][t < min(t_ref, t[-1]) - 0.5])),
            # no MuJoCo contact at all for the wheel (not a logging artefact: the contact is absent)
            "no_contact_frac": tuple(float(np.mean(r[f"ncontact{j}"][w] == 0)) for j in (1, 2)),
            "wall_s": walls[label]}
    # the former law with one other setting changed: does any of them remove the chatter?
    out["former_with"] = {}
    for label, change in RAMP_FORMER_VARIANTS:
        r = run(p, straight_line(), voltages=ramp_voltages, duration_s=RAMP_DURATION_S,
                initial_velocity=RAMP_START, settings=MujocoSettings(solimp=FORMER_SOLIMP, **change))
        w = r["t_s"] >= t_ref
        out["former_with"][label] = (max(float(np.mean(r[f"N{j}_N"][w] < 0.01 * p.Ns)) for j in (1, 2)),
                                     max(float(r[f"N{j}_N"][w].max()) for j in (1, 2)))
    return out


def measurements(p: Params | None = None) -> dict:
    """The single measurements quoted in docs/mujoco_model.md."""
    import scipy.linalg

    from mujoco_model.build import build_spec, mass_properties

    p = p or Params()
    out: dict = {"mass": mass_properties(p)}
    sim = Simulation(p, straight_line())
    out["settled_z_A"] = float(sim.d.qpos[2])
    out["hinge_moment"] = (2 * p.delta * p.Ns, p.M * p.g * p.a)
    out["rotor_gyro_ratio"] = p.n * p.Jry / p.Jky
    # coasting with the motors disconnected
    r = run(p, straight_line(), voltages=lambda p, t: (0.0, 0.0), duration_s=1.0,
            initial_velocity=(1.0, 0.0), actuation=False)
    sel = r["t_s"] > 0.1
    dec = float(np.polyfit(r["t_s"][sel], r["V_m_s"][sel], 1)[0])
    ref = float(-(p.delta / p.r) * np.mean(r["N1_N"][sel] + r["N2_N"][sel]) / p.m)
    out["coast"] = (dec, ref, dec / ref - 1, float(r["N1_N"][sel].std()))
    r6 = run(p, straight_line(), voltages=lambda p, t: (0.0, 0.0), duration_s=1.0,
             initial_velocity=(1.0, 0.0), actuation=False, settings=MujocoSettings(rolling="condim6"))
    dec6 = float(np.polyfit(r6["t_s"][sel], r6["V_m_s"][sel], 1)[0])
    ref6 = float(-(p.delta / p.r) * np.mean(r6["N1_N"][sel] + r6["N2_N"][sel]) / p.m)
    out["coast_condim6"] = (dec6, ref6, float(r6["N1_N"][sel].std()), float(np.ptp(r6["N1_N"][sel])))
    r6f = run(p, straight_line(), voltages=lambda p, t: (0.0, 0.0), duration_s=1.0, initial_velocity=(1.0, 0.0),
              actuation=False, settings=MujocoSettings(rolling="condim6", solimp=FORMER_SOLIMP))
    out["coast_condim6_former"] = (float(r6f["N1_N"][sel].std()), float(np.ptp(r6f["N1_N"][sel])))
    # straight run against the closed form
    rs = run_scenario(p, SCENARIOS["straight"])
    K = p.n * p.c / p.r
    A = np.array([[0.0, 2 * K / p.m, -2 * p.delta * p.Ns / (p.r * p.m)],
                  [-K / p.L, -p.R / p.L, p.U0 / p.L], [0.0, 0.0, 0.0]])
    E = scipy.linalg.expm(A * (rs["t_s"][1] - rs["t_s"][0]))  # uniform log grid
    X = np.empty((len(rs["t_s"]), 3))
    x = np.array([0.0, 0.0, 1.0])
    for k in range(len(X)):
        X[k] = x
        x = E @ x
    late = rs["t_s"] > 0.002
    out["straight"] = (float(np.abs(rs["V_m_s"] - X[:, 0]).max()), float(X[-1, 0]),
                       float(np.abs(rs["i1_A"][late] - X[late, 1]).max()),
                       float(np.max(rs["N1_N"] + rs["N2_N"] - 2 * p.Ns)),
                       float(np.abs(rs["vslip_long1_m_s"]).max()))
    # kinematic rolling radius at the end of the straight run: V / mean(phidot) against r and
    # r - penetration / 2 (MuJoCo's contact point sits midway between the surfaces)
    pen = p.r - float(rs["z_A_m"][-1])
    r_kin = float(rs["V_m_s"][-1] / (0.5 * (rs["phi1dot_rad_s"][-1] + rs["phi2dot_rad_s"][-1])))
    out["rolling_radius"] = (r_kin, pen, p.r - pen / 2, float(rs["vslip_long1_m_s"][-1]),
                             float(rs["Fx1_N"][-1]))
    out["straight_creep_compliance"] = rs.extra["creep_compliance"]
    # dcmotor current: locked wheel, exact exponential; rk4 for contrast
    locked = {}
    for integ, dt in (("implicitfast", 5e-4), ("euler", 1e-3), ("rk4", 5e-4), ("rk4", 1e-3)):
        spec = build_spec(p, settings=MujocoSettings(timestep=dt))
        spec.option.integrator = {"implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
                                  "euler": mujoco.mjtIntegrator.mjINT_EULER,
                                  "rk4": mujoco.mjtIntegrator.mjINT_RK4}[integ]
        for name in ("wheel_right_joint", "wheel_left_joint"):
            spec.joint(name).armature = 1e12
        m = spec.compile()
        d = mujoco.MjData(m)
        d.ctrl[:2] = 2.0
        err = 0.0
        for _ in range(int(round(0.002 / dt))):
            mujoco.mj_step(m, d)
            err = max(err, abs(d.act[0] - 2.0 / p.R * (1 - np.exp(-p.R * d.time / p.L))))
        locked[f"{integ} dt={dt:g}"] = (err, float(d.act[0]))
    out["locked"] = locked
    # a sliding inner wheel (h = 0.375 m, f = 0.7, growing voltage difference): chatter
    ramp = lambda p, t: (6 + 3 * t, 6 - 3 * t)  # noqa: E731
    chat = {}
    for label, s in (("default", MujocoSettings()), ("timestep 1e-4", MujocoSettings(timestep=1e-4)),
                     ("former solimp", MujocoSettings(solimp=FORMER_SOLIMP))):
        q = p.replace(h=0.375)
        rr = run(q, straight_line(), voltages=ramp, duration_s=3.6, initial_velocity=(2.0, 0.0), settings=s)
        t = rr["t_s"]
        w_roll = (t > 2.5) & (t < 2.9)
        w_slide = (t > 3.3) & (t < 3.6)
        on = _first(rr, "sliding_onset", 2)
        # roll-moment balance while wheel 2 slides (with the wheels' spin gyroscopic moment)
        ref = q.M * q.h * rr["ay_C1_m_s2"][w_slide] / q.l + rr["Omega_rad_s"][w_slide] * q.Jky * (
            rr["phi1dot_rad_s"][w_slide] + rr["phi2dot_rad_s"][w_slide]) / q.l
        dN = rr["N1_N"][w_slide] - rr["N2_N"][w_slide]
        chat[label] = {
            "std_roll": _detrended_std(t[w_roll], rr["N2_N"][w_roll]),
            "std_slide": _detrended_std(t[w_slide], rr["N2_N"][w_slide]),
            "vslip": float(np.mean(rr["vslip_long2_m_s"][w_slide])),
            "zero_frac": float(np.mean(rr["N2_N"][w_slide] < 0.01 * q.Ns)),
            "N2_range": (float(rr["N2_N"][w_slide].min()), float(rr["N2_N"][w_slide].max())),
            "roll_balance_err": float(np.mean(dN) / np.mean(ref) - 1),
            "onset": None if on is None else (on.t_s, on.data["kind"]),
            "liftoff": _first_t(rr, "liftoff", 2)}
    out["sliding_chatter"] = chat
    # the quasi-static turn ramp (h = 0.075 m, f = 0.7, R ~ 1 m): chatter after the sliding onset
    out["ramp"] = ramp_chatter(p)
    # lift-off and roll-over: h = 0.375 m, f = 2, a = 0.05 m, U = 6 +- 2t V
    lift = {}
    for label, s in (("default", MujocoSettings()), ("former solimp", MujocoSettings(solimp=FORMER_SOLIMP))):
        q = p.replace(h=0.375, f=2.0, a=0.05)
        rl = run(q, straight_line(), voltages=lambda p, t: (6 + 2 * t, 6 - 2 * t), duration_s=4.5,
                 initial_velocity=(2.0, 0.0), settings=s)
        t = rl["t_s"]
        lo, sl, sat = _first(rl, "liftoff"), _first(rl, "sliding_onset"), _first(rl, "saturation")
        low2 = np.flatnonzero(rl["N2_N"] < 0.01 * q.Ns)
        after = t >= (lo.t_s if lo else np.inf)
        lift[label] = {
            "saturation": None if sat is None else (sat.t_s, sat.data["wheel"], sat.data["lateral_share"]),
            "sliding": None if sl is None else (sl.t_s, sl.data["wheel"], sl.data["kind"], sl.data["utilisation"]),
            "liftoff": None if lo is None else (lo.t_s, lo.data["wheel"]),
            "first_N2_low": float(t[low2[0]]) if len(low2) else None,
            "ay_before": None if lo is None else float(rl["ay_C1_m_s2"][max(int(np.searchsorted(t, lo.t_s)) - 5, 0)]),
            "ay_after_max": float(rl["ay_C1_m_s2"][after].max()) if after.any() else None,
            "later": [(e.t_s, e.kind, e.data.get("wheel")) for e in rl.events
                      if e.kind in ("liftoff", "touchdown") and e is not lo],
            "N1_after_min": float(rl["N1_N"][after].min()) if after.any() else None,
            "N2_zero_after": float(np.mean(rl["N2_N"][after] < 0.01 * q.Ns)) if after.any() else None,
            "roll_end": float(rl["roll_rad"][-1]), "roll_max": float(np.abs(rl["roll_rad"]).max()),
            # N2 between its first dip below 1 % Ns and the (debounced) lift-off
            "N2_max_between": float(rl["N2_N"][(t >= t[low2[0]]) & (t < lo.t_s)].max())
            if len(low2) and lo is not None and t[low2[0]] < lo.t_s else None}
    out["liftoff"] = lift
    # wheels spinning on a slippery floor (f = 0.05, U1 = U2 = 6 V)
    spin = {}
    for label, s in (("default", MujocoSettings()), ("timestep 1e-4", MujocoSettings(timestep=1e-4)),
                     ("pyramidal", MujocoSettings(cone="pyramidal")),
                     ("solref 0.02", MujocoSettings(solref=(0.02, 1))),
                     ("former solimp", MujocoSettings(solimp=FORMER_SOLIMP))):
        rs_ = run(p.replace(f=0.05), straight_line(), voltages=lambda p, t: (6.0, 6.0), duration_s=0.5, settings=s)
        w = rs_["t_s"] > 0.1
        spin[label] = {"zero_frac": float(np.mean(rs_["N1_N"][w] < 0.01 * p.Ns)),
                       "N1_max": float(rs_["N1_N"][w].max()), "N1_min": float(rs_["N1_N"][w].min()),
                       "N1_std": float(rs_["N1_N"][w].std()),
                       "vslip": float(np.mean(rs_["vslip_long1_m_s"][w])),
                       # the sliding contact's lift: the wheel sits this much higher than at rest
                       "dz": float(np.mean(rs_["z_A_m"][w]) - rs_["z_A_m"][0]),
                       "events": sorted({e.kind for e in rs_.events} - {"end"})}
    out["spin"] = spin
    # where the rolling-resistance reaction goes: coasting loads
    react = {}
    for rr in ("floor", "chassis"):
        rc = run(p, straight_line(), voltages=lambda p, t: (0.0, 0.0), duration_s=1.0, initial_velocity=(1.0, 0.0),
                 actuation=False, settings=MujocoSettings(rolling_reaction=rr))
        w = rc["t_s"] > 0.1
        react[rr] = (float(rc["N1_N"][w].mean()), float(rc["Ncaster_N"][w].mean()))
    out["reaction"] = react
    return out


def measurements_markdown(ms: dict) -> list[str]:
    mp = ms["mass"]
    c = ms["coast"]
    c6 = ms["coast_condim6"]
    st = ms["straight"]
    lines = [
        "## Single measurements quoted in docs/mujoco_model.md",
        "",
        f"* settled height of A: {ms['settled_z_A']:.8f} m (r = {Params().r} m: the wheels sink "
        f"{(Params().r - ms['settled_z_A']) * 1e6:.2f} um); pitch moment of the two "
        f"hinge reactions of the rolling resistance 2 delta Ns = {ms['hinge_moment'][0]:.4f} N m against "
        f"M g a = {ms['hinge_moment'][1]:.3f} N m; rotor/wheel gyroscopic ratio n Jry / Jky = "
        f"{ms['rotor_gyro_ratio']:.3f}.",
        f"* mass mapping (paper parameters): chassis mass {mp.chassis_mass:.4g} kg at "
        f"({mp.chassis_com[0]:.5f}, {mp.chassis_com[1]:.1f}, {mp.chassis_com[2]:.5f}) m from A, principal "
        f"inertia ({mp.chassis_inertia[0]:.5f}, {mp.chassis_inertia[1]:.5f}, {mp.chassis_inertia[2]:.5f}) kg m^2; "
        f"wheel inertia ({mp.wheel_inertia[0]:.3g}, {mp.wheel_inertia[1]:.3g}, {mp.wheel_inertia[2]:.3g}) kg m^2; "
        f"armature {mp.armature:.3g} kg m^2.",
        f"* coasting from 1 m/s, motors disconnected: deceleration {c[0]:.6f} m/s^2 against "
        f"-(delta/r)(N1+N2)/m = {c[1]:.6f} m/s^2 (relative difference {c[2]:+.1e}); std of N1 {c[3]:.1e} N.",
        f"* the same with condim 6 rolling friction: deceleration {c6[0]:.5f} against {c6[1]:.5f} m/s^2 "
        f"(relative difference {c6[0] / c6[1] - 1:+.1e}); std of N1 {c6[2]:.3g} N, peak-to-peak {c6[3]:.3g} N "
        f"(static load {Params().Ns:.4g} N); with the former solimp: std of N1 "
        f"{ms['coast_condim6_former'][0]:.3g} N, peak-to-peak {ms['coast_condim6_former'][1]:.3g} N.",
        f"* straight run (U1 = U2 = U0, 5 s) against the closed form: max |dV| = {st[0]:.2e} m/s (final V "
        f"{st[1]:.4f} m/s), max |di| = {st[2]:.2e} A after 2 ms; N1 + N2 exceeds 2 Ns by up to {st[3]:.3f} N "
        f"(load transfer from the caster under traction); longitudinal creep <= {st[4]:.1e} m/s.",
        "* locked-wheel voltage step (2 V), max |i - U/R (1 - exp(-R t/L))| over 2 ms, and i at 2 ms: "
        + "; ".join(f"{k}: {e:.1e} A, i = {i:.4g} A" for k, (e, i) in ms["locked"].items()) + ".",
    ]
    rk = ms["rolling_radius"]
    cc = ms["straight_creep_compliance"]
    lines.append(f"* kinematic rolling radius at the end of the straight run: V / mean(phidot) = {rk[0]:.7f} m against "
                 f"r = {Params().r} m and r - penetration / 2 = {rk[2]:.7f} m (penetration {rk[1] * 1e6:.2f} um; "
                 f"longitudinal slip {rk[3]:.2e} m/s at Fx1 = {rk[4]:.3f} N); creep compliance measured by "
                 f"`robot.onsets` on that run: longitudinal {cc['wheel1_long_m_s_per_N']:.3g} m/s per N.")
    lines.append("* sliding inner wheel (h = 0.375 m, f = 0.7, U = 6 +- 3t V from 2 m/s): first `sliding_onset` of "
                 "wheel 2; std of N2 (about a quadratic trend) while rolling (t = 2.5..2.9 s) and while wheel 2 "
                 "slides (t = 3.3..3.6 s); in the sliding window: fraction of rows with N2 < 1 % Ns, range of N2, "
                 "mean longitudinal slip speed of wheel 2, roll-moment balance error of the mean N1 - N2 against "
                 "M h a_y / l + Omega Jky (phi1dot + phi2dot) / l; first `liftoff` of wheel 2: "
                 + "; ".join(f"{k}: onset {_ev(c['onset'])}, std {c['std_roll']:.3g} N / {c['std_slide']:.3g} N, "
                             f"{c['zero_frac']:.3f}, {c['N2_range'][0]:.3g}..{c['N2_range'][1]:.4g} N, "
                             f"{c['vslip']:.3g} m/s, {c['roll_balance_err']:+.2e}, liftoff "
                             + ("none" if c["liftoff"] is None else f"t = {c['liftoff']:.3f} s")
                             for k, c in ms["sliding_chatter"].items()) + ".")
    rp = ms["ramp"]
    lines.append(f"* quasi-static turn ramp (h = {RAMP_PARAMS['h']} m, f = {RAMP_PARAMS['f']}, open-loop "
                 f"`ramp_voltages`, rolling start V = {RAMP_START[0]} m/s, Omega = {RAMP_START[1]} rad/s, "
                 f"{RAMP_DURATION_S} s): the default's first `sliding_onset` is wheel {rp['ref_wheel']} "
                 f"({rp['ref_kind']}) at t = {rp['t_ref']:.3f} s; from then to the end, per wheel, the fraction of "
                 "logged rows with N_k < 1 % Ns and the largest N_k; the measured radius V / Omega and V Omega at "
                 "that instant; the first row with a wheel below 1 % Ns; the onset events; the settled "
                 "penetration r - z_A; wall time:")
    for k, v in rp["variants"].items():
        evs = ", ".join(f"{kind} {w}{'' if sub is None else ' ' + sub} {t:.3f} s" for t, kind, w, sub in v["events"])
        lines.append(f"  * {k}: N1 {v['zero_frac'][0]:.3f} / max {v['N_max'][0]:.4g} N, N2 {v['zero_frac'][1]:.3f} / "
                     f"max {v['N_max'][1]:.4g} N ({v['rows']} rows; at the onset N = {v['N_at_ref'][0]:.3f}, "
                     f"{v['N_at_ref'][1]:.3f} N); radius {v['radius_at_ref']:.4f} m, V Omega "
                     f"{v['VOmega_at_ref']:.3f} m/s^2; first N_k < 1 % Ns: "
                     + ("none" if v["first_low"] is None else f"t = {v['first_low']:.3f} s")
                     + f"; events: {evs or 'none'}; rows without any MuJoCo contact of wheel 1 / 2: "
                     f"{v['no_contact_frac'][0]:.3f} / {v['no_contact_frac'][1]:.3f}; penetration "
                     f"{v['penetration'] * 1e6:.2f} um; wall {v['wall_s']:.2f} s.")
    lines.append("  * the former law with one other setting changed (same window; larger of the two wheels' "
                 "fractions of rows with N_k < 1 % Ns, largest N_k): "
                 + "; ".join(f"{k}: {z:.3f}, {mx:.4g} N" for k, (z, mx) in rp["former_with"].items()) + ".")
    lines.append("* lift-off and roll-over (h = 0.375 m, f = 2, a = 0.05 m, U = 6 +- 2t V from 2 m/s): first "
                 "`saturation` (wheel, lateral share), first `sliding_onset` (wheel, kind, utilisation), first "
                 "`liftoff`, first row with N2 < 1 % Ns, lateral acceleration of C1 10 ms before the lift-off "
                 "and its largest value after it, later lift-off/touchdown events, after the lift-off the "
                 "fraction of rows with N2 < 1 % Ns and the smallest N1; largest N2 between its first dip "
                 "below 1 % Ns and the lift-off; roll at 4.5 s and largest |roll|:")
    for k, v in ms["liftoff"].items():
        sat, sl, lo = v["saturation"], v["sliding"], v["liftoff"]
        lines.append(
            f"  * {k}: saturation " + ("none" if sat is None else f"wheel {sat[1]} t = {sat[0]:.3f} s "
                                       f"(share {sat[2]:.2f})")
            + "; sliding_onset " + ("none" if sl is None else f"wheel {sl[1]} {sl[2]} t = {sl[0]:.3f} s "
                                    f"(utilisation {sl[3]:.3f})")
            + "; liftoff " + ("none" if lo is None else f"wheel {lo[1]} t = {lo[0]:.3f} s")
            + "; first N2 < 1 % Ns " + ("none" if v["first_N2_low"] is None else f"t = {v['first_N2_low']:.3f} s")
            + ("" if v["ay_before"] is None else f"; a_y {v['ay_before']:.3f} m/s^2 before, max "
               f"{v['ay_after_max']:.3f} after")
            + "; later: " + (", ".join(f"{kind} {w} {t:.3f} s" for t, kind, w in v["later"]) or "none")
            + ("" if v["N2_zero_after"] is None else f"; after lift-off N2 < 1 % Ns in {v['N2_zero_after']:.2f} "
               f"of the rows, min N1 {v['N1_after_min']:.3f} N")
            + ("" if v["N2_max_between"] is None else f"; N2 up to {v['N2_max_between']:.3f} N before the lift-off")
            + f"; roll at 4.5 s {v['roll_end']:.4g} rad, max |roll| {v['roll_max']:.4g} rad.")
    lines.append("* wheels spinning on a slippery floor (f = 0.05, U1 = U2 = 6 V, t = 0.1..0.5 s): fraction of "
                 "rows with N1 < 1 % Ns, range and std of N1, mean longitudinal slip speed, mean height of A "
                 "above its height at rest, onset events: "
                 + "; ".join(f"{k}: {v['zero_frac']:.3f}, {v['N1_min']:.4g}..{v['N1_max']:.4g} N, std "
                             f"{v['N1_std']:.3g} N, {v['vslip']:.3g} m/s, {v['dz'] * 1e6:+.2f} um, "
                             f"{', '.join(v['events']) or 'none'}" for k, v in ms["spin"].items()) + ".")
    lines.append("* coasting from 1 m/s, mean N1 and caster load by where the rolling-resistance reaction goes: "
                 + "; ".join(f"{k}: {a:.4f} N, {b:.4f} N" for k, (a, b) in ms["reaction"].items())
                 + f" (statics: {Params().Ns:.4f} N, {Params().N_caster_static:.4f} N).")
    return lines


HEADER = ("| variant | static wheel err | static caster err | roll err (M h a_y / l) | roll err (+ gyro) | "
          "lat. creep m/s | long. creep m/s | N chatter N | contacts/wheel | mj_step/s | run steps/s |")


def _fmt_row(r: dict) -> str:
    if "error" in r:
        return f"| {r['name']} | failed: {r['error']} |"
    return (f"| {r['name']} | {r['static_wheel_err']:.1e} | {r['static_caster_err']:.1e} | "
            f"{r['roll_err']:+.2e} | {r['roll_gyro_err']:+.1e} | {r['creep_lat']:.2e} | {r['creep_long']:.1e} | "
            f"{r['chatter']:.1e} | {r['contacts'][0]}-{r['contacts'][1]} | {r['mj_steps_per_s']:.0f} | "
            f"{r['run_steps_per_s']:.0f} |")


def markdown(res: dict) -> str:
    rows = res["rows"]
    d = rows[0]
    p = Params()
    by = {r["name"]: r for r in rows}
    lines = [
        "# MuJoCo model: convergence study of the solver settings",
        "",
        "Generated by `python -m mujoco_model.convergence` (do not edit by hand). Paper parameters;",
        "each row changes one setting of the defaults `MujocoSettings()`:",
        "",
        "```",
        *(f"{k} = {v}" for k, v in res["settings"].items()),
        "```",
        "",
        "Onsets (`sliding_onset`, `saturation`, `liftoff`, `touchdown`) are detected by `robot/onsets.py` "
        "with `OnsetSettings()`:",
        "",
        "```",
        *(f"{k} = {v}" for k, v in res["onset_settings"].items()),
        "```",
        "",
        "Metrics: *static err*: relative error of the wheel loads against Ns = "
        f"{p.Ns:.4f} N and of the caster load against {p.N_caster_static:.4f} N after settling; "
        f"*roll err*: quasi-steady turn (U1 = {TURN_U[0]} V, U2 = {TURN_U[1]} V, rolling start V = "
        f"{TURN_START[0]} m/s, Omega = {TURN_START[1]} rad/s, averages over t = {TURN_WINDOW[0]}..{TURN_WINDOW[1]} s),"
        " relative error of the measured N1 - N2 against the roll-moment balance of the rigid robot "
        "M h a_y / l (a_y: measured lateral acceleration of C1), and against that balance plus the wheels' "
        "spin gyroscopic moment Omega Jky (phi1dot + phi2dot) / l; *creep*: largest contact-point slip "
        "speed of a wheel that should not slip, lateral and longitudinal; *N chatter*: standard deviation "
        "of N1, N2 about a quadratic trend in the window; *contacts/wheel*: MuJoCo contacts per wheel "
        "(min-max); *mj_step/s*: MuJoCo steps per second of `mj_step` alone; *run steps/s*: of the whole "
        "run including the Python control loop and logging.",
        "",
        HEADER,
        "|" + "---|" * 11,
        *(_fmt_row(r) for r in rows),
        "",
        f"In the default run the turn has V = {d['V']:.3f} m/s, Omega = {d['Omega']:.3f} rad/s, "
        f"a_y = {d['ay']:.3f} m/s^2, N1 - N2 = {d['dN']:.4f} N, largest friction utilisation "
        f"{d['util_max']:.3f}.",
        "",
        "## Timestep convergence (change at t = 5 s against timestep 1e-4 s)",
        "",
        "| variant | dV m/s | dN1 N |",
        "|---|---|---|",
        *(f"| {r['name']} | {r['dV_finest']:+.2e} | {r['dN1_finest']:+.2e} |" for r in rows if "dV_finest" in r),
        "",
        "## Cost of logging (best of 5 interleaved wall times of the stepping loop, 500 Hz log vs none)",
        "",
        "| run | no log s | 500 Hz log s | ratio |",
        "|---|---|---|---|",
        *(f"| {k} | {a:.3f} | {b:.3f} | {c:.2f} |" for k, (a, b, c) in res["logging"].items()),
        "",
        f"The paper's s-curve run ({res['s_curve_sim_s']:.2f} s simulated) takes {res['s_curve_wall_s']:.2f} s "
        "of wall time with the defaults. In it: max |roll| "
        f"{res['s_curve']['max_abs_roll_rad']:.2e} rad, max friction utilisation {res['s_curve']['max_util']:.3f}, "
        f"max slip_margin_eq8 {res['s_curve']['max_slip_margin']:.3f}, wheel loads "
        f"{res['s_curve']['N_range'][0]:.3f}..{res['s_curve']['N_range'][1]:.3f} N, max lateral creep "
        f"{res['s_curve']['max_abs_vslip_lat']:.2e} m/s, events: {', '.join(res['s_curve']['events'])}.",
        "",
        "## Reading the table",
        "",
        f"* The roll balance without the gyroscopic term is off by {d['roll_err']:+.2%} in every row: that "
        f"is physics the simple balance leaves out (wheel spin gyroscopics), not solver error; with it the "
        f"default's error is {d['roll_gyro_err']:+.1e}, against -penetration / (2 h) = "
        f"{-(p.r - res['ms']['settled_z_A']) / (2 * p.h):+.2e} (settled penetration "
        f"{(p.r - res['ms']['settled_z_A']) * 1e6:.2f} um): MuJoCo's contact point sits midway between the "
        "surfaces, half the penetration below the floor, so the lateral forces act on a lever arm "
        "h - penetration / 2 (the balance uses h).",
        f"* Lateral creep is set by the contact time constant (solref): {by['solref 0.001 s']['creep_lat']:.2e} m/s "
        f"at 0.001 s, {d['creep_lat']:.2e} at the default 0.002 s, {by['solref 0.004 s']['creep_lat']:.2e} at "
        f"0.004 s, {by['solref 0.02 s (MuJoCo default)']['creep_lat']:.2e} at 0.02 s; it hardly depends on "
        "impratio or noslip. Mean lateral creep against V Omega dmax timeconst / 2 (the speed at which "
        "the contact's velocity damping b = 2 / (dmax timeconst) balances the lateral acceleration V Omega "
        "of the wheel's contact point, which MuJoCo's velocity-level friction constraint does not see): "
        + ", ".join(f"{r['name']}: {r['creep_lat_mean']:.3e} vs {r['creep_pred']:.3e}" for r in rows
                    if r['name'].startswith('solref') or r['name'] == 'default')
        + "; measured minus predicted: "
        + ", ".join(f"{r['name']}: {r['creep_lat_mean'] - r['creep_pred']:+.2e}" for r in rows
                    if r['name'].startswith(('solref', 'solimp')) or r['name'] == 'default') + " m/s.",
        f"* Cylinder wheels give {by['wheel cylinder']['contacts'][0]}-{by['wheel cylinder']['contacts'][1]} "
        "contacts per wheel; sphere and ellipsoid give one.",
        f"* condim 6 rolling friction: normal-force chatter {by['rolling condim6'].get('chatter', float('nan')):.2g} N "
        f"(default {d['chatter']:.1e} N), lateral creep "
        f"{by['rolling condim6'].get('creep_lat', float('nan')):.2g} m/s, roll balance (+ gyro) "
        f"{by['rolling condim6'].get('roll_gyro_err', float('nan')):+.1e}.",
        "* Creep compliance of the turn's wheels as measured by `robot.onsets` (median |v_slip| / |F| "
        "where a wheel rolls far inside its friction circle; the reference of the sliding threshold), "
        "longitudinal / lateral, m/s per N: "
        + "; ".join(f"{r['name']}: {r['creep_compliance']['wheel1_long_m_s_per_N']:.3g} / "
                    f"{r['creep_compliance']['wheel1_lat_m_s_per_N']:.3g}" for r in rows
                    if "creep_compliance" in r and (r["name"] == "default" or r["name"].startswith(("solimp",
                                                                                                   "impratio"))))
        + ".",
        "* Onset events in the turn (any row other than `end` and `line_lost`): "
        + ("; ".join(f"{r['name']}: {', '.join(k for k in r['events'] if k not in ('end', 'line_lost'))}"
                     for r in rows if any(k not in ("end", "line_lost") for k in r.get("events", [])))
           or "none") + ".",
        "",
        *measurements_markdown(res["ms"]),
    ]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(FsPath(__file__).resolve().parent.parent / "docs" / "mujoco_convergence.md"))
    args = ap.parse_args(argv)
    print(HEADER)
    res = study()
    md = markdown(res)
    FsPath(args.out).parent.mkdir(parents=True, exist_ok=True)
    FsPath(args.out).write_text(md)
    print(md)
    print(f"written {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
