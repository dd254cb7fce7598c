"""Rerun recordings (``.rrd``) of runs and of a validation study, to open offline with ``rerun FILE.rrd``.

* `record_runs`: one scenario, any number of models on one timeline ``sim_time`` (durations, s);
  optionally eq. (5) / 5-ext evaluated on MuJoCo's state (the study's ``eq5_on_mujoco_state.parquet``).
* `record_study`: ``DIR/recordings/<scenario>.rrd`` for every scenario folder of a study and
  ``DIR/recordings/boundary-map.rrd`` for its quasi-static MuJoCo ramps.

Entity layout, colours and blueprints: ``docs/recordings.md``. Everything time-varying goes through
``send_columns`` on the one timeline ``sim_time`` (no wall-clock or log-tick timeline), the recording
id is derived from the content's name, so the same inputs give the same entities and values.
"""

from __future__ import annotations

import json
import math
import os
import re
import uuid
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import pandas as pd

from robot.errors import UserError
from robot.params import Params
from robot.results import Event, RunResult

TIMELINE = "sim_time"
APPLICATION_ID = "diffdrive"
SCENE_RATE_HZ = 100.0  # 3D poses and force arrows are decimated to this rate (signals keep every row)
FORCE_SCALE_M_PER_N = 0.01  # length of a normal-force arrow: 1 cm per newton
CASTER_RADIUS_M = 0.02  # drawn caster sphere (MuJoCo's default caster_radius)
WHEEL_WIDTH_M = 0.03
FLOOR_MARGIN_M = 1.0
_ID_NAMESPACE = uuid.uuid5(uuid.NAMESPACE_URL, "https://github.com/diffdrive-validation/recordings")

MODEL_COLORS = {
    "mujoco": (230, 120, 20),
    "drake": (200, 40, 60),
    "analytic": (30, 100, 220),
    "analytic-consistent": (30, 160, 80),
}
_OTHER_COLORS = [(160, 60, 200), (200, 40, 90), (90, 90, 90)]
EQ5_COLORS = {"eq5": (40, 40, 40), "ext": (170, 40, 170)}

# signals of a run: entity (under /<model>/) -> (column, label, unit)
SIGNALS = (
    ("N/N1", "N1_N", "N1", "N"),
    ("N/N2", "N2_N", "N2", "N"),
    ("N/Ncaster", "Ncaster_N", "N caster", "N"),
    ("N/N1_printed_eq5", "N1_printed_eq5_N", "N1 eq.5 as printed", "N"),
    ("N/N2_printed_eq5", "N2_printed_eq5_N", "N2 eq.5 as printed", "N"),
    ("slip_margin_eq8", "slip_margin_eq8", "eq.8 margin", "1"),
    ("util/util1", "util1", "util1", "1"),
    ("util/util2", "util2", "util2", "1"),
    ("Delta", "Delta_m", "Delta", "m"),
    ("V", "V_m_s", "V", "m/s"),
    ("Omega", "Omega_rad_s", "Omega", "rad/s"),
    ("current/i1", "i1_A", "i1", "A"),
    ("current/i2", "i2_A", "i2", "A"),
    ("voltage/U1", "U1_V", "U1", "V"),
    ("voltage/U2", "U2_V", "U2", "V"),
    ("tilt/roll", "roll_rad", "roll", "rad"),
    ("tilt/pitch", "pitch_rad", "pitch", "rad"),
    ("mode/mode1", "mode1", "mode1", "1"),
    ("mode/mode2", "mode2", "mode2", "1"),
)
# derived: V |Omega| (the boundary map's abscissa)
VOMEGA_ENTITY = "V_abs_Omega"

# eq5_on_mujoco_state.parquet column -> entity under /eq5_on_mujoco_state/
EQ5_SIGNALS = (
    ("N1_eq5", "N1_eq5_N", "N1 eq.5 on MuJoCo state", "eq5"),
    ("N2_eq5", "N2_eq5_N", "N2 eq.5 on MuJoCo state", "eq5"),
    ("N1_ext", "N1_ext_N", "N1 5-ext on MuJoCo state", "ext"),
    ("N2_ext", "N2_ext_N", "N2 5-ext on MuJoCo state", "ext"),
    ("Omegadot", "Omegadot_rad_s2", "dOmega/dt of MuJoCo", "eq5"),
)
EQ5_COLUMNS = ("t_s", "Omegadot_rad_s2", "N1_eq5_N", "N2_eq5_N", "N1_ext_N", "N2_ext_N")

WARN_KINDS = ("sliding_onset", "saturation", "liftoff", "turn_lost", "slip_onset", "line_lost")
ONSET_KINDS = ("sliding_onset", "liftoff", "slip_onset", "line_lost")

# signals of a ramp: entity (under /ramps/rampNN/) -> (column, label)
RAMP_SIGNALS = (
    ("N/N1", "N1_N", "N1"), ("N/N2", "N2_N", "N2"), ("N/Ncaster", "Ncaster_N", "N caster"),
    ("util/util1", "util1", "util1"), ("util/util2", "util2", "util2"),
    ("slip_margin_eq8", "slip_margin_eq8", "eq.8 margin"), ("V", "V_m_s", "V"), ("Omega", "Omega_rad_s", "Omega"),
)

# the ramps' predicted onsets (summary.json "boundaries" keys, V|Omega| in m/s^2)
PREDICTIONS = (
    ("eq8_slip", "eq8_slip_VOmega", "eq. 8 slip"),
    ("eq13_liftoff", "eq13_liftoff_VOmega", "eq. 13 lift-off"),
    ("limit", "limit_VOmega", "determinate turn limit"),
    ("equal_split", "equal_split_VOmega", "first saturation, equal split (solver-dependent)"),
    ("proportional_split", "proportional_split_VOmega", "first saturation, proportional split (solver-dependent)"),
    ("ext_liftoff", "ext_liftoff_VOmega", "13-ext lift-off"),
)
PREDICTION_COLORS = {"eq8_slip": (40, 40, 40), "eq13_liftoff": (120, 120, 120), "limit": (20, 160, 200),
                     "equal_split": (170, 40, 170), "proportional_split": (200, 110, 200),
                     "ext_liftoff": (220, 120, 220)}


# --------------------------------------------------------------------------------------------- api

def record_runs(results: dict[str, RunResult], out_file, path=None, eq5: pd.DataFrame | None = None,
                title: str = "") -> Path:
    """Write one recording of the runs in `results` (model name -> run) to `out_file`.

    `path` (a `robot.path.Path`) is drawn as the reference line; `eq5` is a study's
    ``eq5_on_mujoco_state`` table (drawn beside the runs' N1, N2). Returns the written file."""
    if not results:
        raise UserError("nothing to record: no runs given")
    scenario = next(iter(results.values())).scenario
    for model, res in results.items():
        missing = [c for c in ("t_s", "x_m", "y_m", "psi_rad") if c not in res.columns]
        if missing or len(res.t) == 0:
            raise UserError(f"run {scenario} / {model}: " + (f"no column(s) {', '.join(missing)}" if missing
                                                             else "no rows to record"))
    out = Path(out_file)
    rec, tmp = _open(out, f"{scenario}|{','.join(results)}", title or f"{scenario}: {', '.join(results)}",
                     _run_blueprint(scenario, list(results), eq5 is not None))
    try:
        _log_runs(rec, results, path, eq5)
    finally:
        _close(rec)
    return _commit(tmp, out)


def record_study(study_dir) -> list[Path]:
    """Write ``recordings/<scenario>.rrd`` for every scenario folder in ``study_dir/runs`` and
    ``recordings/boundary-map.rrd`` for the ramps of ``summary.json``; returns the files written."""
    study = Path(study_dir)
    runs_dir = study / "runs"
    if not study.is_dir():
        raise UserError(f"{study}: study folder not found")
    if not runs_dir.is_dir():
        raise UserError(f"{study}: not a study folder (no runs/ folder)")
    summary = _read_json(study / "summary.json")
    scenario_dirs = sorted(d for d in runs_dir.iterdir() if d.is_dir() and not d.name.startswith("."))
    if not scenario_dirs:
        raise UserError(f"{runs_dir}: no scenario folders")
    out_dir = study / "recordings"
    try:
        out_dir.mkdir(exist_ok=True)
    except OSError as exc:
        raise UserError(f"cannot create {out_dir}: {exc.strerror}") from None
    written = []
    for sdir in scenario_dirs:
        results = read_scenario_runs(sdir)
        eq5 = _read_eq5(sdir / "eq5_on_mujoco_state.parquet")
        written.append(record_runs(results, out_dir / f"{sdir.name}.rrd", path=_scenario_path(sdir.name), eq5=eq5,
                                   title=f"{sdir.name} ({summary.get('mode', 'study')} study)"))
    if summary.get("boundaries"):
        written.append(record_boundary_map(study, out_dir / "boundary-map.rrd", summary))
    return written


def read_scenario_runs(scenario_dir: Path) -> dict[str, RunResult]:
    """The run folders of one scenario folder of a study, by model (MuJoCo first, then by name)."""
    models = sorted((d for d in scenario_dir.iterdir() if d.is_dir() and not d.name.startswith(".")),
                    key=lambda d: (d.name != "mujoco", d.name))
    if not models:
        raise UserError(f"{scenario_dir}: no model run folders")
    return {d.name: RunResult.read(d) for d in models}


def record_boundary_map(study_dir, out_file, summary: dict | None = None) -> Path:
    """Write the study's quasi-static MuJoCo ramps (summary.json "boundaries") to one recording:
    each ramp under ``/ramps/rampNN/`` with its predicted and observed onsets."""
    study = Path(study_dir)
    summary = _read_json(study / "summary.json") if summary is None else summary
    rows = summary.get("boundaries") or []
    if not rows:
        raise UserError(f"{study}/summary.json: no boundary ramps to record")
    onsets = _read_onsets(study / "tables" / "onsets.csv")
    ramps = []
    for i, row in enumerate(rows):
        for engine, entry in (row.get("engines") or {}).items():
            flat = {k: v for k, v in row.items() if k != "engines"}
            flat.update({f"{engine}_{k}": v for k, v in entry.items() if not isinstance(v, dict | list)})
            flat.update(engine=engine, series_file=entry.get("series_file", f"ramps/ramp{i:02d}_{engine}.parquet"))
            name = _ramp_name(flat, i)
            series = _read_table(study / flat["series_file"], pd.read_parquet,
                                 ("t_s", "x_m", "y_m", "psi_rad", "V_m_s", "Omega_rad_s", "N1_N", "N2_N"),
                                 what="ramp series ")
            ramp_onsets = (onsets[(onsets["ramp"] == i) & (onsets["engine"] == engine)]
                           if onsets is not None else None)
            ramps.append((name, flat, series, ramp_onsets))
    out = Path(out_file)
    rec, tmp = _open(out, "boundary-map", f"boundary map ({summary.get('mode', 'study')} study, {len(ramps)} ramps)",
                     _boundary_blueprint(ramps))
    try:
        _log_ramps(rec, ramps)
    finally:
        _close(rec)
    return _commit(tmp, out)


# ------------------------------------------------------------------------------------ file handling

def _open(out: Path, key: str, name: str, blueprint):
    import rerun as rr

    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"cannot create folder {out.parent}: {exc.strerror}") from None
    if out.is_dir():
        raise UserError(f"{out}: is a folder, expected an .rrd file name")
    tmp = out.parent / f".{out.name}.partial-{os.getpid()}.rrd"
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id(key), send_properties=False)
    rec.save(tmp, default_blueprint=blueprint)
    rec.send_recording_name(name)
    return rec, tmp


def _close(rec) -> None:
    rec.flush()
    rec.disconnect()


def _commit(tmp: Path, out: Path) -> Path:
    try:
        os.replace(tmp, out)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise UserError(f"cannot write {out}: {exc.strerror}") from None
    return out


def recording_id(key: str) -> str:
    """The fixed recording id of the recording named `key` (a UUID derived from the name)."""
    return str(uuid.uuid5(_ID_NAMESPACE, key))


def _read_json(file: Path) -> dict:
    try:
        data = json.loads(file.read_text())
    except (OSError, ValueError) as exc:
        raise UserError(f"{file}: not readable ({exc})") from None
    if not isinstance(data, dict):
        raise UserError(f"{file}: expected a JSON object")
    return data


def _read_table(file: Path, read, columns, what: str = "", empty_is_none: bool = False) -> pd.DataFrame | None:
    """`read(file)` (a pandas reader) with the `columns` it must have, a clear error otherwise;
    `empty_is_none`: a table without rows is None (nothing to record)."""
    try:
        table = read(file)
    except (OSError, ValueError) as exc:
        raise UserError(f"{file}: {what}not readable ({exc})") from None
    if empty_is_none and table.empty:
        return None
    missing = [c for c in columns if c not in table.columns]
    if missing:
        raise UserError(f"{file}: {what}lacks column(s) {', '.join(missing)}")
    return table


def _read_eq5(file: Path) -> pd.DataFrame | None:
    return _read_table(file, pd.read_parquet, EQ5_COLUMNS) if file.exists() else None


def _read_onsets(file: Path) -> pd.DataFrame | None:
    if not file.exists():
        return None
    return _read_table(file, pd.read_csv, ("ramp", "engine", "t_s", "event"), empty_is_none=True)


def _scenario_path(name: str):
    from robot import scenarios

    return scenarios.SCENARIOS[name].path if name in scenarios.SCENARIOS else None


def _ramp_name(row: dict, i: int) -> str:
    stem = Path(str(row.get("series_file", ""))).stem
    return stem if re.fullmatch(r"[A-Za-z0-9_]+", stem or "") else f"ramp{i:02d}"


# --------------------------------------------------------------------------------------- low level

def _times(t) -> list:
    import rerun as rr

    return [rr.TimeColumn(TIMELINE, duration=np.asarray(t, dtype=float))]


def _color(model: str, i: int = 0) -> tuple[int, int, int]:
    return MODEL_COLORS.get(model, _OTHER_COLORS[i % len(_OTHER_COLORS)])


def _shade(c, factor: float) -> tuple[int, int, int]:
    """Lighter (factor > 0) or darker (< 0) variant of colour c."""
    if factor >= 0:
        return tuple(int(round(v + (255 - v) * factor)) for v in c)
    return tuple(int(round(v * (1 + factor))) for v in c)


def _scalars(rec, entity: str, t, values, name: str, color) -> None:
    import rerun as rr

    values = np.asarray(values, dtype=float)
    rec.log(entity, rr.SeriesLines(colors=[color], names=[name], widths=[1.5]), static=True)
    rec.send_columns(entity, indexes=_times(t), columns=rr.Scalars.columns(scalars=values))


def _quaternions(roll, pitch, yaw) -> np.ndarray:
    """xyzw quaternions of ZYX Euler angles (yaw about z, then pitch about y, then roll about x)."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return np.stack([sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy], axis=1)


def scene_indices(t: np.ndarray, rate_hz: float = SCENE_RATE_HZ) -> np.ndarray:
    """Row indices of `t` at (at most) `rate_hz`: the first row at or after each tick, and the last row."""
    t = np.asarray(t, dtype=float)
    if len(t) == 0:
        return np.zeros(0, dtype=int)
    ticks = np.arange(t[0], t[-1], 1.0 / rate_hz)
    idx = np.unique(np.searchsorted(t, ticks - 1e-12))
    idx = idx[idx < len(t)]
    return np.unique(np.append(idx, len(t) - 1))


def _col(columns: dict, name: str, n: int, default: float = 0.0) -> np.ndarray:
    if name in columns:
        v = np.asarray(columns[name], dtype=float)
        return np.where(np.isfinite(v), v, default)
    return np.full(n, default)


# ------------------------------------------------------------------------------------- 3D: robots

def _log_robot(rec, base: str, columns: dict, p: Params, color, caster_radius: float = CASTER_RADIUS_M,
               label: str = "") -> None:
    """The robot under ``base``: ``robot`` (posed per time step), its parts (static, in the robot's
    frame: origin A at axle height, x1 forward, y1 left, z up), normal-force arrows, C5's path."""
    import rerun as rr

    t = np.asarray(columns["t_s"], dtype=float)
    idx = scene_indices(t)
    n = len(t)
    x, y, psi = (np.asarray(columns[c], dtype=float) for c in ("x_m", "y_m", "psi_rad"))
    z = _col(columns, "z_A_m", n, p.r) if "z_A_m" in columns else np.full(n, p.r)
    roll, pitch = _col(columns, "roll_rad", n), _col(columns, "pitch_rad", n)
    robot = f"{base}/robot"
    rec.send_columns(robot, indexes=_times(t[idx]), columns=rr.Transform3D.columns(
        translation=np.stack([x[idx], y[idx], z[idx]], axis=1),
        quaternion=_quaternions(roll[idx], pitch[idx], psi[idx])))
    # platform: a plate from behind the axle to the caster, at the height of C1
    length = p.a + p.a1 + 0.06
    rec.log(f"{robot}/platform", rr.Boxes3D(
        centers=[[(p.a + p.a1) / 2, 0.0, p.h - p.r]], half_sizes=[[length / 2, p.l - WHEEL_WIDTH_M, 0.01]],
        colors=[_shade(color, 0.35)], fill_mode="solid", labels=[label] if label else None), static=True)
    rec.log(f"{robot}/C1", rr.Points3D([[p.a, 0.0, p.h - p.r]], radii=[0.015], colors=[(20, 20, 20)],
                                       labels=["C1"]), static=True)
    # wheels: cylinders with their axes along y1; wheel 1 is the right wheel (y1 = -l)
    rec.log(f"{robot}/wheels", rr.Cylinders3D(
        lengths=[WHEEL_WIDTH_M, WHEEL_WIDTH_M], radii=[p.r, p.r], centers=[[0.0, -p.l, 0.0], [0.0, p.l, 0.0]],
        rotation_axis_angles=[rr.RotationAxisAngle(axis=[1, 0, 0], degrees=90.0)] * 2,
        colors=[(40, 40, 40), (70, 70, 70)], fill_mode="solid", labels=["wheel 1 (right)", "wheel 2 (left)"]),
        static=True)
    rec.log(f"{robot}/caster", rr.Ellipsoids3D(
        centers=[[p.a + p.a1, 0.0, caster_radius - p.r]], half_sizes=[[caster_radius] * 3],
        colors=[(150, 150, 150)], fill_mode="solid"), static=True)
    # the sensor bar through C5, perpendicular to the heading, on the floor
    hw = p.sensor_halfwidth
    rec.log(f"{robot}/sensor_bar", rr.LineStrips3D(
        [[[p.sensor_distance, -hw, 0.003 - p.r], [p.sensor_distance, hw, 0.003 - p.r]]],
        colors=[_shade(color, -0.3)], radii=[0.008]), static=True)
    rec.log(f"{robot}/sensor_mount", rr.LineStrips3D(
        [[[p.a + p.a1, 0.0, p.h - p.r], [p.sensor_distance, 0.0, 0.003 - p.r]]],
        colors=[(150, 150, 150)], radii=[0.003]), static=True)
    # normal forces: arrows up from each wheel's contact point, FORCE_SCALE_M_PER_N long per newton
    N1, N2 = _col(columns, "N1_N", n)[idx], _col(columns, "N2_N", n)[idx]
    for k, (Nk, yk) in enumerate(((N1, -p.l), (N2, p.l)), start=1):
        m = len(idx)
        # static: origin, colour, size (not the vectors: a static component would hide the time series)
        rec.log(f"{robot}/N{k}", rr.Arrows3D.from_fields(origins=[[0.0, yk, -p.r]], colors=[_shade(color, -0.4)],
                                                         radii=[0.01]), static=True)
        rec.send_columns(f"{robot}/N{k}", indexes=_times(t[idx]), columns=rr.Arrows3D.columns(
            vectors=np.stack([np.zeros(m), np.zeros(m), FORCE_SCALE_M_PER_N * Nk], axis=1)))
    if "sensor_x_m" in columns and "sensor_y_m" in columns:
        c5 = np.stack([np.asarray(columns["sensor_x_m"], float), np.asarray(columns["sensor_y_m"], float),
                       np.full(n, 0.004)], axis=1)
        c5 = c5[np.all(np.isfinite(c5), axis=1)]
        rec.log(f"{base}/C5_path", rr.LineStrips3D([c5], colors=[color], radii=[0.006],
                                                   labels=[f"C5 {label}".strip()]), static=True)
    a_path = np.stack([x, y, np.full(n, 0.002)], axis=1)
    rec.log(f"{base}/A_path", rr.LineStrips3D([a_path], colors=[_shade(color, 0.5)], radii=[0.003]), static=True)


def _onset_markers(rec, entity: str, columns: dict, p: Params, events: Iterable[Event], color) -> int:
    """Points at the wheel (or A) where each lift-off / slip / line-lost event happened; returns the count."""
    import rerun as rr

    t = np.asarray(columns["t_s"], dtype=float)
    pos, labels = [], []
    for e in events:
        if e.kind not in ONSET_KINDS:
            continue
        x, y, psi = (float(np.interp(e.t_s, t, np.asarray(columns[c], float))) for c in ("x_m", "y_m", "psi_rad"))
        wheel = e.data.get("wheel")
        off = 0.0 if wheel not in (1, 2) else (-p.l if wheel == 1 else p.l)
        pos.append([x - off * math.sin(psi), y + off * math.cos(psi), 0.02])
        labels.append(f"{e.kind} {e.detail} t={e.t_s:.3f}s".strip())
    if pos:
        rec.log(entity, rr.Points3D(pos, radii=[0.035], colors=[_shade(color, -0.5)], labels=labels), static=True)
    return len(pos)


def _log_floor_and_path(rec, base: str, xy: np.ndarray, path) -> None:
    import rerun as rr

    xy = xy[np.all(np.isfinite(xy), axis=1)]
    lo, hi = xy.min(axis=0) - FLOOR_MARGIN_M, xy.max(axis=0) + FLOOR_MARGIN_M
    rec.log(f"{base}/floor", rr.Boxes3D(centers=[[*(lo + hi) / 2, -0.005]], half_sizes=[[*(hi - lo) / 2, 0.005]],
                                        colors=[(215, 215, 205)], fill_mode="solid"), static=True)
    if path is None:
        return
    pts = np.asarray(path.sample(0.02), dtype=float)
    inside = np.all((pts >= lo) & (pts <= hi), axis=1)
    strips, start = [], None
    for i, ok in enumerate(np.append(inside, False)):
        if ok and start is None:
            start = i
        elif not ok and start is not None:
            if i - start >= 2:
                strips.append(np.column_stack([pts[start:i], np.full(i - start, 0.001)]))
            start = None
    if strips:
        rec.log(f"{base}/path", rr.LineStrips3D(strips, colors=[(10, 10, 10)], radii=[0.01]), static=True)


# --------------------------------------------------------------------------------------- run content

def _event_level(kind: str) -> str:
    return "WARN" if kind in WARN_KINDS else "INFO"


def _log_events(rec, entity: str, events: list[Event], prefix: str) -> None:
    import rerun as rr

    if not events:
        return
    events = sorted(events, key=lambda e: e.t_s)
    rec.send_columns(entity, indexes=_times([e.t_s for e in events]), columns=rr.TextLog.columns(
        text=[f"{prefix}{e.kind}: {e.detail}" if e.detail else f"{prefix}{e.kind}" for e in events],
        level=[_event_level(e.kind) for e in events]))


def _log_runs(rec, results: dict[str, RunResult], path, eq5: pd.DataFrame | None) -> None:
    import rerun as rr

    for entity in ("/", "/world"):
        rec.log(entity, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    xy = np.concatenate([np.column_stack([r[c1], r[c2]]) for r in results.values()
                         for c1, c2 in (("x_m", "y_m"), ("sensor_x_m", "sensor_y_m")) if c1 in r.columns])
    _log_floor_and_path(rec, "/world", xy, path)
    for i, (model, res) in enumerate(results.items()):
        color = _color(model, i)
        cols, p = res.columns, res.params
        rc = float((res.extra.get("mujoco_settings") or {}).get("caster_radius", CASTER_RADIUS_M))
        _log_robot(rec, f"/world/{model}", cols, p, color, rc, label=model)
        _onset_markers(rec, f"/world/{model}/onsets", cols, p, res.events, color)
        t = res.t
        for entity, column, label, _unit in SIGNALS:
            if column not in cols:
                continue
            shade = 0.45 if entity.endswith("2") or "printed" in entity else 0.0
            _scalars(rec, f"/{model}/{entity}", t, cols[column], f"{model} {label}", _shade(color, shade))
        if "V_m_s" in cols and "Omega_rad_s" in cols:
            _scalars(rec, f"/{model}/{VOMEGA_ENTITY}", t, np.asarray(cols["V_m_s"]) * np.abs(cols["Omega_rad_s"]),
                     f"{model} V|Omega|", color)
        _log_events(rec, f"/events/{model}", res.events, f"{model}: ")
    if eq5 is not None:
        t = eq5["t_s"].to_numpy(dtype=float)
        for entity, column, label, kind in EQ5_SIGNALS:
            shade = 0.45 if entity.startswith("N2") else 0.0
            _scalars(rec, f"/eq5_on_mujoco_state/{entity}", t, eq5[column].to_numpy(dtype=float), label,
                     _shade(EQ5_COLORS[kind], shade))


def _run_blueprint(scenario: str, models: list[str], has_eq5: bool):
    import rerun.blueprint as rrb

    def ts(name: str, contents: list[str]):
        return rrb.TimeSeriesView(name=name, origin="/", contents=contents)

    def per_model(*entities: str) -> list[str]:
        return [f"/{m}/{e}" for m in models for e in entities]

    eq5 = (lambda k: [f"/eq5_on_mujoco_state/N{k}_eq5", f"/eq5_on_mujoco_state/N{k}_ext"]) if has_eq5 else (
        lambda k: [])
    scene = rrb.Spatial3DView(name="3D scene", origin="/world")
    log = rrb.TextLogView(name="events", origin="/events")
    n1 = ts("N1 (right wheel), N", per_model("N/N1") + eq5(1))
    n2 = ts("N2 (left wheel), N", per_model("N/N2") + eq5(2))
    if scenario == "s-curve":
        main = rrb.Horizontal(
            rrb.Vertical(scene, log, row_shares=[3, 1]),
            rrb.Vertical(ts("Delta, m", per_model("Delta")), n1, n2), column_shares=[1, 1], name="s-curve")
    elif scenario == "step-steer":
        omega = ts("Omega, rad/s", per_model("Omega") + (["/eq5_on_mujoco_state/Omegadot"] if has_eq5 else []))
        main = rrb.Horizontal(
            rrb.Vertical(n1, n2, omega),
            rrb.Vertical(scene, log, row_shares=[3, 1]), column_shares=[3, 2], name="step-steer")
    elif scenario == "static":
        main = rrb.Horizontal(
            rrb.Vertical(ts("N1, N2, N caster, N", per_model("N/N1", "N/N2", "N/Ncaster")), log, row_shares=[3, 1]),
            scene, name="static")
    else:
        main = rrb.Horizontal(
            rrb.Vertical(scene, log, row_shares=[3, 1]),
            rrb.Vertical(n1, n2, ts("V, m/s", per_model("V")), ts("Omega, rad/s", per_model("Omega"))),
            name=scenario)
    signals = rrb.Grid(
        ts("V, m/s", per_model("V")), ts("Omega, rad/s", per_model("Omega")),
        ts("Delta, m", per_model("Delta")), ts("eq. 8 margin", per_model("slip_margin_eq8")),
        ts("friction utilisation", per_model("util/**")), ts("V |Omega|, m/s^2", per_model(VOMEGA_ENTITY)),
        ts("currents, A", per_model("current/**")), ts("voltages, V", per_model("voltage/**")),
        ts("normal forces, N", per_model("N/**") + [f"/eq5_on_mujoco_state/{e}" for e, _c, _l, k in EQ5_SIGNALS
                                                    if has_eq5 and e.startswith("N")]),
        name="all signals")
    return rrb.Blueprint(_stable_ids(rrb.Tabs(main, signals, active_tab=0), scenario), collapse_panels=True)


def _stable_ids(part, key: str, _counter: list | None = None):
    """Give a blueprint's containers and views ids derived from `key` and their place in the tree
    (rerun draws random ones), so that the same recording gets the same blueprint."""
    import rerun.blueprint as rrb

    counter = [0] if _counter is None else _counter
    part.id = uuid.uuid5(_ID_NAMESPACE, f"blueprint/{key}/{counter[0]}")
    counter[0] += 1
    if isinstance(part, rrb.Container):
        for child in part.contents:
            _stable_ids(child, key, counter)
    return part


# ----------------------------------------------------------------------------------- boundary map

def _ramp_params(row: dict) -> Params:
    changes = {k: float(row[src]) for k, src in (("h", "h_m"), ("f", "f"), ("a", "a_m"))
               if row.get(src) is not None}
    return Params().replace(**changes)


def _finite(v) -> float | None:
    try:
        v = float(v)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def predicted_onset_times(t: np.ndarray, vomega: np.ndarray, row: dict) -> dict[str, float | None]:
    """When the ramp's measured V|Omega| first reaches each predicted onset (None: not reached)."""
    out = {}
    for key, column, _ in PREDICTIONS:
        q = _finite(row.get(column))
        hit = np.flatnonzero(vomega >= q) if q is not None else np.zeros(0, int)
        out[key] = float(t[hit[0]]) if len(hit) else None
    return out


def _ramp_label(row: dict, name: str) -> str:
    return (f"{name}: {row.get('family', '')} h={row.get('h_m', float('nan')):g} f={row.get('f', float('nan')):g} "
            f"a={row.get('a_m', float('nan')):g} R={row.get('radius_m', float('nan')):g}")


def _ramp_grid(ramps) -> list[tuple[float, float]]:
    """Offsets of the ramps' 3D scenes so that they do not overlap (a grid, row by row)."""
    spacing = max(2 * float(r.get("radius_m") or 1.0) for _, r, _, _ in ramps) + 2 * FLOOR_MARGIN_M + 0.5
    ncol = max(1, math.ceil(math.sqrt(len(ramps))))
    return [((i % ncol) * spacing, -(i // ncol) * spacing) for i in range(len(ramps))]


def _log_ramps(rec, ramps) -> None:
    import rerun as rr

    for entity in ("/", "/ramps"):
        rec.log(entity, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    for (name, row, series, onsets), offset in zip(ramps, _ramp_grid(ramps), strict=True):
        _log_ramp(rec, name, row, series, onsets, offset)


def _log_ramp(rec, name: str, row: dict, series: pd.DataFrame, onsets: pd.DataFrame | None, offset) -> None:
    import rerun as rr

    from robot.path import Path as RefPath

    engine = row.get("engine", "mujoco")
    color = MODEL_COLORS.get(engine, MODEL_COLORS["mujoco"])
    base, world = f"/ramps/{name}", f"/ramps/{name}/world"
    cols = {c: series[c].to_numpy() for c in series.columns}
    p = _ramp_params(row)
    t = np.asarray(cols["t_s"], dtype=float)
    vomega = np.asarray(cols["V_m_s"], float) * np.abs(np.asarray(cols["Omega_rad_s"], float))
    label = _ramp_label(row, name)
    # 3D: the ramp's own floor, the reference circle (centre (0, R)), the robot
    rec.log(world, rr.Transform3D(translation=[offset[0], offset[1], 0.0]), static=True)
    rec.log(world, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    radius = _finite(row.get("radius_m"))
    circle = (RefPath.from_pieces((0.0, 0.0, 0.0), [("arc", radius, 1.9 * math.pi)])
              if radius is not None and radius > 0 else None)
    _log_floor_and_path(rec, world, np.column_stack([cols["x_m"], cols["y_m"]]), circle)
    _log_robot(rec, f"{world}/{engine}", cols, p, color, label=name)
    rec.log(f"{world}/label", rr.Points3D([[0.0, -0.5, 0.05]], radii=[0.001], labels=[label]), static=True)
    # signals
    for entity, column, lab in RAMP_SIGNALS:
        if column in cols:
            shade = 0.45 if entity.endswith("2") else 0.0
            _scalars(rec, f"{base}/{entity}", t, cols[column], f"{name} {lab}", _shade(color, shade))
    _scalars(rec, f"{base}/VOmega/measured", t, vomega, f"{name} V|Omega| ({engine})", color)
    texts = (_ramp_predictions(rec, base, t, vomega, cols, row)
             + _ramp_observed(rec, world, t, cols, p, onsets, color))
    texts.sort(key=lambda x: x[0])
    rec.send_columns(f"{base}/events", indexes=_times([x[0] for x in texts]), columns=rr.TextLog.columns(
        text=[x[1] for x in texts], level=[x[2] for x in texts]))
    rec.log(f"{base}/info", rr.TextDocument(_ramp_markdown(row, label), media_type="text/markdown"), static=True)


def _ramp_predictions(rec, base: str, t, vomega, cols: dict, row: dict) -> list[tuple[float, str, str]]:
    """Predicted onsets: a constant line at each predicted V|Omega| (if the plot can show it), a
    marker on A's path where the ramp reaches it; returns their (time, text, level) log entries."""
    import rerun as rr

    top = float(np.nanmax(vomega)) if len(vomega) and np.any(np.isfinite(vomega)) else 0.0
    when = predicted_onset_times(t, vomega, row)
    texts, pos, labels = [], [], []
    for key, column, lab in PREDICTIONS:
        q = _finite(row.get(column))
        if q is None:
            texts.append((float(t[0]), f"predicted {lab}: none", "INFO"))
            continue
        if q <= 1.5 * top:
            _scalars(rec, f"{base}/VOmega/{key}", [t[0], t[-1]], [q, q], f"{lab} predicted", PREDICTION_COLORS[key])
        if when[key] is None:
            texts.append((float(t[-1]), f"predicted {lab} at V|Omega| = {q:.4g} m/s^2: not reached by the ramp "
                                        f"(max {top:.4g})", "INFO"))
            continue
        texts.append((when[key], f"predicted {lab} at V|Omega| = {q:.4g} m/s^2 (reached here)", "INFO"))
        pos.append([float(np.interp(when[key], t, cols[c])) for c in ("x_m", "y_m")] + [0.03])
        labels.append(f"predicted {lab}")
    if pos:
        rec.log(f"{base}/world/predicted_onsets", rr.Points3D(pos, radii=[0.03], colors=[(170, 40, 170)],
                                                              labels=labels), static=True)
    return texts


def _ramp_observed(rec, world: str, t, cols: dict, p: Params, onsets, color) -> list[tuple[float, str, str]]:
    """The engine's observed onsets (``tables/onsets.csv``): a log entry each, a marker at the wheel
    of the first one of each event and wheel."""
    import rerun as rr

    if onsets is None:
        return []
    texts, pos, labels, seen = [], [], [], set()
    for o in onsets.sort_values("t_s", kind="stable").to_dict("records"):
        wheel = o.get("wheel")
        wheel = None if wheel is None or (isinstance(wheel, float) and math.isnan(wheel)) else int(wheel)
        kind = o.get("kind")
        kind = "" if kind is None or (isinstance(kind, float) and math.isnan(kind)) else f" ({kind})"
        what = f"{o['event']}{kind}" + (f" wheel {wheel}" if wheel else "")
        vq = _finite(o.get("VOmega_m_s2"))
        texts.append((float(o["t_s"]), f"observed {what}" + (f" at V|Omega| = {vq:.4g} m/s^2" if vq is not None
                                                              else ""), "WARN"))
        if (o["event"], wheel) in seen:
            continue
        seen.add((o["event"], wheel))
        x, y, psi = (float(np.interp(o["t_s"], t, np.asarray(cols[c], float))) for c in ("x_m", "y_m", "psi_rad"))
        off = 0.0 if wheel is None else (-p.l if wheel == 1 else p.l)
        pos.append([x - off * math.sin(psi), y + off * math.cos(psi), 0.02])
        labels.append(f"first {what}")
    if pos:
        rec.log(f"{world}/onsets", rr.Points3D(pos, radii=[0.035], colors=[_shade(color, -0.5)],
                                               labels=labels), static=True)
    return texts


def _ramp_markdown(row: dict, label: str) -> str:
    def fmt(v):
        if v is None:
            return "-"
        if isinstance(v, float):
            return f"{v:.4g}"
        return str(v)

    lines = [f"### {label}", "", "| key | value |", "|---|---|"]
    lines += [f"| {k} | {fmt(v)} |" for k, v in row.items() if k != "series_file"]
    return "\n".join(lines)


def _boundary_blueprint(ramps):
    import rerun.blueprint as rrb

    tabs = [rrb.Horizontal(
        rrb.Spatial3DView(name="ramps", origin="/ramps"),
        rrb.TextLogView(name="onsets, all ramps", origin="/ramps"),
        column_shares=[3, 2], name="overview")]
    for name, row, _series, _onsets in ramps:
        base = f"/ramps/{name}"
        tabs.append(rrb.Horizontal(
            rrb.Vertical(
                rrb.TimeSeriesView(name="friction utilisation", origin=f"{base}/util"),
                rrb.TimeSeriesView(name="N1, N2, N", origin=f"{base}/N"),
                rrb.TimeSeriesView(name="V |Omega| (measured, predicted onsets), m/s^2", origin=f"{base}/VOmega")),
            rrb.Vertical(
                rrb.TextDocumentView(name="ramp", origin=f"{base}/info"),
                rrb.TextLogView(name="onsets", origin=f"{base}/events"),
                rrb.Spatial3DView(name="3D", origin=f"{base}/world")),
            column_shares=[3, 2], name=_ramp_label(row, name)))
    return rrb.Blueprint(_stable_ids(rrb.Tabs(*tabs, active_tab=0), "boundary-map"), collapse_panels=True)

