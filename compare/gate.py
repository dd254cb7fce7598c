"""`diffdrive check`: a study's questions as a CI gate, against a baseline study or the user's own
acceptance bounds.

* against a baseline (`against_baseline`): a question *regresses* when its outcome got worse
  (`WORSE`: an outcome's rank rose, or it changed within a rank, e.g. censored to preempted), when it
  is missing from the new study, or when an engine's value moved by more than its measured
  tolerance (the larger of the two studies'; an exact verdict, tolerance 0, may not move at all);
* against expectations (`against_expectations`, a TOML file): each ``[[expect]]`` table selects
  questions by ``criterion``, ``metric`` and ``case`` (shell-style patterns, default ``*``) and
  bounds them by ``outcome`` (one outcome or a list), ``max`` / ``min`` (every engine's value, in
  the question's unit), ``within`` (every engine's |value - 1|, for ratios). A selector that matches
  no question, an unknown key or an unknown outcome is an input error.

A study is read as a `StudyFile` (its questions as `compare.outcomes.Question`, its robot and
settings as summary.json writes them), an expectations file as `Expectation` records. Both give a
`GateResult`: one `CaseResult` per question (``passed`` and the reasons, with both numbers), which
`reports.gate` writes as JUnit XML and as a Markdown summary.
"""

from __future__ import annotations

import fnmatch
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from compare.outcomes import OUTCOMES, Question
from robot.errors import UserError
from robot.records import Record
from robot.staging import folder_kind

# how bad an outcome is: a change to a higher rank, or to another outcome of the same rank, is worse
RANK = {"holds": 0, "preempted": 1, "censored": 1, "fails": 2, "engines_disagree": 3}
# what two studies must share to be compared (unless --allow-different): the robot and the settings
SAME = ("params", "mode", "onset_settings", "mujoco_settings", "drake_settings")
EXPECT_KEYS = {"criterion", "metric", "case", "outcome", "max", "min", "within"}


@dataclass(frozen=True)
class CaseResult(Record):
    """One question's result in the gate: its key, its outcome, whether it passed and why not."""

    criterion: str
    metric: str
    case: str
    outcome: str
    passed: bool
    reasons: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        return f"{self.criterion} {self.metric} [{self.case}]"

    def to_dict(self) -> dict:
        return {"criterion": self.criterion, "metric": self.metric, "case": self.case, "outcome": self.outcome,
                "passed": self.passed, "reasons": list(self.reasons)}


@dataclass(frozen=True)
class GateResult(Record):
    """Every question's `CaseResult`, and what the gate compared (``against``)."""

    against: str
    cases: tuple[CaseResult, ...] = field(default_factory=tuple)

    @property
    def failed(self) -> list[CaseResult]:
        return [c for c in self.cases if not c.passed]

    def to_dict(self) -> dict:
        return {"against": self.against, "cases": [c.to_dict() for c in self.cases]}


@dataclass(frozen=True)
class StudyFile(Record):
    """A study folder as the gate reads it: its questions, and each of `SAME` (the robot and the
    settings) as its summary.json text (two studies are comparable when these are equal)."""

    folder: Path
    questions: tuple[Question, ...]
    same: tuple[tuple[str, str], ...]


def load_study(folder: str | Path, what: str = "STUDY") -> StudyFile:
    """A study folder's questions and settings (UserError for anything else)."""
    folder = Path(folder)
    if not (folder / "summary.json").is_file():
        raise UserError(f"{what} {folder}: not a study folder (no summary.json)")
    kind = folder_kind(folder)
    if kind != "study":
        raise UserError(f"{what} {folder}: a {kind or 'foreign'} folder, not a study folder")
    try:
        summary = json.loads((folder / "summary.json").read_text())
        questions = summary.get("questions")
        if not isinstance(questions, list):
            raise UserError(f"{what} {folder}: its summary.json has no questions (a study from before outcomes: "
                            "rerun it)")
        parsed = tuple(Question.from_dict(q) for q in questions)
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        raise UserError(f"{what} {folder}: summary.json unreadable ({exc})") from None
    return StudyFile(folder, parsed, tuple((k, json.dumps(summary.get(k), sort_keys=True)) for k in SAME))


def differences(new: StudyFile, old: StudyFile) -> list[str]:
    """What differs between two studies' robots and settings (`SAME`), one line each."""
    out = []
    for (key, a_text), (_, b_text) in zip(old.same, new.same, strict=True):
        if a_text == b_text:
            continue
        a, b = json.loads(a_text), json.loads(b_text)
        if isinstance(a, dict) and isinstance(b, dict):
            names = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
            out.append(f"{key}: " + ", ".join(f"{k} {a.get(k)!r} -> {b.get(k)!r}" for k in names[:6]))
        else:
            out.append(f"{key}: {a!r} -> {b!r}")
    return out


def _value_moves(new_q: Question, old_q: Question) -> list[str]:
    out = []
    for engine, o in old_q.engines.items():
        n = new_q.engines.get(engine)
        if n is None or o.value is None or n.value is None:
            continue
        tol = max(o.tolerance or 0.0, n.tolerance or 0.0)
        moved = abs(n.value - o.value)
        if moved > tol * (1 + 1e-12):
            out.append(f"{engine} value moved {o.value:.6g} -> {n.value:.6g} ({moved:.3g} > tolerance "
                       f"{tol:.3g}, {new_q.unit})")
    return out


def against_baseline(new: StudyFile, old: StudyFile, allow_different: bool = False) -> GateResult:
    """Each question of `old` (and of `new`) checked for a regression (module docstring)."""
    diff = differences(new, old)
    if diff and not allow_different:
        raise UserError("the studies differ (pass --allow-different to compare them anyway): " + "; ".join(diff))
    new_by = {q.key: q for q in new.questions}
    cases = []
    for old_q in old.questions:
        n = new_by.pop(old_q.key, None)
        if n is None:
            why = f"missing from the study (was {old_q.outcome})"
            cases.append(CaseResult(*old_q.key, "missing", False, (why,)))
            continue
        reasons = []
        if n.outcome != old_q.outcome and RANK[n.outcome] >= RANK[old_q.outcome]:
            detail = f" ({n.detail})" if n.detail else ""
            reasons.append(f"outcome {old_q.outcome} -> {n.outcome}{detail}")
        reasons += _value_moves(n, old_q)
        cases.append(CaseResult(*n.key, n.outcome, not reasons, tuple(reasons)))
    cases += [CaseResult(*k, q.outcome, True, ()) for k, q in new_by.items()]  # new questions: reported
    return GateResult("baseline", tuple(cases))


@dataclass(frozen=True)
class Expectation(Record):
    """One ``[[expect]]`` table: its selectors (shell-style patterns) and bounds (module docstring)."""

    criterion: str = "*"
    metric: str = "*"
    case: str = "*"
    outcome: tuple[str, ...] | None = None
    max: float | None = None
    min: float | None = None
    within: float | None = None

    def selects(self, q: Question) -> bool:
        return all(fnmatch.fnmatchcase(v, pattern) for v, pattern in zip(q.key, (self.criterion, self.metric,
                                                                                  self.case), strict=True))

    @property
    def selector(self) -> str:
        given = [(k, getattr(self, k)) for k in ("criterion", "metric", "case") if getattr(self, k) != "*"]
        return ", ".join(f"{k} = {v!r}" for k, v in given) or "everything"


def load_expectations(file: str | Path) -> list[Expectation]:
    """The ``[[expect]]`` tables of an expectations file, checked (UserError on any input error)."""
    file = Path(file)
    try:
        spec = tomllib.loads(file.read_text())
    except OSError as exc:
        raise UserError(f"--expect {file}: cannot read it ({exc.strerror or exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise UserError(f"--expect {file}: not valid TOML ({exc})") from None
    unknown = set(spec) - {"expect"}
    items = spec.get("expect")
    if unknown or not isinstance(items, list) or not items or not all(isinstance(x, dict) for x in items):
        raise UserError(f"--expect {file}: needs one or more [[expect]] tables and nothing else")
    return [_expectation(item, f"--expect {file}: expectation {i}") for i, item in enumerate(items, 1)]


def _expectation(item: dict[str, object], where: str) -> Expectation:
    bad = set(item) - EXPECT_KEYS
    if bad:
        raise UserError(f"{where}: unknown key(s) {', '.join(sorted(bad))}; known: {', '.join(sorted(EXPECT_KEYS))}")
    if not set(item) & {"outcome", "max", "min", "within"}:
        raise UserError(f"{where} bounds nothing (give outcome, max, min "
                        "or within)")
    outcomes = item.get("outcome")
    allowed = None if outcomes is None else tuple([outcomes] if isinstance(outcomes, str) else outcomes)
    for o in allowed or ():
        if o not in OUTCOMES:
            raise UserError(f"{where}: unknown outcome {o!r}; known: {', '.join(OUTCOMES)}")
    for k in ("max", "min", "within"):
        if k in item and (isinstance(item[k], bool) or not isinstance(item[k], int | float)
                          or not math.isfinite(item[k])):
            raise UserError(f"{where}: {k} must be a finite number")
    for k in ("criterion", "metric", "case"):
        if not isinstance(item.get(k, "*"), str):
            raise UserError(f"{where}: {k} must be a string (a pattern)")
    return Expectation(*(item.get(k, "*") for k in ("criterion", "metric", "case")), allowed,
                       *(item.get(k) for k in ("max", "min", "within")))


def _violations(item: Expectation, q: Question) -> list[str]:
    out = []
    if item.outcome is not None and q.outcome not in item.outcome:
        out.append(f"outcome {q.outcome}, expected {' or '.join(item.outcome)}")
    for engine, a in q.engines.items():
        v = a.value
        checks = [("max", lambda x, b: x <= b, "above the maximum"), ("min", lambda x, b: x >= b, "below the minimum")]
        for key, ok, what in checks:
            bound = getattr(item, key)
            if bound is not None and (v is None or not ok(v, bound)):
                out.append(f"{engine} value {'none' if v is None else f'{v:.6g}'} {what} {bound:g} ({q.unit})")
        if item.within is not None and (v is None or abs(v - 1) > item.within):
            shown = "none" if v is None else f"{v:.6g} (|value - 1| = {abs(v - 1):.3g})"
            out.append(f"{engine} value {shown} not within {item.within:g} of 1")
    return out


def against_expectations(new: StudyFile, items: list[Expectation], file: str = "--expect") -> GateResult:
    """Each question checked against every expectation that selects it (module docstring)."""
    for i, item in enumerate(items, 1):
        if not any(item.selects(q) for q in new.questions):
            raise UserError(f"{file}: expectation {i} ({item.selector}) matches no question of the study")
    cases = []
    for q in new.questions:
        reasons = [r for item in items if item.selects(q) for r in _violations(item, q)]
        cases.append(CaseResult(*q.key, q.outcome, not reasons, tuple(reasons)))
    return GateResult("expectations", tuple(cases))
