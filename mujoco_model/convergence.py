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

The rows are ``convergence_variants``, the single measurements ``convergence_measurements``, the
markdown ``convergence_report``; this module runs them (`study`) and writes the file (`main`).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path as FsPath

import numpy as np

from mujoco_model.convergence_measurements import measurements
from mujoco_model.convergence_report import HEADER, fmt_row, markdown
from mujoco_model.convergence_variants import VARIANTS, logging_overhead, static_errors, step_rate, turn
from mujoco_model.run import run_scenario
from mujoco_model.settings import MujocoSettings
from robot.onsets import OnsetSettings
from robot.params import Params
from robot.scenarios import SCENARIOS


def study(p: Params | None = None) -> dict:
    """Every variant's row, the timestep rows against the finest, the cost of logging, the s-curve
    run and the single measurements."""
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
        print(fmt_row(row), flush=True)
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
