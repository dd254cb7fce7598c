"""Outcomes: what each question of the study found, across the engines that judged it.

A *question* is one criterion (a paper equation, an extended criterion or the determinate limit),
one metric and one case (a scenario, or a ramp named by its family and index: `Question.case`,
with its values in `Question.label`). Each engine that ran the case gives an `EngineAnswer`: its
status (`STATUSES`) and, where it measured one, its value, its tolerance and the reference the
value is compared with (1 for a ratio, 0 for an error). The question's outcome (`OUTCOMES`) comes
from the engines' statuses alone:

* ``holds`` / ``fails`` / ``unresolved`` / ``preempted`` / ``censored``: every engine that judged
  it found that (``unresolved``: the cross-check's measured resolution exceeds its ceiling,
  `compare.resolution.CEILING`, so it cannot tell; ``preempted``: another event came first, its
  margin below 1; ``censored``: the run ended before the event);
* ``engines_disagree``: the engines' statuses differ.

How far apart the engines' values are is a finding of its own beside the outcome
(`Agreement`: the gap, the allowance and what the allowance is made of; `compare.tolerances`),
never a reason to change the outcome. `Question.only` names the one engine that judged a question
where only one did ("holds, MuJoCo only").

summary.json ``questions`` holds `Question.to_dict()` of every question (docs/schema.md).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import pandas as pd

from robot.records import Record
from robot.vocabulary import ENGINE_LABEL, LOAD_UNIT, OUTCOME_LABEL, OUTCOMES, STATUSES

__all__ = ["ENGINE_LABEL", "OUTCOMES", "OUTCOME_LABEL", "STATUSES"]  # the vocabulary, defined in robot.vocabulary



@dataclass(frozen=True)
class EngineAnswer:
    """One engine's answer to a question: `status` (one of STATUSES), the measured `value`, its
    `tolerance` and the `reference` it is compared with (None where the event was preempted or
    censored), one sentence of what happened, where the tolerance's components are written
    (`tolerance_name`) and, for a preempted or a late event, the `margin` (the event that came
    first, or the furthest the run got, over the predicted one, as a ratio of V |Omega|)."""

    status: str
    value: float | None = None
    tolerance: float | None = None
    detail: str = ""
    tolerance_name: str = ""
    margin: float | None = None
    reference: float | None = None

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ValueError(f"status {self.status!r}: one of {', '.join(STATUSES)}")

    @property
    def passed(self) -> bool | None:
        return None if self.status in ("preempted", "censored", "unresolved") else self.status == "holds"

    def to_dict(self) -> dict:
        return {"status": self.status, "value": self.value, "tolerance": self.tolerance, "passed": self.passed,
                "detail": self.detail, "tolerance_name": self.tolerance_name, "margin": self.margin,
                "reference": self.reference}

    @classmethod
    def from_dict(cls, d: Mapping[str, object]) -> EngineAnswer:
        """An answer as summary.json has it (`to_dict`; ``passed`` follows from the status)."""
        return cls(str(d["status"]), d.get("value"), d.get("tolerance"), str(d.get("detail") or ""),
                   str(d.get("tolerance_name") or ""), d.get("margin"), d.get("reference"))


def judged(value: float, tolerance: float, reference: float | None = None, passed: bool | None = None,
           detail: str = "", tolerance_name: str = "", margin: float | None = None) -> EngineAnswer:
    """An answer with a measured value: holds when `passed`, which defaults to |value - reference|
    <= tolerance. One of `reference` (1 for a ratio, 0 for an error) and `passed` must be given: a
    value is never judged against an implied reference."""
    if passed is None and reference is None:
        raise ValueError("judged: give the reference the value is compared with (1 for a ratio, 0 for an error)")
    ok = abs(value - reference) <= tolerance if passed is None else passed
    return EngineAnswer("holds" if ok else "fails", float(value), float(tolerance), detail, tolerance_name,
                        margin, None if reference is None else float(reference))


@dataclass(frozen=True)
class Agreement(Record):
    """How far apart two or more engines' values of one question are: the largest pairwise `gap`
    and the `allowance` it is held against (both in the question's unit; relative for a ratio),
    whether the gap is within it (`agree`) and what the allowance is made of (`made_of`)."""

    gap: float
    allowance: float
    agree: bool
    made_of: str


@dataclass(frozen=True)
class Question:
    """One question with its outcome across engines (module docstring): its key (criterion,
    metric, case), its `label` for people (the case's values), its unit, outcome, detail, each
    engine's answer and, where two or more engines measured a value, their `agreement`."""

    criterion: str
    metric: str
    case: str
    unit: str
    outcome: str
    detail: str
    engines: dict[str, EngineAnswer] = field(default_factory=dict)
    label: str = ""
    agreement: Agreement | None = None

    def to_dict(self) -> dict:
        skip = ("engines", "agreement")
        return {**{f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name not in skip},
                "engines": {name: a.to_dict() for name, a in self.engines.items()},
                "agreement": self.agreement.to_dict() if self.agreement else None}

    @classmethod
    def from_dict(cls, d: Mapping[str, object]) -> Question:
        """A question as summary.json has it (`to_dict`)."""
        agreement = d.get("agreement")
        return cls(str(d["criterion"]), str(d["metric"]), str(d["case"]), str(d.get("unit") or ""),
                   str(d["outcome"]), str(d.get("detail") or ""),
                   {name: EngineAnswer.from_dict(a) for name, a in (d.get("engines") or {}).items()},
                   str(d.get("label") or d["case"]), Agreement(**agreement) if isinstance(agreement, dict) else None)

    @property
    def key(self) -> tuple[str, str, str]:
        """What identifies the question across studies: criterion, metric and case."""
        return self.criterion, self.metric, self.case

    @property
    def only(self) -> str | None:
        """The one engine that judged the question, where only one did."""
        return next(iter(self.engines)) if len(self.engines) == 1 else None

    @property
    def said(self) -> str:
        """The outcome as a reader is told it: "holds", "fails, MuJoCo only", ..."""
        text = OUTCOME_LABEL[self.outcome]
        return f"{text}, {ENGINE_LABEL.get(self.only, self.only)} only" if self.only else text


def shown(value: float, unit: str) -> str:
    """A value as the report shows it: a fraction of Ns in % of Ns, anything else plain."""
    return f"{100 * value:.3g} % of Ns" if unit == LOAD_UNIT else f"{value:.4g}"


# how far apart two judged answers may be in a verdict's unit: (a, b, unit) -> Agreement
AgreeIn = Callable[[EngineAnswer, EngineAnswer, str], Agreement]


def outcome_of(answers: Mapping[str, EngineAnswer]) -> tuple[str, str]:
    """(outcome, detail) of one question from its engines' statuses (module docstring)."""
    statuses = {a.status for a in answers.values()}
    if len(statuses) > 1:
        return "engines_disagree", "; ".join(f"{ENGINE_LABEL.get(name, name)}: {a.status}"
                                             + (f" ({a.detail})" if a.detail else "") for name, a in answers.items())
    first = next(iter(answers.values()))
    status = statuses.pop()
    return status, first.detail if len(answers) == 1 or status in ("preempted", "censored") else ""


def agreement_of(answers: Mapping[str, EngineAnswer], agree: AgreeIn, unit: str) -> Agreement | None:
    """The widest-apart pair of the engines' measured values against its allowance (`agree`), or
    None where fewer than two engines measured one."""
    judged_ = [a for a in answers.values() if a.value is not None and a.tolerance is not None]
    pairs = [agree(a, b, unit) for i, a in enumerate(judged_) for b in judged_[i + 1:]]
    return max(pairs, key=lambda g: (not g.agree, g.gap - g.allowance)) if pairs else None


QuestionKey = tuple[str, str, str, str]  # criterion, metric, case, unit


def questions(answers: Mapping[QuestionKey, Mapping[str, EngineAnswer]], agree: AgreeIn,
              labels: Mapping[str, str] | None = None) -> list[Question]:
    """Every question from `answers` {(criterion, metric, case, unit): {engine: answer}}, with the
    engines' agreement (`agree`) and each case's label (`labels`, by case; default the case)."""
    out = []
    for (criterion, metric, case, unit), by_engine in answers.items():
        outcome, detail = outcome_of(by_engine)
        out.append(Question(criterion, metric, case, unit, outcome, detail, dict(by_engine),
                            (labels or {}).get(case, case), agreement_of(by_engine, agree, unit)))
    return out


def to_pandas(qs: list[Question]) -> pd.DataFrame:
    """One row per question and engine: criterion, metric, case, label, unit, outcome, engine,
    status, value, tolerance, passed, ..., and the engines' agreement (gap, allowance, agree)."""
    rows = [{"criterion": q.criterion, "metric": q.metric, "case": q.case, "label": q.label, "unit": q.unit,
             "outcome": q.outcome, "engine": name, **{k: v for k, v in a.to_dict().items() if k != "tolerance_name"},
             "engines_gap": q.agreement.gap if q.agreement else None,
             "engines_allowance": q.agreement.allowance if q.agreement else None,
             "engines_agree": q.agreement.agree if q.agreement else None}
            for q in qs for name, a in q.engines.items()]
    return pd.DataFrame(rows)


def counts(qs: list[Question]) -> dict[str, int]:
    """How many questions have each outcome (every outcome listed, zeros included)."""
    return {o: sum(q.outcome == o for q in qs) for o in OUTCOMES}


def agreement_counts(qs: list[Question]) -> dict[str, int]:
    """The cross-check's own finding: of the questions two engines measured, how many have values
    within their allowance (``agree``) and how many beyond it (``differ``)."""
    found = [q.agreement for q in qs if q.agreement is not None]
    return {"agree": sum(a.agree for a in found), "differ": sum(not a.agree for a in found)}
