"""Every tolerance of the validation verdicts, with the reason for its size.

A verdict asks: does the paper's formula agree with the full contact model *to within what the
contact model itself can resolve*? So each tolerance is the cross-check's own resolution, measured
on the MuJoCo model (contact compliance, solver settings, signal processing), never the size of
the disagreement being judged.
"""

# Eq. (5) family, errors as a fraction of Ns. MuJoCo reproduces the static loads to 4e-8 Ns
# (docs/mujoco_convergence.md), and when *all* rigid-body effects are put into the balance (5-ext)
# its normal forces follow it to 0.02 % of Ns rms and 0.27 % at most (step-steer: the
# Savitzky-Golay derivative of Omega smears the voltage step over its 80 ms window; s-curve:
# 0.03 %). The tolerances are 10x the rms floor and about 2x the max floor.
EQ5_RMS_TOL = 0.002
EQ5_MAX_TOL = 0.005

# Onset ratios (predicted V|Omega| over MuJoCo's observed one), allowed |ratio - 1|. The ramps are
# quasi-static to 0.5 % of Ns (compare.ramp), slip is detected when a contact point's slip speed
# exceeds 0.02 m/s for 10 ms and lift-off when N < 1 % Ns for 5 ms (mujoco_model.settings); on the
# slowest ramp that delays the observed V|Omega| by well under 1 %; soft-contact creep below the
# threshold shifts it by a few per cent at most. 5 % covers these together.
ONSET_RATIO_TOL = 0.05


# ---- the cross-engine tolerance: measured, from the runs where physics leaves no freedom ----------
CROSS_SETTLE_S = 0.1  # s: the start transient of the static and straight runs is left out


def cross_engine(p, static: dict, straight: dict) -> dict:
    """How far two contact engines disagree where rigid-body mechanics fixes the answer: their
    static wheel loads and their straight-run speed and loads from rest (no turn, so no lateral
    split to choose). `static`, `straight`: {engine: RunResult} for two engines. Returns
    ``{value, unit, components}`` (summary.json ``tolerances``): the largest component, relative
    (loads as a fraction of Ns, speed as a fraction of the run's largest speed)."""
    import numpy as np

    a, b = sorted(static)
    comps = []

    def add(name, run_a, run_b, column, scale, unit):
        t = run_a["t_s"]
        sel = t > CROSS_SETTLE_S
        other = np.interp(t[sel], run_b["t_s"], run_b[column])
        comps.append({"name": name, "value": float(np.max(np.abs(run_a[column][sel] - other)) / scale),
                      "unit": unit, "source": f"{run_a.scenario} runs of {a} and {b}"})

    for k in ("N1_N", "N2_N"):
        add(f"static {k[:2]}", static[a], static[b], k, p.Ns, "1 (of Ns)")
    add("straight V", straight[a], straight[b], "V_m_s", float(np.max(np.abs(straight[a]["V_m_s"]))),
        "1 (of max V)")
    for k in ("N1_N", "N2_N"):
        add(f"straight {k[:2]}", straight[a], straight[b], k, p.Ns, "1 (of Ns)")
    return {"value": max(c["value"] for c in comps), "unit": "1", "components": comps,
            "rule": "the largest component"}


def engines_agree(v_a: dict, v_b: dict, cross: float) -> bool:
    """Two engines' verdicts on the same question agree when they pass or fail alike and their values
    differ by at most the engines' measured disagreement (`cross`, relative) plus each one's own
    resolution (its verdict's tolerance)."""
    if v_a["passed"] != v_b["passed"]:
        return False
    scale = max(abs(v_a["value"]), abs(v_b["value"]))
    return abs(v_a["value"] - v_b["value"]) <= cross * scale + v_a["tolerance"] + v_b["tolerance"]
