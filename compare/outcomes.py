"""Outcomes: what each question of the study found, across the engines that judged it.

A *question* is one criterion (a paper equation, an extended criterion or the determinate limit),
one metric and one case (a scenario or a ramp). Each engine that ran the case gives an
`EngineAnswer`: its status, and where it measured one its value, its tolerance and whether the
value lies within it. The question's `Outcome` (`OUTCOMES`):

* ``holds``: within its measured tolerance in every engine that ran it;
* ``fails``: outside it in every engine;
* ``engines_disagree``: the engines' statuses differ, or their values differ by more than their
  measured disagreement (`compare.tolerances.engines_agree`);
* ``preempted``: the predicted event cannot occur because another came first (eq. (13)'s lift-off
  when the robot slid before it, or a sliding criterion when a wheel really left the floor first);
* ``censored``: the run ended before the event (the detail says up to where).

summary.json ``questions`` holds `Question.to_dict()` of every question (docs/schema.md).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import pandas as pd

OUTCOMES = ("holds", "fails", "engines_disagree", "preempted", "censored")
STATUSES = ("holds", "fails", "preempted", "censored")  # what one engine can find


@dataclass(frozen=True)
class EngineAnswer:
    """One engine's answer to a question: `status` (one of STATUSES), the measured `value` and its
    `tolerance` (None where the event was preempted or censored), whether the value passed, one
    sentence of what happened, where the tolerance's components are written (`tolerance_name`) and,
    for a preempted event, the `margin` (the event that came first over the predicted one, as a
    ratio of V |Omega|)."""

    status: str
    value: float | None = None
    tolerance: float | None = None
    detail: str = ""
    tolerance_name: str = ""
    margin: float | None = None

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ValueError(f"status {self.status!r}: one of {', '.join(STATUSES)}")

    @property
    def passed(self) -> bool | None:
        return None if self.status in ("preempted", "censored") else self.status == "holds"

    def to_dict(self) -> dict:
        return {"status": self.status, "value": self.value, "tolerance": self.tolerance, "passed": self.passed,
                "detail": self.detail, "tolerance_name": self.tolerance_name, "margin": self.margin}

    @classmethod
    def from_dict(cls, d: Mapping[str, object]) -> EngineAnswer:
        """An answer as summary.json has it (`to_dict`; ``passed`` follows from the status)."""
        return cls(str(d["status"]), d.get("value"), d.get("tolerance"), str(d.get("detail") or ""),
                   str(d.get("tolerance_name") or ""), d.get("margin"))


def judged(value: float, tolerance: float, passed: bool | None = None, detail: str = "",
           tolerance_name: str = "") -> EngineAnswer:
    """An answer with a measured value: holds when `passed` (default |value| <= tolerance)."""
    ok = abs(value) <= tolerance if passed is None else passed
    return EngineAnswer("holds" if ok else "fails", float(value), float(tolerance), detail, tolerance_name)


@dataclass(frozen=True)
class Question:
    """One question with its outcome across engines (module docstring)."""

    criterion: str
    metric: str
    case: str
    unit: str
    outcome: str
    detail: str
    engines: dict[str, EngineAnswer] = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {**{f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "engines"},
                "engines": {name: a.to_dict() for name, a in self.engines.items()}}

    @classmethod
    def from_dict(cls, d: Mapping[str, object]) -> Question:
        """A question as summary.json has it (`to_dict`)."""
        return cls(str(d["criterion"]), str(d["metric"]), str(d["case"]), str(d.get("unit") or ""),
                   str(d["outcome"]), str(d.get("detail") or ""),
                   {name: EngineAnswer.from_dict(a) for name, a in (d.get("engines") or {}).items()})

    @property
    def key(self) -> tuple[str, str, str]:
        """What identifies the question across studies: criterion, metric and case."""
        return self.criterion, self.metric, self.case


def shown(value: float, unit: str) -> str:
    """A value as the report shows it: a fraction of Ns in % of Ns, anything else plain."""
    return f"{100 * value:.3g} % of Ns" if unit == "1 (of Ns)" else f"{value:.4g}"


Agree = Callable[[EngineAnswer, EngineAnswer], bool]  # do two judged answers agree
AgreeIn = Callable[[EngineAnswer, EngineAnswer, str], bool]  # ... in a verdict's unit


def outcome_of(answers: dict[str, EngineAnswer], agree: Agree, unit: str = "") -> tuple[str, str]:
    """(outcome, detail) of one question from its engines' answers; `agree(a, b)`: do two judged
    answers agree within the engines' measured disagreement; `unit`: the values' (for the detail)."""
    statuses = {a.status for a in answers.values()}
    if len(statuses) > 1:
        return "engines_disagree", "; ".join(f"{name}: {a.status}" + (f" ({a.detail})" if a.detail else "")
                                             for name, a in answers.items())
    status = statuses.pop()
    judged_ = [a for a in answers.values() if a.value is not None]
    if status in ("holds", "fails") and len(judged_) > 1:
        for i, a in enumerate(judged_):
            for b in judged_[i + 1:]:
                if not agree(a, b):
                    values = ", ".join(f"{n} {shown(x.value, unit)}" for n, x in answers.items()
                                       if x.value is not None)
                    return "engines_disagree", f"both {status}, but the values differ beyond their agreement ({values})"
    first = next(iter(answers.values()))
    return status, first.detail if len(answers) == 1 or status in ("preempted", "censored") else ""


def questions(answers: dict[tuple[str, str, str, str], dict[str, EngineAnswer]], agree: AgreeIn) -> list[Question]:
    """Every question from `answers` {(criterion, metric, case, unit): {engine: answer}}."""
    out = []
    for (criterion, metric, case, unit), by_engine in answers.items():
        outcome, detail = outcome_of(by_engine, lambda a, b, u=unit: agree(a, b, u), unit)
        out.append(Question(criterion, metric, case, unit, outcome, detail, dict(by_engine)))
    return out


def to_pandas(qs: list[Question]) -> pd.DataFrame:
    """One row per question and engine: criterion, metric, case, unit, outcome, engine, status,
    value, tolerance, passed."""
    rows = [{"criterion": q.criterion, "metric": q.metric, "case": q.case, "unit": q.unit, "outcome": q.outcome,
             "engine": name, **{k: v for k, v in a.to_dict().items() if k != "tolerance_name"}}
            for q in qs for name, a in q.engines.items()]
    return pd.DataFrame(rows)


def counts(qs: list[Question]) -> dict[str, int]:
    """How many questions have each outcome (every outcome listed, zeros included)."""
    return {o: sum(q.outcome == o for q in qs) for o in OUTCOMES}

