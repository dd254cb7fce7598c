"""The cross-engine tolerance and the rule for two engines' agreement.

A verdict asks: does the paper's formula agree with the full contact model *to within what the
cross-check itself can resolve*? Every tolerance is therefore measured (`compare.resolution`: what
changes when it should not matter), never stated and never the size of the disagreement it judges.
This module measures the one that compares the engines with each other.
"""

import numpy as np

# ---- the cross-engine tolerance: measured, from the runs where physics leaves no freedom ----------
CROSS_SETTLE_S = 0.1  # s: the start transient of the static and straight runs is left out


def cross_engine(p, static: dict, straight: dict) -> dict:
    """How far two contact engines disagree where rigid-body mechanics fixes the answer: their
    static wheel loads and their straight-run speed and loads from rest (no turn, so no lateral
    split to choose). `static`, `straight`: {engine: RunResult} for two engines. Returns
    ``{value, unit, components}`` (summary.json ``tolerances``): the largest component, relative
    (loads as a fraction of Ns, speed as a fraction of the run's largest speed)."""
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
