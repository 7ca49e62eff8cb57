"""Plain-text tables a user reads in the terminal: a run's metrics and its robots' poses."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def plural(n: int, word: str) -> str:
    """ "1 agent", "2 agents"."""
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def table(rows: list[tuple[str, ...]], right_from: int = 1) -> str:
    """Columns padded to width, a rule under the header; columns from ``right_from`` on right-aligned."""
    w = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(c.rjust(w[i]) if i >= right_from else c.ljust(w[i]) for i, c in enumerate(r)) for r in rows]
    lines.insert(1, "  ".join("-" * x for x in w))
    return "\n".join(lines)


def summary_table(summary: dict[str, dict[str, float]], units: dict[str, str]) -> str:
    """Every metric's final, mean, min and max, with its unit."""
    if not summary:
        return "(no metrics)"
    rows = [("metric", "final", "mean", "min", "max")]
    for name, s in summary.items():
        u = f" [{units.get(name)}]" if units.get(name) else ""
        rows.append((name + u, *(_num(s[k]) for k in ("final", "mean", "min", "max"))))
    return table(rows)


def _num(x: float) -> str:
    """A number as a reader wants it: 4 significant digits, no "-0"."""
    if isinstance(x, float) and math.isnan(x):
        return "nan"
    s = f"{x:.4g}"
    return "0" if s in ("-0", "-0.0") else s


def pose_table(meta: dict[str, Any], states: dict[str, np.ndarray]) -> str:
    """Each robot's pose from its body state: x, y, z (m) and yaw (deg, counter-clockwise from east)."""
    from swarm.world.bodies import make_body

    rows = [("agent", "x [m]", "y [m]", "z [m]", "yaw [deg]")]
    for g in meta["groups"]:
        T = make_body(g["body"], {}).pose(np.asarray(states[g["name"]], float))
        for j in range(g["count"]):
            yaw = math.degrees(math.atan2(T[j, 1, 0], T[j, 0, 0]))
            rows.append((f"{g['name']}_{j}", *(_num(float(v)) for v in (*T[j, :3, 3], yaw))))
    return table(rows)
