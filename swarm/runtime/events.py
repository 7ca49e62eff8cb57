"""The framework's own event kinds (the run's events.jsonl beside the behaviours' events).

The same :class:`agents.events.EventKind` as the behaviours' kinds (agents/events.py): a key
documented in docs/framework.md ("Events"), a ``str.format`` template, typed fields. The
runtime emits ``KIND.text(...)``; readers ask :func:`kind` (framework and behaviour kinds) or
``KIND.fields(event)``. An event the framework writes for an agent has that agent's id in the
log line's ``agent``; a run-level one (``info_not_logged``) has ``agent`` "".
"""

from __future__ import annotations

from agents.events import KINDS as BEHAVIOUR_KINDS
from agents.events import EventKind
from agents.events import kind as _kind_of

KINDS: dict[str, EventKind] = {}


def _kind(key: str, template: str, doc: str) -> EventKind:
    KINDS[key] = k = EventKind(key, template, doc)
    return k


AGENT_FAILED = _kind("agent_failed", "agent failed: {error}",
                     "the agent's behaviour raised or its process ended; ``error`` is the traceback or exit")
BODY_HALTED = _kind("body_halted", "body halted: {reason}",
                    "the world halted the agent's body (it left its valid region, World.faults); the agent stops")
INFO_NOT_LOGGED = _kind("info_not_logged", "info[{key}] has varying shapes or is not numeric: not logged",
                        "an info key the run log cannot store as an array (``key`` is its repr)")


def kind(event: str) -> EventKind | None:
    """The kind of ``event``: a framework kind, else a behaviour kind, else None."""
    return _kind_of(event, KINDS) or _kind_of(event, BEHAVIOUR_KINDS)
