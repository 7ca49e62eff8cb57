"""Router and link model: who receives a message, when, and whether it is lost.

The router, not the transport, decides who receives (DESIGN.md): a message sent at step k reaches
the one-hop neighbours of graph_k at step k + 1 + latency, unless the link model drops it. A
message addressed to one agent that is not a neighbour at step k is dropped as out of range.
Inboxes are ordered by (sender index, sequence number). Loss draws come from the router's own
seeded generator in a fixed order (senders by index, messages in outbox order, receivers by
index), so a run is the same on every executor.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field

import msgspec
import numpy as np

from comms.graph import CommGraph
from comms.messages import Message


@dataclass(frozen=True)
class LinkModel:
    """Range (m), loss probability per delivery in [0, 1], latency in whole steps."""

    range: float
    loss: float = 0.0
    latency: int = 0

    def __post_init__(self) -> None:
        if not self.range > 0:
            raise ValueError(f"comms.range: expected a number > 0, got {self.range!r}")
        if not 0.0 <= self.loss <= 1.0:
            raise ValueError(f"comms.loss: expected a probability in [0, 1], got {self.loss!r}")
        if self.latency < 0:
            raise ValueError(f"comms.latency: expected an integer >= 0, got {self.latency!r}")


@dataclass
class LinkReport:
    """What happened on the links at one send: (sender, receiver) pairs delivered and dropped."""

    delivered: list[tuple[int, int]] = field(default_factory=list)
    dropped: list[tuple[int, int]] = field(default_factory=list)
    sent: int = 0


class Router:
    """Schedules messages between agents ``ids`` (index i is agent ``ids[i]``)."""

    def __init__(self, ids: list[str], link: LinkModel, rng: np.random.Generator) -> None:
        self.ids = list(ids)
        self.index = {a: i for i, a in enumerate(self.ids)}
        self.link = link
        self.rng = rng
        self._seq = [0] * len(self.ids)
        self._queue: dict[int, dict[int, list[tuple[int, int, Message]]]] = defaultdict(lambda: defaultdict(list))

    def send(self, k: int, graph: CommGraph, outboxes: list[list[Message]]) -> LinkReport:
        """Stamp and schedule every agent's outbox (list index = sender index) sent at step k."""
        report = LinkReport()
        due = k + 1 + self.link.latency
        loss = self.link.loss
        for s, outbox in enumerate(outboxes):
            if not outbox:
                continue
            nbrs = graph.neighbours(s).tolist()
            for msg in outbox:
                if not isinstance(msg, Message):
                    raise TypeError(f"agent {self.ids[s]} sent a {type(msg).__name__}: outbox items must be Messages")
                seq = self._seq[s]
                self._seq[s] += 1
                stamped = msgspec.structs.replace(msg, sender=self.ids[s], seq=seq)
                report.sent += 1
                if msg.to is None:
                    receivers = nbrs
                else:
                    r = self.index.get(msg.to)
                    if r is None:
                        raise ValueError(f"agent {self.ids[s]} addressed a message to unknown agent {msg.to!r}")
                    receivers = [r] if graph.has_edge(s, r) else []
                    if not receivers:
                        report.dropped.append((s, r))
                queue = self._queue[due]
                for r in receivers:
                    if loss > 0.0 and self.rng.random() < loss:
                        report.dropped.append((s, r))
                        continue
                    report.delivered.append((s, r))
                    queue[r].append((s, seq, stamped))
        return report

    def deliver(self, k: int) -> list[list[Message]]:
        """Inboxes due at step k, one list per agent, ordered by (sender index, seq)."""
        slot = self._queue.pop(k, {})
        inboxes: list[list[Message]] = [[] for _ in self.ids]
        for r, items in slot.items():
            items.sort(key=lambda it: (it[0], it[1]))
            inboxes[r] = [m for _, _, m in items]
        return inboxes

    def pending(self) -> int:
        return sum(len(v) for slot in self._queue.values() for v in slot.values())
