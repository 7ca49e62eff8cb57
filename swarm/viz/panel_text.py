"""Text of the viewer: numbers, the selected agent's info and messages (markdown), robot names
with their phase.

Numbers never read ``-0``: a value that rounds to zero prints as ``0`` (:func:`number`).

Phases: a named composite (agents.compose.Composite) logs ``info["phase"]``, the index of its
present phase in its class's ``phases``; its layers' keys are prefixed ``<layer>.``. A list of
layers (a Stack) has one phase and shows none.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np


def number(x: float, fmt: str = ".4g") -> str:
    """``x`` formatted with ``fmt``, without the sign of a zero (``-0``, ``-0.00`` -> ``0``, ``0.00``)."""
    s = format(float(x), fmt)
    if s.startswith("-") and np.isfinite(x) and float(s) == 0.0:
        return s[1:]
    return s


def value_text(v: Any) -> str:
    """A short text of one info value: numbers, small vectors and matrices, array summaries."""
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return number(v)
    if isinstance(v, (np.ndarray, list, tuple)):
        a = np.asarray(v)
        if a.dtype.kind in "biuf":
            if a.size <= 9:
                if a.ndim == 2:
                    return "<br>".join("[" + ", ".join(number(x, ".3g") for x in row) + "]" for row in a)
                return "[" + ", ".join(number(x, ".3g") for x in a.reshape(-1)) + "]"
            finite = a[np.isfinite(a)] if a.dtype.kind == "f" else a
            span = f" {number(np.min(finite), '.3g')}..{number(np.max(finite), '.3g')}" if finite.size else " all NaN"
            return f"array{a.shape}" + span
        return f"{a.dtype} {a.shape}"
    if isinstance(v, (bytes, bytearray)):
        return f"{len(v)} bytes"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {value_text(x)}" for k, x in list(v.items())[:6]) + (", ..." if len(v) > 6 else "") + "}"
    text = str(v)
    return text if len(text) <= 60 else text[:57] + "..."


def phase_of(info: dict[str, Any] | None, phases: Sequence[str] | None) -> str | None:
    """The name of the agent's present phase, from its composite's ``info["phase"]`` index."""
    if not info or not phases or "phase" not in info:
        return None
    try:
        idx = float(np.asarray(info["phase"]).reshape(-1)[0])
    except (TypeError, ValueError, IndexError):
        return None
    if not np.isfinite(idx) or not 0 <= int(idx) < len(phases):
        return None
    return phases[int(idx)]


def agent_label(agent_id: str, info: dict[str, Any] | None, phases: Sequence[str] | None) -> str:
    """A robot's name in the scene, with its phase for a named composite: ``robot_3 · align``."""
    phase = phase_of(info, phases)
    return agent_id if phase is None else f"{agent_id} · {phase}"


def info_markdown(info: dict[str, Any] | None, phases: Sequence[str] | None = None) -> str:
    """A markdown table of an agent's ``Decision.info`` (numbers, small vectors and matrices);
    for a named composite its phase first, by name."""
    if not info:
        return "*no info*"
    rows = ["| quantity | value |", "|---|---|"]
    phase = phase_of(info, phases)
    if phase is not None:
        rows.append(f"| **phase** | **{phase}** ({int(float(np.asarray(info['phase']).reshape(-1)[0])) + 1} of {len(phases)}) |")
    for k in sorted(info):
        if k == "phase" and phase is not None:
            continue
        rows.append(f"| `{k}` | {value_text(info[k])} |")
    return "\n".join(rows)


def messages_markdown(outbox: Sequence[Any] | None, limit: int = 8) -> str:
    """The last messages an agent sent: type, recipient and fields (arrays by shape)."""
    if outbox is None:
        return "*messages are not in the run log*"
    if not outbox:
        return "*no messages this step*"
    lines = []
    for m in list(outbox)[:limit]:
        fields = [f for f in getattr(m, "__struct_fields__", ()) if f not in ("to", "sender", "seq")]
        body = ", ".join(f"{f}={value_text(getattr(m, f))}" for f in fields[:6])
        to = getattr(m, "to", None)
        lines.append(f"- **{type(m).__name__}** → {to or 'neighbours'}: {body}")
    if len(outbox) > limit:
        lines.append(f"- ... {len(outbox) - limit} more")
    return "\n".join(lines)


def phase_tables(scenario: Any) -> list[tuple[str, ...] | None]:
    """Per agent group of ``scenario``: the phase names of its named composite, else None."""
    from agents.compose import Composite, Stack
    from swarm.registry import behaviour

    out: list[tuple[str, ...] | None] = []
    for g in scenario.agents:
        cls = None if isinstance(g.behaviour, list) else behaviour(g.behaviour)
        named = cls is not None and issubclass(cls, Composite) and not issubclass(cls, Stack) and len(cls.phases) > 0
        out.append(tuple(cls.phases) if named else None)
    return out
