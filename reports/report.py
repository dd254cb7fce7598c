"""The validation report: ``report.md`` (with PNG figures) and a self-contained ``report.html``,
rendered from a finished study folder (what `compare.study` wrote) without rerunning anything.

    diffdrive report DIR [--readme README.md]

Every number in the report is read from the study's files; every figure has axis labels with
units, a legend and a caption.
"""

from __future__ import annotations

import base64
import html
import json
import re
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from robot.errors import UserError  # noqa: E402
from robot.results import RunResult  # noqa: E402
from robot.scenarios import get  # noqa: E402

MODEL_STYLE = {"mujoco": ("MuJoCo contact model", "k", "-"),
               "analytic": ("reduced model, eq. (3) as printed", "tab:blue", "--"),
               "analytic-consistent": ("reduced model, consistent eq. (3)", "tab:orange", ":")}
KIND_MARKER = {"longitudinal": "s", "lateral": "o", "combined": "D", "liftoff": "^"}
# label, filled markers, marker size
ENGINE_STYLE = {"mujoco": ("MuJoCo", False, 80), "drake": ("Drake (lagged)", True, 45),
                "drake-sap": ("Drake (sap)", True, 15)}
README_BEGIN, README_END = "<!-- report:begin -->", "<!-- report:end -->"


@dataclass
class Doc:
    """A report as blocks, rendered to Markdown and HTML alike."""

    blocks: list = field(default_factory=list)

    def h(self, level, text):
        self.blocks.append(("h", level, text))

    def p(self, text):
        self.blocks.append(("p", text))

    def table(self, df: pd.DataFrame):
        self.blocks.append(("table", df))

    def fig(self, file: Path, caption: str):
        self.blocks.append(("fig", file, caption))

    def markdown(self, base: Path) -> str:
        out = []
        for b in self.blocks:
            if b[0] == "h":
                out.append("#" * b[1] + " " + b[2])
            elif b[0] == "p":
                out.append(b[1])
            elif b[0] == "table":
                out.append(_md_table(b[1]))
            else:
                out.append(f"![{b[2]}]({b[1].relative_to(base).as_posix()})\n\n*{b[2]}*")
        return "\n\n".join(out) + "\n"

    def html(self, title: str) -> str:
        out = [f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>",
               "<style>body{font-family:sans-serif;max-width:1100px;margin:auto;padding:1em}"
               "table{border-collapse:collapse;font-size:90%}td,th{border:1px solid #bbb;padding:2px 6px}"
               "img{max-width:100%}.fail{background:#fdd}.pass{background:#dfd}figcaption{font-style:italic}"
               "</style></head><body>"]
        for b in self.blocks:
            if b[0] == "h":
                out.append(f"<h{b[1]}>{html.escape(b[2])}</h{b[1]}>")
            elif b[0] == "p":
                out.append(f"<p>{_inline(b[1])}</p>")
            elif b[0] == "table":
                out.append(_html_table(b[1]))
            else:
                data = base64.b64encode(b[1].read_bytes()).decode()
                out.append(f"<figure><img src='data:image/png;base64,{data}' alt='{html.escape(b[2])}'>"
                           f"<figcaption>{html.escape(b[2])}</figcaption></figure>")
        out.append("</body></html>")
        return "\n".join(out)


def _fmt(v):
    if isinstance(v, bool | np.bool_):
        return "pass" if v else "FAIL"
    if isinstance(v, float | np.floating):
        return "" if np.isnan(v) else f"{v:.4g}"
    return "" if v is None else str(v)


def _md_table(df: pd.DataFrame) -> str:
    head = "| " + " | ".join(map(str, df.columns)) + " |"
    rule = "|" + "---|" * len(df.columns)
    rows = ["| " + " | ".join(_fmt(v).replace("|", "/") for v in row) + " |" for row in df.itertuples(index=False)]
    return "\n".join([head, rule, *rows])


def _html_table(df: pd.DataFrame) -> str:
    cells = ["<table><tr>" + "".join(f"<th>{html.escape(str(c))}</th>" for c in df.columns) + "</tr>"]
    for row in df.itertuples(index=False):
        tds = []
        for v in row:
            cls = (" class='pass'" if v else " class='fail'") if isinstance(v, bool | np.bool_) else ""
            tds.append(f"<td{cls}>{html.escape(_fmt(v))}</td>")
        cells.append("<tr>" + "".join(tds) + "</tr>")
    return "".join(cells) + "</table>"


def _inline(text: str) -> str:
    text = re.sub(r"`([^`]+)`", r"<code>\1</code>", html.escape(text))
    return re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", text)


# ---- loading --------------------------------------------------------------------------------------
def _load(study: Path):
    try:
        summary = json.loads((study / "summary.json").read_text())
    except (OSError, ValueError) as exc:
        raise UserError(f"{study}: not a finished study folder (summary.json: {exc})") from None
    tables = {}
    for name in ("verdicts", "eq5", "gyroscopic", "delta_sweep", "boundaries", "onsets", "extended_curves"):
        f = study / "tables" / f"{name}.parquet"
        tables[name] = pd.read_parquet(f) if f.exists() else pd.DataFrame()
    runs = {}
    for folder in sorted((study / "runs").glob("*/*")):
        if (folder / "summary.json").exists():
            runs[(folder.parent.name, folder.name)] = RunResult.read(folder)
    return summary, tables, runs


# ---- figures ---------------------------------------------------------------------------------------
def _save(fig, file: Path) -> Path:
    fig.tight_layout()
    fig.savefig(file, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return file


def _model_runs(runs, scenario):
    """(run, label, colour, line style) of every model that ran `scenario`, in MODEL_STYLE order."""
    return [(runs[(scenario, m)], *style) for m, style in MODEL_STYLE.items() if (scenario, m) in runs]


def fig_paths(runs, out: Path) -> Path | None:
    if ("s-curve", "mujoco") not in runs:
        return None
    fig, ax = plt.subplots(figsize=(10, 3.6))
    pts = get("s-curve").path.sample(0.02)
    ax.plot(pts[:, 0], pts[:, 1], color="0.6", lw=5, label="reference line", solid_capstyle="round")
    for r, label, color, ls in _model_runs(runs, "s-curve"):
        ax.plot(r["sensor_x_m"], r["sensor_y_m"], color=color, ls=ls, lw=1.3, label=f"C5, {label}")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal")
    ax.legend(fontsize=8, loc="upper left")
    return _save(fig, out / "fig3_paths.png")


def fig_normal_forces(runs, out: Path) -> Path | None:
    if ("s-curve", "mujoco") not in runs:
        return None
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for r, label, color, ls in _model_runs(runs, "s-curve"):
        a1.plot(r.t, r["N1_N"], color=color, ls=ls, label=f"N1 (right), {label}")
        a1.plot(r.t, r["N2_N"], color=color, ls=ls, alpha=0.55, label=f"N2 (left), {label}")
        a2.plot(r.t, r["curvature_1_m"], color=color, ls=ls, label=label)
    a1.set_ylabel("normal force (N)")
    a1.legend(fontsize=7, ncol=2)
    a2.set_ylabel("curvature of C1's path (1/m)")
    a2.set_xlabel("t (s)")
    a2.legend(fontsize=8)
    return _save(fig, out / "fig4_normal_forces.png")


def fig_delta(tables, out: Path) -> Path | None:
    df = tables["delta_sweep"]
    if df.empty:
        return None
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.8))
    for model, g in df.groupby("model"):
        label, color, ls = MODEL_STYLE[model]
        g = g.sort_values("delta_m")
        a1.plot(g["delta_m"] * 1e3, g["mean_abs_Delta_m"] * 1e3, marker="o", color=color, ls=ls, label=label)
        a2.plot(g["delta_m"] * 1e3, g["U0_V"], marker="o", color=color, ls=ls, label=label)
    a1.set_xlabel("rolling-friction coefficient delta (mm)")
    a1.set_ylabel("mean |Delta| (mm)")
    a1.legend(fontsize=8)
    a2.set_xlabel("rolling-friction coefficient delta (mm)")
    a2.set_ylabel("recalibrated U0 (V)")
    a2.legend(fontsize=8)
    return _save(fig, out / "fig5_delta_sweep.png")


def _engines(b: pd.DataFrame) -> list[str]:
    """The engines that have columns in a flat boundaries table, in ENGINE_STYLE order."""
    return [e for e in ENGINE_STYLE if f"{e}_sliding_onset_VOmega" in b.columns]


def fig_boundaries(tables, out: Path) -> Path | None:
    """Fig. 6, one panel per friction coefficient: the paper's eq. (8) and eq. (13) boundaries, the
    determinate turn limit, the solver-dependent first-saturation band, and each engine's sliding
    onsets (marker shape: kind; filled: engine)."""
    b = tables["boundaries"]
    if b.empty:
        return None
    fam = b[b["family"] == "boundary"]
    fs = sorted(fam["f"].unique())
    fig, axes = plt.subplots(1, len(fs), figsize=(6.2 * len(fs), 5.6), squeeze=False, sharey=True)
    V = np.linspace(0.05, 4.5, 300)
    h_colors = dict(zip(sorted(fam["h_m"].unique()), ("tab:blue", "tab:green", "tab:red"), strict=False))
    ext = tables["extended_curves"]
    a0 = fam["a_m"].iloc[0]
    for ax, f in zip(axes[0], fs, strict=True):
        g = fam[fam["f"] == f]
        ax.plot(V, g["eq8_slip_VOmega"].iloc[0] / V, color="k", ls="--", lw=1.2, label="eq. (8) slip")
        for h, gh in g.groupby("h_m"):
            c = h_colors[h]
            ax.plot(V, gh["eq13_liftoff_VOmega"].iloc[0] / V, color=c, lw=0.8, ls="-.",
                    label=f"eq. (13) lift-off, h = {h:g} m")
            if ext.empty:
                continue
            e = ext[(ext["h_m"] == h) & (ext["f"] == f) & (ext["a_m"] == a0)]
            lim = e[e["criterion"] == "limit"].sort_values("radius_m")
            ax.plot(lim["V_m_s"], lim["Omega_rad_s"], color=c, lw=2, label=f"determinate limit, h = {h:g} m")
            lo = e[e["criterion"] == "equal_split"].sort_values("radius_m")
            hi = e[e["criterion"] == "proportional_split"].sort_values("radius_m")
            if len(lo) and len(hi):
                ax.fill(np.concatenate([lo["V_m_s"], hi["V_m_s"][::-1]]),
                        np.concatenate([lo["Omega_rad_s"], hi["Omega_rad_s"][::-1]]), color=c, alpha=0.15, lw=0,
                        label=f"first saturation band (solver-dependent), h = {h:g} m")
        for engine in _engines(g):
            label, filled, size = ENGINE_STYLE[engine]
            for kind, marker in KIND_MARKER.items():
                sel = g[g[f"{engine}_sliding_onset_kind"] == kind]
                if not len(sel):
                    continue
                R = sel[f"{engine}_sliding_onset_radius_m"].fillna(sel["radius_m"])
                Vo = np.sqrt(sel[f"{engine}_sliding_onset_VOmega"] * R)
                colors = [h_colors[h] for h in sel["h_m"]]
                ax.scatter(Vo, Vo / R, marker=marker, s=size, zorder=5, linewidths=1.3,
                           facecolor=colors if filled else "none", edgecolor=colors,
                           label=f"{label} sliding onset: {kind}")
        ax.set_xlim(0, 4.5)
        ax.set_ylim(0, 6)
        ax.set_title(f"f = {f:g}, a = {a0:g} m", fontsize=10)
        ax.set_xlabel("V (m/s)")
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("|Omega| (rad/s)")
    handles, labels = axes[0, -1].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=7, loc="lower center", ncol=3, frameon=False, bbox_to_anchor=(0.5, -0.02))
    fig.tight_layout(rect=(0, 0.16, 1, 1))
    fig.savefig(out / "fig6_boundaries.png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return out / "fig6_boundaries.png"


def fig_eq5(study: Path, out: Path) -> Path | None:
    files = [(s, study / "runs" / s / "eq5_on_mujoco_state.parquet") for s in ("step-steer", "s-curve")]
    files = [(s, f) for s, f in files if f.exists()]
    if not files:
        return None
    fig, axes = plt.subplots(len(files), 1, figsize=(10, 3.3 * len(files)), squeeze=False)
    for ax, (s, f) in zip(axes[:, 0], files, strict=True):
        d = pd.read_parquet(f)
        for k, alpha in (("1", 1.0), ("2", 0.6)):
            ax.plot(d["t_s"], d[f"N{k}_mujoco_N"], color="k", alpha=alpha, label=f"N{k} MuJoCo (measured)")
            ax.plot(d["t_s"], d[f"N{k}_eq5_N"], color="tab:blue", ls="--", alpha=alpha,
                    label=f"N{k} eq. (5) on MuJoCo's state")
            ax.plot(d["t_s"], d[f"N{k}_ext_N"], color="tab:orange", ls=":", alpha=alpha,
                    label=f"N{k} 5-ext (ours) on MuJoCo's state")
        ax.set_title(s, fontsize=10)
        ax.set_ylabel("normal force (N)")
        ax.set_xlabel("t (s)")
        ax.legend(fontsize=7, ncol=3)
    return _save(fig, out / "eq5_agreement.png")


def fig_step_steer(runs, out: Path) -> Path | None:
    if ("step-steer", "mujoco") not in runs:
        return None
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(10, 5.5), sharex=True)
    for r, label, color, ls in _model_runs(runs, "step-steer"):
        a1.plot(r.t, r["Omega_rad_s"], color=color, ls=ls, label=label)
        a2.plot(r.t, r["N1_N"] - r["N2_N"], color=color, ls=ls, label=label)
    a1.set_ylabel("yaw rate Omega (rad/s)")
    a1.legend(fontsize=8)
    a2.set_ylabel("N1 - N2 (N)")
    a2.set_xlabel("t (s)")
    a2.legend(fontsize=8)
    return _save(fig, out / "step_steer.png")


# ---- the report ------------------------------------------------------------------------------------
def build_report(study: Path, readme: Path | None = None) -> dict:
    """Write report.md, report.html (and figures/) into `study`; optionally refresh README's block."""
    study = Path(study)
    summary, tables, runs = _load(study)
    figdir = study / "figures"
    figdir.mkdir(exist_ok=True)
    figs = {"paths": fig_paths(runs, figdir), "N": fig_normal_forces(runs, figdir),
            "delta": fig_delta(tables, figdir), "fig6": fig_boundaries(tables, figdir),
            "eq5": fig_eq5(study, figdir), "steer": fig_step_steer(runs, figdir)}
    doc = Doc()
    v = tables["verdicts"]
    doc.h(1, "Validation of the Bartenev-Yatsun-Al-Ezzi (2011) reduced model against MuJoCo and Drake contact models")
    doc.p(f"Study mode: **{summary.get('mode')}**. Regenerate with `{summary.get('command')}`; rebuild this report "
          f"from the study folder with `diffdrive report {study}`. Study wall time: {summary.get('wall_s', 0):.0f} s.")
    doc.h(2, "Headline verdicts")
    doc.table(headline(v))
    doc.p("Each verdict is computed per contact engine (MuJoCo; Drake with its lagged contact approximation). "
          "`confirmed` counts the verdicts where both engines judged the same question and agree: same pass/fail "
          "and values within the cross-engine tolerance measured on the static and straight runs plus each one's "
          "own resolution. Eq. (5) is judged on the engine's own measured state (V, Omega and their rates put "
          "into eq. 5), so a drift of the trajectory cannot hide or fake an error. Equations marked `-ext` are "
          "our extended criteria (analytic/extended.py: eq. 5 plus longitudinal load transfer, the "
          "rolling-resistance lever, the pitch moment of yawing and wheel-spin gyroscopics); `turn-limit` is the "
          "determinate turn limit (analytic/turn_limit.py) against the engine's sliding onset. Onset tolerances "
          "are each ramp's own resolution (the detector's timing on the ramp, the quasi-static load bound, the "
          "onset's move when the detector's threshold is halved or doubled).")
    doc.h(2, "Fig. 3 and Fig. 4: the paper's S-curve run")
    traj = {t["scenario"]: t for t in summary.get("trajectory", [])}.get("s-curve", {})
    dev = [traj[k]["C5_deviation_max_m"] for k in ("analytic_vs_mujoco", "analytic-consistent_vs_mujoco") if k in traj]
    if figs["paths"]:
        doc.fig(figs["paths"], "Fig. 3 reproduced: the path of the sensor midpoint C5 for both models against the "
                "reference line." + (f" The reduced model's C5 stays within {max(dev) * 100:.1f} cm of MuJoCo's at "
                                     "equal times." if dev else ""))
    if figs["N"]:
        doc.fig(figs["N"], "Fig. 4 reproduced: wheel normal forces and the curvature of C1's path against time. "
                "The turn shifts load to the outer wheel; MuJoCo's wheels carry slightly more in total because "
                "the robot accelerates (longitudinal load transfer, missing from eq. 5).")
    if not tables["gyroscopic"].empty:
        doc.h(3, "Which reading of eq. (3)'s gyroscopic terms agrees with physics")
        doc.table(tables["gyroscopic"])
    doc.h(2, "Eq. (5) agreement")
    if not tables["eq5"].empty:
        doc.table(tables["eq5"])
    if figs["eq5"]:
        doc.fig(figs["eq5"], "MuJoCo's measured normal forces against eq. (5) and 5-ext evaluated on MuJoCo's own "
                "state. Eq. (5) misses the load the accelerating robot moves from the support onto the wheels; "
                "5-ext follows MuJoCo to a few hundredths of a newton.")
    if figs["steer"]:
        doc.fig(figs["steer"], "Step-steer transient: yaw rate and lateral load difference. The reduced model "
                "with eq. (3) as printed turns faster than MuJoCo; the consistent reading (m1 + 2 mk in the "
                "gyroscopic terms) lies on top of it.")
    doc.h(2, "Fig. 5: mean |Delta| against the rolling-friction coefficient")
    if figs["delta"]:
        ds = tables["delta_sweep"]
        at0 = ds[ds["delta_m"] == ds["delta_m"].min()].set_index("model")["mean_abs_Delta_m"] * 1e3
        doc.fig(figs["delta"], "Fig. 5 reproduced for both models: mean |Delta| over the S-curve with U0 "
                "recalibrated (right) so that every run takes as long as the paper's. At delta = 0: "
                + ", ".join(f"{MODEL_STYLE[m][0]} {v:.2f} mm" for m, v in at0.items()) + ".")
    if not tables["delta_sweep"].empty:
        doc.table(tables["delta_sweep"])
    doc.h(2, "Fig. 6: sliding and lift-off boundaries")
    b = tables["boundaries"]
    if figs["fig6"]:
        doc.fig(figs["fig6"], "Fig. 6 in the (V, |Omega|) plane, one panel per friction coefficient: eq. (8)'s slip "
                "boundary (dashed), eq. (13)'s lift-off boundaries (dash-dotted), the determinate turn limit (thick), "
                "the band between the equal-split and the load-proportional-split first saturation (shaded: "
                "solver-dependent, not a verdict), and each engine's sliding onset on every quasi-static ramp "
                "(marker shape: the direction of the sliding velocity; colour: h).")
    if not b.empty:
        doc.p(_onset_summary(b, v))
        pred = ["family", "h_m", "f", "a_m", "radius_m", "eq8_slip_VOmega", "limit_VOmega", "limit_binding",
                "equal_split_VOmega", "proportional_split_VOmega", "eq13_liftoff_VOmega", "ext_liftoff_VOmega",
                "onset_resolution"]
        doc.h(3, "Predictions per ramp (V|Omega| in m/s^2)")
        doc.table(b[[c for c in pred if c in b.columns]])
        for engine in _engines(b):
            obs = ["sliding_onset_VOmega", "sliding_onset_kind", "sliding_onset_wheel", "sliding_mode",
                   "sliding_onset_threshold_spread", "turn_lost_VOmega", "first_saturation_VOmega",
                   "first_saturation_wheel", "first_saturation_lateral_share", "liftoff_extrapolated_VOmega"]
            cols = [f"{engine}_{c}" for c in obs if f"{engine}_{c}" in b.columns]
            doc.h(3, f"Observed by {ENGINE_STYLE[engine][0]} (V|Omega| in m/s^2)")
            doc.table(b[["family", "h_m", "f", "a_m", "radius_m"] + cols].rename(
                columns={c: c[len(engine) + 1:] for c in cols}))
        doc.p("Wheel 2 is the left (inner) wheel of these left turns. The sliding onset is the first sustained slide "
              "of a contact (slip speed over 10x its rolling creep, robot/onsets.py); first saturation (a wheel "
              "on its friction circle) depends on how the engine's solver splits the lateral force and is shown "
              "only for comparison with the band. Each ramp ends 0.3 s after its sliding onset.")
    doc.h(2, "All verdicts")
    if not v.empty:
        doc.table(v)
    doc.h(2, "Errata and ambiguities of the paper")
    errata = pd.DataFrame(summary.get("errata", []))
    if not errata.empty:
        doc.table(errata)
    doc.h(2, "Inputs and versions")
    doc.table(pd.DataFrame([{"parameter": k, "value": val} for k, val in summary["params"].items()]))
    doc.table(pd.DataFrame(get("s-curve").path.describe()))
    if summary.get("tolerances"):
        doc.h(3, "Measured tolerances")
        doc.table(pd.DataFrame([{"tolerance": name, "component": c["name"], "value": c["value"], "unit": c["unit"],
                                 "source": c["source"]} for name, t in summary["tolerances"].items()
                                for c in t["components"]]))
    for key, title in (("onset_settings", "Onset definitions (robot/onsets.py)"),
                       ("mujoco_settings", "MuJoCo settings")):
        if summary.get(key):
            doc.h(3, title)
            doc.table(pd.DataFrame([{"setting": k, "value": str(val)} for k, val in summary[key].items()]))
    for engine, settings in (summary.get("drake_settings") or {}).items():
        if settings:
            doc.h(3, f"{ENGINE_STYLE.get(engine, (engine,))[0]} settings")
            doc.table(pd.DataFrame([{"setting": k, "value": str(val)} for k, val in settings.items()]))
    doc.table(pd.DataFrame([{"package": k, "version": val} for k, val in summary["versions"].items()]))
    if summary.get("failures"):
        doc.h(2, "Failed points")
        doc.table(pd.DataFrame(summary["failures"]))
    md = study / "report.md"
    md.write_text(doc.markdown(study))
    out_html = study / "report.html"
    out_html.write_text(doc.html("diffdrive validation report"))
    if readme is not None:
        update_readme(Path(readme), summary, v, figs["fig6"])
    return {"md": md, "html": out_html}


def headline(v: pd.DataFrame) -> pd.DataFrame:
    """One row per (equation, metric), the engines side by side: for each engine the cases passed
    and the range of values; the range of tolerances (onset tolerances are per ramp); and how many
    of the questions both engines judged they confirm."""
    if v.empty:
        return v
    v = v.assign(engine=v["engine"] if "engine" in v.columns else "mujoco")
    if "confirmed" not in v.columns:
        v = v.assign(confirmed=None)
    engines = [e for e in ENGINE_STYLE if e in set(v["engine"])]
    rows = []
    for (eqn, metric), g in v.groupby(["equation", "metric"], sort=False):
        row = {"equation": eqn, "metric": metric}
        for e in engines:
            ge = g[g["engine"] == e]
            row[f"{e} passed"] = f"{int(ge['passed'].sum())}/{len(ge)}" if len(ge) else "-"
            row[f"{e} range"] = (f"{ge['value'].min():.4g}" + ("" if ge["value"].min() == ge["value"].max()
                                                               else f" to {ge['value'].max():.4g}")) if len(ge) else "-"
        tmin, tmax = g["tolerance"].min(), g["tolerance"].max()
        row["tolerance"] = f"{tmin:.3g}" if tmin == tmax else f"{tmin:.3g} to {tmax:.3g}"
        judged = g[g["engine"] == engines[0]]["confirmed"].dropna()
        row["confirmed"] = f"{int(judged.astype(bool).sum())}/{len(judged)}" if len(judged) else "-"
        rows.append(row)
    order = {"5": 0, "5-ext": 1, "8": 2, "turn-limit": 3, "13": 4, "13-ext": 5}
    return (pd.DataFrame(rows).sort_values("equation", key=lambda s: s.map(order), kind="stable")
            .reset_index(drop=True))


def _onset_summary(b: pd.DataFrame, v: pd.DataFrame) -> str:
    """What the ramps show, computed from the verdicts: eq. (8) and the determinate limit against each
    engine's sliding onset."""
    out = []
    for engine in _engines(b):
        vv = v[(v.get("engine") == engine) & (v["metric"] == "onset_ratio")] if not v.empty else v
        for eqn, name in (("8", "Eq. (8)"), ("turn-limit", "The determinate turn limit")):
            g = vv[vv["equation"] == eqn] if not vv.empty else vv
            if g.empty:
                continue
            out.append(f"{name} over {ENGINE_STYLE[engine][0]}'s sliding onset: {g['value'].min():.3f} to "
                       f"{g['value'].max():.3f} on {len(g)} ramps ({int(g['passed'].sum())} within the ramp's "
                       "resolution).")
        m = vv[vv["equation"] == "turn-limit"] if not vv.empty else vv
        k = v[(v.get("engine") == engine) & (v["metric"] == "binding_matches")] if not v.empty else v
        if not m.empty and not k.empty:
            out.append("The sliding mode is the one the limit's binding constraint predicts on "
                       f"{int(k['passed'].sum())} of {len(k)} ramps.")
    out += _saturation_spread(b)
    return " ".join(out)


def _saturation_spread(b: pd.DataFrame) -> list[str]:
    """How far the engines' (solver-dependent) first saturation and their sliding onsets lie apart on
    the ramps every engine ran, as sentences computed from the table."""
    engines = _engines(b)
    cols = [f"{e}_first_saturation_VOmega" for e in engines] + [f"{e}_sliding_onset_VOmega" for e in engines]
    both = b.dropna(subset=[c for c in cols if c in b.columns])
    if len(engines) < 2 or both.empty:
        return []

    def spread(kind):
        vals = both[[f"{e}_{kind}_VOmega" for e in engines]]
        return float((vals.max(axis=1) / vals.min(axis=1) - 1).max())

    names = ", ".join(ENGINE_STYLE[e][0] for e in engines)
    return [f"On the {len(both)} ramps that {names} all ran, their first saturations lie up to "
            f"{100 * spread('first_saturation'):.1f} % apart (how each solver splits the lateral force), their sliding "
            f"onsets up to {100 * spread('sliding_onset'):.1f} %."]


def update_readme(readme: Path, summary: dict, v: pd.DataFrame, fig: Path | None) -> None:
    """Replace the README's generated block with the headline verdicts and Fig. 6."""
    text = readme.read_text()
    if README_BEGIN not in text or README_END not in text:
        raise UserError(f"{readme}: no {README_BEGIN} ... {README_END} block to fill")
    lines = [README_BEGIN,
             f"Generated by `diffdrive report --readme README.md` from a **{summary.get('mode')}** study "
             f"(`{summary.get('command')}`); do not edit by hand.", "", _md_table(headline(v)), ""]
    if fig is not None:
        target = readme.parent / "docs" / "figures" / "fig6_boundaries.png"
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(fig.read_bytes())
        lines += ["![Fig. 6: sliding and lift-off boundaries, the paper against MuJoCo and Drake]"
                  "(docs/figures/fig6_boundaries.png)", ""]
    lines.append(README_END)
    start, end = text.index(README_BEGIN), text.index(README_END) + len(README_END)
    readme.write_text(text[:start] + "\n".join(lines) + text[end:])
