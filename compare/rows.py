"""A quasi-static ramp's records: its predictions, each engine's entry, the ramp's row.

A ramp's row (summary.json ``boundaries``, docs/schema.md) joins the predictions, which do not
depend on an engine (`RampPredictions`), and one `EngineEntry` per engine that ran it: what the
engine showed (`compare.observed.Observation`), eq. (5) on its inner wheel
(`compare.inner_wheel.InnerWheel`) and the onset tolerances measured for it (`RampTolerances`).
`RampEvaluation` is one engine's ramp as a worker returns it. `to_dict` gives the JSON form: an
entry's parts flattened into one object, the row's predictions beside its ``engines``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import pandas as pd

from compare.inner_wheel import InnerWheel
from compare.observed import Observation
from compare.points import RampPoint
from compare.resolution import Tolerance
from robot.records import Record


@dataclass(frozen=True)
class RampPredictions(Record):
    """The engine-independent part of a ramp's row (V |Omega| in m/s^2): the robot's h, f, a and
    the radius; eq. (8), eq. (13), 13-ext; the determinate limit with its binding constraint, wheel
    and predicted slip directions; the first-saturation band (equal and proportional split); the
    ramp itself. None where a prediction does not exist."""

    h_m: float
    f: float
    a_m: float
    radius_m: float
    eq8_slip_VOmega: float
    eq13_liftoff_VOmega: float
    ext_liftoff_VOmega: float | None
    limit_VOmega: float | None
    limit_binding: str
    limit_wheel: int | None
    limit_kind1: str | None
    limit_kind2: str | None
    equal_split_VOmega: float | None
    equal_split_wheel: int | None
    proportional_split_VOmega: float | None
    proportional_split_wheel: int | None
    ramp_VOmega_start: float
    ramp_VOmega_end: float
    ramp_dVdt_m_s2: float
    ramp_duration_s: float


@dataclass(frozen=True)
class RampTolerances(Record):
    """One engine's measured tolerances on one ramp (relative V |Omega|, `compare.resolution`): of
    its sliding onset, and where it has them, of its detected and its extrapolated lift-off."""

    onset: Tolerance
    liftoff_detected: Tolerance | None = None
    liftoff_extrapolation: Tolerance | None = None


@dataclass(frozen=True)
class EngineEntry(Record):
    """One engine's entry of a ramp's row: what it showed, eq. (5) on its inner wheel, its measured
    tolerances (once the study has measured them) and the file its series is written to."""

    obs: Observation
    inner: InnerWheel
    tolerances: RampTolerances | None = None
    series_file: str | None = None

    def to_dict(self) -> dict:
        t = self.tolerances
        return {**self.obs.to_dict(), **self.inner.to_dict(),
                "onset_tolerance": t.onset.to_dict() if t else None,
                "liftoff_detected_tolerance": t.liftoff_detected.to_dict() if t and t.liftoff_detected else None,
                "liftoff_extrapolation_tolerance": (t.liftoff_extrapolation.to_dict()
                                                    if t and t.liftoff_extrapolation else None),
                "series_file": self.series_file}


@dataclass(frozen=True)
class RampRow(Record):
    """A ramp's row: its family, name (``label``: its questions' case), predictions and the engines'
    entries; `key` is the ramp's identity (`compare.points.RampPoint.key`)."""

    family: str
    label: str
    pred: RampPredictions
    engines: Mapping[str, EngineEntry]
    key: tuple = field(default=(), repr=False)

    def to_dict(self) -> dict:
        return {"family": self.family, **self.pred.to_dict(), "label": self.label,
                "engines": {e: entry.to_dict() for e, entry in self.engines.items()}}


@dataclass(frozen=True)
class RampEvaluation(Record):
    """One engine's ramp, as a worker returns it (`compare.boundaries.evaluate`): the point, the
    predictions, the engine's entry, its onset events (``onsets`` table) and a 50 Hz series, both
    ending `compare.observed.POST_ONSET_S` after the onset."""

    point: RampPoint
    pred: RampPredictions
    entry: EngineEntry
    onsets: pd.DataFrame
    series: pd.DataFrame
