"""The engines' agreement on one question, a finding beside its outcome (summary.json
``questions[].agreement``: the gap between the engines' values and the allowance it is held
against), as the report's cells say it."""

from __future__ import annotations

import pandas as pd

from reports.report.tables import MATCH, Marked, metric_info
from robot.vocabulary import LOAD_UNIT


def _pair(gap: float, allowance: float, unit: str) -> tuple[str, str]:
    """The gap and the allowance in the question's display unit (a load in % of Ns, a ratio in its own
    points), with as many digits as it takes to tell them apart (up to 4)."""
    scale, suffix = (100.0, " % of Ns") if unit == LOAD_UNIT else (1.0, "")
    for digits in (2, 3, 4):
        a, b = f"{scale * gap:.{digits}g}{suffix}", f"{scale * allowance:.{digits}g}{suffix}"
        if a != b or gap == allowance:
            break
    return a, b


def agreement_cell(q_row) -> Marked | str:
    """The engines' agreement of one question: 'agree (0.1 % of Ns apart, allowance 0.4 % of Ns)' or
    '**differ by 1.1 %**, beyond their 0.41 % allowance'; '–' where fewer than two engines measured it."""
    a = q_row.get("agreement")
    if not isinstance(a, dict):
        return "–"
    unit = q_row["unit"]
    if metric_info(q_row["metric"], unit, q_row["criterion"])[2] == MATCH:
        return Marked("agree (the same answer)") if a["agree"] else Marked("**differ**")
    gap, allowance = _pair(a["gap"], a["allowance"], unit)
    if a["agree"]:
        return Marked(f"agree ({gap} apart, allowance {allowance})")
    return Marked(f"**differ by {gap}**, beyond their {allowance} allowance")


def agreement_summary(g: pd.DataFrame) -> Marked | str:
    """How many of the questions `g` that two engines measured have values within their allowance and
    how many beyond it ('agree on 5 of 6, **differ on 1**'); '–' if none."""
    found = [r["agreement"] for _, r in g.iterrows() if isinstance(r.get("agreement"), dict)]
    if not found:
        return "–"
    differ = sum(not a["agree"] for a in found)
    text = f"agree on {len(found) - differ} of {len(found)}"
    return Marked(f"{text}, **differ on {differ}**" if differ else text)


