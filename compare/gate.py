"""`diffdrive check`: a study's questions as a CI gate, against a baseline study or the user's own
acceptance bounds.

Questions are paired across studies by their key (criterion, metric, case; `Question.key`), which
does not depend on the robot: a ramp's case is "<family>-<NN>" (``boundary-03``), its values
(h, f, a, R) are its `Question.label`.

* against a baseline (`against_baseline`): each question is judged against its own tolerance, the
  larger of the two studies' tolerances for that question and engine. A question *fails* when its
  outcome got worse (`RANK`: an outcome's rank rose, or it changed within a rank, e.g. censored to
  preempted), when an engine's value moved by more than that tolerance (an exact verdict, tolerance
  0, may not move at all), when an engine's value became none or appeared, or when it was
  *removed* (in the baseline only). A changed outcome is each result's headline: the first of its
  reasons (a better outcome whose values stayed within their tolerances passes, with the change as
  a note). A *new* question (in the study only) is reported and passes; a changed label (the same
  case with other values, e.g. another robot under --allow-different) is a note.
* against expectations (`against_expectations`, a TOML file): each ``[[expect]]`` table selects
  questions by ``criterion``, ``metric`` and ``case`` (shell-style patterns, default ``*``) and
  bounds them by ``outcome`` (one outcome or a list), ``max`` / ``min`` (every engine's value) and
  ``within`` (every engine's |value - 1|, for ratios). The value bounds are read in the unit the
  report shows (`DISPLAY`: % of Ns for a load, plain numbers for ratios and yes/no), unless the
  table names its ``unit`` (`BOUND_UNITS`: "% of Ns", "fraction of Ns" or "1 (of Ns)" for a load;
  "1", "ratio" or "1 (relative V|Omega|)" for a ratio; "1" or "1 (1 = yes)" for a yes/no), which
  must then fit every question it selects. Questions no table selects are *skipped*. Input errors
  (one line each): an unknown key, outcome or unit, ``min`` above ``max``, a unit that does not fit
  a selected question, and a selector that matches nothing (the message lists the study's criteria,
  metrics or a few cases).

A study is read as a `StudyFile` (its questions as `compare.outcomes.Question`, its robot and
settings as summary.json writes them), an expectations file as `Expectation` records. Both give a
`GateResult`: one `CaseResult` per question (``passed``, ``skipped``, the reasons with both numbers
and the notes), which `reports.gate` writes as JUnit XML and as a Markdown summary.
"""

from __future__ import annotations

import difflib
import fnmatch
import json
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from compare.outcomes import OUTCOMES, EngineAnswer, Question
from robot.errors import UserError
from robot.records import Record
from robot.staging import folder_kind

# how bad an outcome is: a change to a higher rank, or to another outcome of the same rank, is worse
RANK = {"holds": 0, "unresolved": 1, "preempted": 1, "censored": 1, "fails": 2, "engines_disagree": 3}
# what two studies must share to be compared (unless --allow-different): the robot and the settings
SAME = ("params", "mode", "onset_settings", "mujoco_settings", "drake_settings")
EXPECT_KEYS = {"criterion", "metric", "case", "outcome", "max", "min", "within", "unit"}
SELECTORS = ("criterion", "metric", "case")
LOAD, RATIO, EXACT = "1 (of Ns)", "1 (relative V|Omega|)", "1 (1 = yes)"  # the questions' units
# the unit the report shows a question's values in: {question unit: (name, display value per unit value)}
DISPLAY = {LOAD: ("% of Ns", 100.0)}  # any other unit: plain, as stored
# what an expectation's ``unit`` may name: {name: (the question units it fits, its value per question unit)}
BOUND_UNITS = {"% of Ns": ((LOAD,), 100.0), "fraction of Ns": ((LOAD,), 1.0), LOAD: ((LOAD,), 1.0),
               "1": ((RATIO, EXACT), 1.0), "ratio": ((RATIO,), 1.0), RATIO: ((RATIO,), 1.0), EXACT: ((EXACT,), 1.0)}
MOVE_SLACK = 1e-12  # relative: a move equal to its tolerance, a value equal to its bound, up to rounding, meets it


def shown(value: float | None, unit: str) -> str:
    """A value in the unit the report shows it in (`DISPLAY`; six significant digits), or "none"."""
    if value is None:
        return "none"
    name, scale = DISPLAY.get(unit, ("", 1.0))
    return f"{value * scale:.6g} {name}" if name else f"{value:.6g}"


def unit_note(unit: str) -> str:
    """What to add after a plain number so that its unit is named: "" for a shown load (its value
    names it), " (relative V|Omega|)" for a ratio, " (1 = yes)" for a yes/no, " (<unit>)" otherwise."""
    if unit in DISPLAY:
        return ""
    inner = re.fullmatch(r"1 \((.*)\)", unit)
    return f" ({inner.group(1) if inner else unit})"


@dataclass(frozen=True)
class CaseResult(Record):
    """One question's result in the gate: its key and label, its outcome (in the new study; "removed"
    for a question only the baseline has), whether it passed, whether no expectation selected it
    (`skipped`: it fails nothing, so `passed` is true, but it is counted apart), why it failed
    (`reasons`: a changed outcome first), what is reported without failing (`notes`), the
    baseline's outcome where it differs (`was`) and whether the question is ``new`` or ``removed``
    against the baseline (`change`; "" otherwise)."""

    criterion: str
    metric: str
    case: str
    outcome: str
    passed: bool
    reasons: tuple[str, ...] = ()
    label: str = ""
    skipped: bool = False
    notes: tuple[str, ...] = ()
    was: str = ""
    change: str = ""

    @property
    def name(self) -> str:
        """The question for people: "<criterion> <metric> [<case>]", then its label where it says more."""
        label = f" {self.label}" if self.label and self.label != self.case else ""
        return f"{self.criterion} {self.metric} [{self.case}]{label}"


@dataclass(frozen=True)
class GateResult(Record):
    """Every question's `CaseResult`, and what the gate compared (``against``: "baseline" or
    "expectations")."""

    against: str
    cases: tuple[CaseResult, ...] = field(default_factory=tuple)

    @property
    def failed(self) -> list[CaseResult]:
        """The questions that failed, those whose outcome changed first."""
        return sorted((c for c in self.cases if not c.passed), key=lambda c: not c.was)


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
        unknown = sorted({q.outcome for q in parsed} - set(OUTCOMES))
        if unknown:
            raise UserError(f"{what} {folder}: summary.json has unknown outcome(s) {', '.join(unknown)} (a study "
                            "from another version of diffdrive-validation?)")
    except UserError:
        raise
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


def _status(a: EngineAnswer | None) -> str:
    return "not judged" if a is None else a.status


def value_moves(new_q: Question, old_q: Question) -> list[str]:
    """Each engine's value that moved by more than its tolerance (the larger of the two studies'
    tolerances for this question and engine, 0 where neither has one), became none or appeared,
    one sentence each with both values, the move and the tolerance in the report's unit."""
    out = []
    unit = new_q.unit
    for engine in dict.fromkeys([*old_q.engines, *new_q.engines]):
        o, n = old_q.engines.get(engine), new_q.engines.get(engine)
        was, now = (None if a is None else a.value for a in (o, n))
        if was is None and now is None:
            continue
        if now is None:
            out.append(f"{engine} value {shown(was, unit)} -> none ({_status(n)})")
            continue
        if was is None:
            out.append(f"{engine} value appeared: none ({_status(o)}) -> {shown(now, unit)}")
            continue
        tolerance = max((a.tolerance for a in (o, n) if a.tolerance is not None), default=0.0)
        moved = abs(now - was)
        if moved > tolerance + MOVE_SLACK * max(abs(was), abs(now), tolerance):
            out.append(f"{engine} value moved {shown(was, unit)} -> {shown(now, unit)} by {shown(moved, unit)}, "
                       f"more than its tolerance {shown(tolerance, unit)}{unit_note(unit)}")
    return out


def _compared(new_q: Question, old_q: Question) -> CaseResult:
    """One question found in both studies, judged (module docstring)."""
    reasons, notes = [], []
    moves = value_moves(new_q, old_q)
    was = old_q.outcome if new_q.outcome != old_q.outcome else ""
    if was:
        worse = RANK[new_q.outcome] >= RANK[old_q.outcome]
        detail = f" ({new_q.detail})" if new_q.detail else ""
        change = f"outcome {old_q.outcome} -> {new_q.outcome}{detail}" + ("" if worse else " (better)")
        (reasons if worse or moves else notes).append(change)
    reasons += moves
    if new_q.label != old_q.label:
        notes.append(f"label changed: {old_q.label} -> {new_q.label}")
    return CaseResult(*new_q.key, new_q.outcome, not reasons, tuple(reasons), new_q.label, notes=tuple(notes),
                      was=was)


def against_baseline(new: StudyFile, old: StudyFile, allow_different: bool = False) -> GateResult:
    """Every question of `new` against the baseline `old` (paired by key), then the questions only
    `old` has, as removed (module docstring)."""
    diff = differences(new, old)
    if diff and not allow_different:
        raise UserError("the studies differ (pass --allow-different to compare them anyway): " + "; ".join(diff))
    old_by = {q.key: q for q in old.questions}
    cases = []
    for q in new.questions:
        o = old_by.pop(q.key, None)
        if o is None:
            cases.append(CaseResult(*q.key, q.outcome, True, (), q.label, notes=("new: not in the baseline",),
                                    change="new"))
        else:
            cases.append(_compared(q, o))
    cases += [CaseResult(*k, "removed", False, (f"removed: in the baseline ({o.outcome}), not in the study",),
                         o.label, change="removed") for k, o in old_by.items()]
    return GateResult("baseline", tuple(cases))


@dataclass(frozen=True)
class Expectation(Record):
    """One ``[[expect]]`` table: its selectors (shell-style patterns), its bounds and the unit its
    value bounds are in (`unit`, one of `BOUND_UNITS`; None: each question's display unit)."""

    criterion: str = "*"
    metric: str = "*"
    case: str = "*"
    outcome: tuple[str, ...] | None = None
    max: float | None = None
    min: float | None = None
    within: float | None = None
    unit: str | None = None

    def selects(self, q: Question) -> bool:
        return all(fnmatch.fnmatchcase(v, pattern) for v, pattern in zip(q.key, self.patterns, strict=True))

    @property
    def patterns(self) -> tuple[str, str, str]:
        return self.criterion, self.metric, self.case

    @property
    def bounds_values(self) -> bool:
        return any(b is not None for b in (self.max, self.min, self.within))

    @property
    def selector(self) -> str:
        given = [(k, getattr(self, k)) for k in SELECTORS if getattr(self, k) != "*"]
        return ", ".join(f"{k} = {v!r}" for k, v in given) or "everything"

    def per_unit(self, q: Question) -> float:
        """How many of this table's bound units make one of `q`'s unit (100 for % of Ns on a load)."""
        if self.unit is not None:
            return BOUND_UNITS[self.unit][1]
        return DISPLAY.get(q.unit, ("", 1.0))[1]

    def named(self, q: Question) -> str:
        """The unit written after a number of this table's on question `q`: "% of Ns" or "fraction of
        Ns" for a load, "" for a plain number (its unit is named once, after the bound)."""
        if q.unit != LOAD:
            return ""
        return "% of Ns" if self.per_unit(q) == 100.0 else "fraction of Ns"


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
    return [expectation(item, f"--expect {file}: expectation {i}") for i, item in enumerate(items, 1)]


def expectation(item: dict[str, object], where: str) -> Expectation:
    """One ``[[expect]]`` table as an `Expectation`, checked on its own (UserError naming `where`)."""
    bad = set(item) - EXPECT_KEYS
    if bad:
        raise UserError(f"{where}: unknown key(s) {', '.join(sorted(bad))}; known: {', '.join(sorted(EXPECT_KEYS))}")
    if not set(item) & {"outcome", "max", "min", "within"}:
        raise UserError(f"{where} bounds nothing (give outcome, max, min or within)")
    outcomes = item.get("outcome")
    allowed = None if outcomes is None else tuple([outcomes] if isinstance(outcomes, str) else
                                                   outcomes if isinstance(outcomes, list) else [outcomes])
    for o in allowed or ():
        if o not in OUTCOMES:
            raise UserError(f"{where}: unknown outcome {o!r}; known: {', '.join(OUTCOMES)}")
    for k in ("max", "min", "within"):
        if k in item and (isinstance(item[k], bool) or not isinstance(item[k], int | float)
                          or not math.isfinite(item[k])):
            raise UserError(f"{where}: {k} must be a finite number")
    if "within" in item and item["within"] < 0:
        raise UserError(f"{where}: within must be 0 or more (it bounds |value - 1|)")
    if "max" in item and "min" in item and item["min"] > item["max"]:
        raise UserError(f"{where}: min {item['min']:g} is above max {item['max']:g}: no value can meet both")
    for k in SELECTORS:
        if not isinstance(item.get(k, "*"), str):
            raise UserError(f"{where}: {k} must be a string (a pattern)")
    unit = item.get("unit")
    if unit is not None and unit not in BOUND_UNITS:
        raise UserError(f"{where}: unknown unit {unit!r}; known: " + ", ".join(repr(u) for u in BOUND_UNITS))
    if unit is not None and not set(item) & {"max", "min", "within"}:
        raise UserError(f"{where}: unit {unit!r} without a value bound (it is the unit of max, min and within)")
    return Expectation(*(item.get(k, "*") for k in SELECTORS), allowed,
                       *(float(item[k]) if k in item else None for k in ("max", "min", "within")), unit)


def _names(values: list[str], what: str) -> str:
    if what != "case":
        return ", ".join(values)
    families: dict[str, list[str]] = {}
    for v in values:
        families.setdefault(re.sub(r"-\d+$", "", v), []).append(v)
    shown_ = [f"{f[0]} ... {f[-1]}" if len(f) > 1 else f[0] for f in families.values()]
    return ", ".join(shown_[:6]) + (", ..." if len(shown_) > 6 else "")


def unmatched(item: Expectation, questions: tuple[Question, ...]) -> str | None:
    """Why `item` selects no question of the study, with the valid names, or None when it selects
    one: the first selector matching nothing (with a close name where the selector has no pattern
    characters), else the combination."""
    plural = {"criterion": "criteria", "metric": "metrics", "case": "cases"}
    for i, k in enumerate(SELECTORS):
        pattern = item.patterns[i]
        names = list(dict.fromkeys(q.key[i] for q in questions))
        if any(fnmatch.fnmatchcase(n, pattern) for n in names):
            continue
        close = [] if set(pattern) & set("*?[") else difflib.get_close_matches(pattern, names, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        example = "e.g." if k == "case" else "known"
        return (f"{k} {pattern!r} matches no {k} of the study{hint}; {plural[k]} ({example}): "
                f"{_names(names, k)}")
    if any(item.selects(q) for q in questions):
        return None
    under = [q for q in questions if fnmatch.fnmatchcase(q.criterion, item.criterion)]
    metrics = list(dict.fromkeys(q.metric for q in under))
    cases = list(dict.fromkeys(q.case for q in under if fnmatch.fnmatchcase(q.metric, item.metric)))
    found = f"its metrics: {', '.join(metrics)}" if not cases else f"its cases (e.g.): {_names(cases, 'case')}"
    return f"{item.selector} matches no question of the study (criterion {item.criterion!r}: {found})"


def _unit_misfit(item: Expectation, q: Question) -> str | None:
    if not item.bounds_values:
        return None
    if item.within is not None and q.unit == LOAD:
        return (f"within bounds |value - 1| of a ratio, and {q.key[0]} {q.key[1]} [{q.key[2]}] is a load "
                "(in % of Ns): bound it with max / min, or narrow the selector")
    if item.unit is not None and q.unit not in BOUND_UNITS[item.unit][0]:
        fits = [u for u, (units, _) in BOUND_UNITS.items() if q.unit in units]
        return (f"unit {item.unit!r} does not fit {q.key[0]} {q.key[1]} [{q.key[2]}], whose unit is {q.unit!r} "
                f"(give unit = {' or '.join(repr(u) for u in fits) or repr(q.unit)}, or narrow the selector)")
    return None


def check_against(items: list[Expectation], new: StudyFile, file: str = "--expect") -> None:
    """Every expectation selects a question of the study and its unit fits each one (UserError)."""
    for i, item in enumerate(items, 1):
        why = unmatched(item, new.questions)
        if why is None:
            why = next((m for q in new.questions if item.selects(q) for m in [_unit_misfit(item, q)] if m), None)
        if why is not None:
            raise UserError(f"{file}: expectation {i}: {why}")


def violations(item: Expectation, q: Question) -> list[str]:
    """How question `q` breaks expectation `item`, one sentence each (values in the bound's unit)."""
    out = []
    if item.outcome is not None and q.outcome not in item.outcome:
        out.append(f"outcome {q.outcome}, expected {' or '.join(item.outcome)}")
    per, name = item.per_unit(q), item.named(q)
    after = f" {name}" if name else ""
    for engine, a in q.engines.items():
        v = a.value
        for key, ok, what in (("max", lambda x, b: x <= b + MOVE_SLACK * abs(b), "above the maximum"),
                              ("min", lambda x, b: x >= b - MOVE_SLACK * abs(b), "below the minimum")):
            bound = getattr(item, key)
            if bound is not None and (v is None or not ok(v, bound / per)):  # equal up to the unit's rounding: met
                value = "none" if v is None else f"{v * per:.6g}{after}"
                out.append(f"{engine} value {value} {what} {bound:g}{after or unit_note(q.unit)}")
        if item.within is not None and (v is None or abs(v - 1) > item.within + MOVE_SLACK):
            value = "none" if v is None else f"{v:.6g} (|value - 1| = {abs(v - 1):.3g})"
            out.append(f"{engine} value {value} not within {item.within:g} of 1")
    return out


def against_expectations(new: StudyFile, items: list[Expectation], file: str = "--expect") -> GateResult:
    """Each question checked against every expectation that selects it, skipped where none does
    (module docstring)."""
    check_against(items, new, file)
    cases = []
    for q in new.questions:
        chosen = [item for item in items if item.selects(q)]
        reasons = [r for item in chosen for r in violations(item, q)]
        cases.append(CaseResult(*q.key, q.outcome, not reasons, tuple(reasons), q.label, skipped=not chosen))
    return GateResult("expectations", tuple(cases))
