"""The validity map's grid and its point store: which robots and turns to run, and every finished
point kept on disk under a key of everything that decides its result.

Grid file (``diffdrive map --grid FILE.toml``; every value SI, as `robot.params.Params`):

    [grid]            # axes: any Params field, plus radius (the turn radius of A, m)
    h = [0.075, 0.2, 0.35, 0.5]           # a list of values, or
    a = {start = 0.01, stop = 0.2, num = 5}   # evenly spaced, ends included
    f = [0.3, 0.7, 1.5]
    radius = [0.5, 1.0, 2.0]
    [params]          # fixed values of other Params fields (default: the paper's)
    m1 = 4.15
    [drake]
    subset = "corners"   # "corners" (R = 1 m, the corner values of the first two axes, every
                         # other axis value), "none" or "all"

Store: ``DIR/points/<key>.json``, one file per finished point, written atomically the moment the
point's result reaches the parent process; the key hashes the point's full parameter set, turn
radius, engine, engine and onset settings and the code version (a hash of the model and
comparison sources), so a killed map resumes where it stopped, a changed grid reuses the points it
shares, and changed code reruns everything.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import tomllib
from pathlib import Path

import numpy as np

from compare import runners
from robot.errors import UserError
from robot.onsets import DEFAULT as ONSETS
from robot.params import Params
from robot.results import json_ready

ROOT = Path(__file__).resolve().parents[1]
CODE_PACKAGES = ("robot", "analytic", "mujoco_model", "drake_model", "compare")
# the default grid: the parameters that decide the verdicts over the ranges, sized so that
# the map finishes in well under 10 minutes at 2 jobs (~2000 s of MuJoCo ramps and the Drake subset)
DEFAULT_GRID = {
    "h": [0.075, 0.18, 0.29, 0.395, 0.5],
    "a": [0.01, 0.0575, 0.105, 0.1525, 0.2],
    "f": [0.3, 0.7, 1.1, 1.5],
    "radius": [0.5, 1.0, 2.0],
}
DRAKE_SUBSETS = ("corners", "none", "all")
AXIS_LIMIT = 64  # values per axis: a typo like num = 1e6 is refused before any run


def code_version() -> str:
    """A hash of every source file of the packages that decide a point's result."""
    h = hashlib.sha256()
    for package in CODE_PACKAGES:
        for f in sorted((ROOT / package).glob("*.py")):
            h.update(f.name.encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _axis(name: str, spec) -> list[float]:
    if isinstance(spec, dict):
        unknown = set(spec) - {"start", "stop", "num"}
        if unknown or not {"start", "stop", "num"} <= set(spec):
            raise UserError(f"grid axis {name}: give start, stop and num (got {sorted(spec)})")
        num = spec["num"]
        if not isinstance(num, int) or not 1 <= num <= AXIS_LIMIT:
            raise UserError(f"grid axis {name}: num = {num!r} must be a whole number from 1 to {AXIS_LIMIT}")
        values = np.linspace(float(spec["start"]), float(spec["stop"]), num).tolist()
    elif isinstance(spec, list) and spec:
        values = spec
    else:
        raise UserError(f"grid axis {name}: a non-empty list of numbers or {{start, stop, num}}")
    if not all(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in values):
        raise UserError(f"grid axis {name}: every value must be a finite number, got {values}")
    if len(values) > AXIS_LIMIT:
        raise UserError(f"grid axis {name}: {len(values)} values, at most {AXIS_LIMIT}")
    return [float(v) for v in values]


def load_grid(file: Path | None) -> dict:
    """The grid (``axes``, ``params``, ``drake``) from a TOML file, or the default; every error (a
    typo, an invalid range, a robot the models refuse) is a UserError before any run."""
    spec = {"grid": DEFAULT_GRID, "params": {}, "drake": {"subset": "corners"}}
    if file is not None:
        try:
            loaded = tomllib.loads(Path(file).read_text())
        except FileNotFoundError:
            raise UserError(f"--grid {file}: no such file") from None
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise UserError(f"--grid {file}: not a readable TOML file ({exc})") from None
        unknown = set(loaded) - {"grid", "params", "drake"}
        if unknown:
            raise UserError(f"--grid {file}: unknown table(s) {sorted(unknown)}; known: grid, params, drake")
        spec = {"grid": loaded.get("grid", DEFAULT_GRID), "params": loaded.get("params", {}),
                "drake": {"subset": "corners", **loaded.get("drake", {})}}
    fields = set(Params().to_dict())
    for name in list(spec["grid"]) + list(spec["params"]):
        if name != "radius" and name not in fields:
            raise UserError(f"grid: unknown parameter {name!r}; known: radius and {', '.join(sorted(fields))}")
    if "radius" not in spec["grid"]:
        raise UserError("grid: needs a radius axis (the turn radius of A, m)")
    if spec["drake"].get("subset") not in DRAKE_SUBSETS or set(spec["drake"]) - {"subset"}:
        raise UserError(f"grid [drake]: subset must be one of {', '.join(DRAKE_SUBSETS)}")
    axes = {name: _axis(name, v) for name, v in spec["grid"].items()}
    grid = {"axes": axes, "params": dict(spec["params"]), "drake": spec["drake"]["subset"]}
    for pt in points(grid):  # every robot must be one the models accept (Params validates)
        p = Params().replace(**pt["params"])
        if not pt["radius"] > p.l:
            raise UserError(f"grid: radius {pt['radius']} m must exceed l = {p.l} m (both wheels forward)")
    return grid


def points(grid: dict) -> list[dict]:
    """One ramp point per grid node and engine: MuJoCo everywhere, Drake on the grid's subset."""
    axes = grid["axes"]
    names = list(axes)
    out = []
    shape_axes = [n for n in names if n != "radius"][:2]  # the corner subset's axes
    for values in itertools.product(*(axes[n] for n in names)):
        node = dict(zip(names, values, strict=True))
        params = {**grid["params"], **{k: v for k, v in node.items() if k != "radius"}}
        base = {"kind": "ramp", "family": "map", "params": params, "radius": node["radius"]}
        out.append({**base, "engine": "mujoco"})
        if _in_drake_subset(grid, node, shape_axes):
            out.append({**base, "engine": "drake"})
    return out


def _in_drake_subset(grid: dict, node: dict, corner_axes: list[str]) -> bool:
    if grid["drake"] == "all":
        return True
    if grid["drake"] == "none" or node["radius"] != 1.0:
        return False
    return all(node[n] in (min(grid["axes"][n]), max(grid["axes"][n])) for n in corner_axes)


def point_key(point: dict, version: str) -> str:
    """The store key of a point: its full parameter set, radius, engine, settings and code version."""
    settings = runners.ENGINE_SETTINGS.get(point["engine"])
    what = {"params": Params().replace(**point["params"]).to_dict(), "radius": point["radius"],
            "engine": point["engine"], "engine_settings": settings.to_dict() if settings else "default",
            "onset_settings": ONSETS.to_dict(), "code": version}
    return hashlib.sha256(json.dumps(json_ready(what), sort_keys=True).encode()).hexdigest()[:20]


class Store:
    """The finished points of a map folder (``DIR/points/<key>.json``)."""

    def __init__(self, out_dir: Path):
        self.dir = Path(out_dir) / "points"
        self.dir.mkdir(parents=True, exist_ok=True)
        for stale in self.dir.glob(".*.tmp"):  # a write cut off by a kill: never a finished point
            stale.unlink(missing_ok=True)

    def done(self) -> dict[str, dict]:
        out = {}
        for f in self.dir.glob("*.json"):
            try:
                out[f.stem] = json.loads(f.read_text())
            except (OSError, ValueError):  # unreadable: rerun it
                f.unlink(missing_ok=True)
        return out

    def put(self, key: str, record: dict) -> None:
        tmp = self.dir / f".{key}.{os.getpid()}.tmp"
        tmp.write_text(json.dumps(json_ready(record), allow_nan=False))
        os.replace(tmp, self.dir / f"{key}.json")
