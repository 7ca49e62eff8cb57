"""A scenario's goal as conditions on its metrics, and the verdict of a run against it.

A scenario states what success means (``goal:`` at the top level of the file, one condition per
metric; the metric must be among the scenario's ``metrics``)::

    goal:
      heading_spread: "<= 1 deg"            # the final value, in the metric's unit
      assoc_precision: ">= 0.95"
      fov_violations: "max == 0"            # or the run's max / min / mean instead of the final value
      stereo_follow_distance_error: [">= -0.01 m", "<= 0.01 m"]   # several conditions: all must hold

Grammar: ``[final|mean|min|max] (<=|<|>=|>|==) NUMBER [UNIT]``; the unit, if written, must be the
metric's own (``swarm list`` and the summary table print it). A NaN value never meets a condition.
The verdict is one line after the summary table and the ``goal`` block of ``summary.json``.
"""

from __future__ import annotations

import math
import operator
import re
from dataclasses import dataclass
from typing import Any

def _short(v: Any) -> str:
    from swarm.yaml_input import short

    return short(v)


_OPS = {"<=": operator.le, "<": operator.lt, ">=": operator.ge, ">": operator.gt, "==": operator.eq}
_PATTERN = re.compile(r"^\s*(final|mean|min|max)?\s*(<=|>=|==|<|>)\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(\S*)\s*$")


@dataclass(frozen=True)
class Condition:
    """One goal condition: ``stat`` of ``metric`` ``op`` ``value`` (in ``unit``)."""

    metric: str
    stat: str
    op: str
    value: float
    unit: str

    @property
    def text(self) -> str:
        stat = "" if self.stat == "final" else f"{self.stat} "
        unit = f" {self.unit}" if self.unit else ""
        return f"{stat}{self.op} {self.value:g}{unit}"

    def holds(self, x: float) -> bool:
        return math.isfinite(x) and bool(_OPS[self.op](x, self.value))


def parse_condition(metric: str, text: Any, unit: str) -> Condition:
    """A condition from the scenario text; ValueError naming what was expected."""
    m = _PATTERN.match(str(text)) if isinstance(text, (str, int, float)) else None
    if m is None:
        raise ValueError(f"expected a condition like \"<= 1 {unit or 'unit'}\" ([final|mean|min|max] <=|<|>=|>|== number "
                         f"[unit]), got {_short(text)}")
    stat, op, value, written = m.group(1) or "final", m.group(2), float(m.group(3)), m.group(4)
    if written and written != unit:
        raise ValueError(f"the unit of {metric} is {unit or 'none (a plain number)'}, got {_short(written)}")
    return Condition(metric, stat, op, value, unit)


def conditions(goal: dict[str, Any], metrics: list[str], units: dict[str, str]) -> list[Condition]:
    """Every condition of a scenario's ``goal`` block, checked against its ``metrics`` list."""
    out = []
    for name, given in goal.items():
        if name not in metrics:
            raise ValueError(f"{name}: not one of the scenario's metrics ({', '.join(metrics) or 'none'})")
        for text in given if isinstance(given, list) else [given]:
            try:
                out.append(parse_condition(name, text, units.get(name, "")))
            except ValueError as e:
                raise ValueError(f"{name}: {e}") from None
    return out


@dataclass(frozen=True)
class Verdict:
    """Whether each condition held on the run's summary, and the one-line verdict."""

    results: list[tuple[Condition, float, bool]]

    @property
    def met(self) -> bool:
        return all(ok for _, _, ok in self.results)

    def line(self) -> str:
        if not self.results:
            return "goal: none stated (the scenario has no `goal:`)"

        def show(c: Condition, x: float) -> str:
            stat = "" if c.stat == "final" else f"{c.stat} "
            unit = f" {c.unit}" if c.unit else ""
            return f"{stat}{c.metric} {x:.4g}{unit}"

        failed = [(c, x) for c, x, ok in self.results if not ok]
        if not failed:
            return "goal met: " + ", ".join(f"{show(c, x)} {c.op} {c.value:g}{f' {c.unit}' if c.unit else ''}"
                                            for c, x, _ in self.results)
        return "goal NOT met: " + ", ".join(f"{show(c, x)} (needs {c.text})" for c, x in failed)

    def to_json(self) -> dict[str, Any]:
        return {"met": self.met, "conditions": [
            {"metric": c.metric, "condition": c.text, "value": x if math.isfinite(x) else None, "met": ok}
            for c, x, ok in self.results]}


def judge(conds: list[Condition], summary: dict[str, dict[str, float]]) -> Verdict:
    """The verdict of a run summary (metric -> final/mean/min/max) against the conditions."""
    results = []
    for c in conds:
        x = float(summary.get(c.metric, {}).get(c.stat, math.nan))
        results.append((c, x, c.holds(x)))
    return Verdict(results)
