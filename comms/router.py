"""Router and link model: who receives a message, when, and whether it is lost.

The router, not the transport, decides who receives (DESIGN.md): a message sent at step k reaches
the one-hop neighbours of graph_k at step k + 1 + latency, unless the link model drops it. A
message addressed to one agent that is not a neighbour at step k is dropped as out of range.
Inboxes are ordered by (sender index, sequence number). Loss draws come from the router's own
seeded generator in a fixed order (senders by index, messages in outbox order, receivers by
index), so a run is the same on every executor.

Two paths, one result. Message objects (every per-agent step) go one by one, as they always did.
When a batched step sent columns (comms.columns.MessageColumns), the whole send is vectorised:
every message is an entry in that same order (a sender's message objects first, then its column
rows, block by block), receivers come from the graph's rows, and the loss draws are one
``rng.random(n)`` call, which gives the same doubles as n calls of ``rng.random()``, in the same
order; a broadcast is queued once and delivered by reference. Its inboxes
(comms.columns.ColumnarInboxes) make message objects only when an inbox is read, equal to those of
the per-message path; its LinkReport holds (E, 2) arrays where the per-message path holds lists of
pairs, with the same pairs in the same order.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field
from typing import Any, Sequence

import msgspec
import numpy as np

from comms.columns import ColumnarInboxes, Delivery, MessageColumns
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
    """What happened on the links at one send: (sender, receiver) pairs delivered and dropped, in
    send order (a list of pairs, or an (E, 2) int array after a columnar send)."""

    delivered: Any = field(default_factory=list)
    dropped: Any = field(default_factory=list)
    sent: int = 0


class Router:
    """Schedules messages between agents ``ids`` (index i is agent ``ids[i]``)."""

    def __init__(self, ids: list[str], link: LinkModel, rng: np.random.Generator) -> None:
        self.ids = list(ids)
        self.index = {a: i for i, a in enumerate(self.ids)}
        self.link = link
        self.rng = rng
        self._seq = np.zeros(len(self.ids), np.int64)
        self._queue: dict[int, dict[int, list[tuple[int, int, Message]]]] = defaultdict(lambda: defaultdict(list))
        self._columnar: dict[int, list[Delivery]] = defaultdict(list)

    def send(self, k: int, graph: CommGraph, outboxes: Sequence[Sequence[Message]],
             columns: Sequence[MessageColumns] = ()) -> LinkReport:
        """Stamp and schedule every agent's outbox (list index = sender index) sent at step k, and
        the ``columns`` of batched steps (their ``senders`` are agent indices)."""
        if len(columns):
            return self._send_columns(k, graph, outboxes, list(columns))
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
                seq = int(self._seq[s])
                self._seq[s] = seq + 1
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

    def _entries(self, outboxes: Sequence[Sequence[Message]], columns: list[MessageColumns]):
        """Every message as an entry, in send order: (sender, receiver or -1, block or -1, row)
        arrays, sorted by sender, a sender's objects before its column rows; and the objects."""
        s_obj, to_obj, objects = [], [], []
        for s, outbox in enumerate(outboxes):
            for msg in outbox:
                if not isinstance(msg, Message):
                    raise TypeError(f"agent {self.ids[s]} sent a {type(msg).__name__}: outbox items must be Messages")
                if msg.to is None:
                    r = -1
                else:
                    r = self.index.get(msg.to)
                    if r is None:
                        raise ValueError(f"agent {self.ids[s]} addressed a message to unknown agent {msg.to!r}")
                s_obj.append(s)
                to_obj.append(r)
                objects.append(msg)
        senders = [np.asarray(s_obj, np.int64)] + [c.senders for c in columns]
        to = [np.asarray(to_obj, np.int64)] + [c.receivers() for c in columns]
        block = [np.full(len(objects), -1, np.int64)] + [np.full(len(c), b, np.int64) for b, c in enumerate(columns)]
        row = [np.arange(len(objects), dtype=np.int64)] + [np.arange(len(c), dtype=np.int64) for c in columns]
        senders, to, block, row = (np.concatenate(x) for x in (senders, to, block, row))
        if len(senders) and (senders.min() < 0 or senders.max() >= len(self.ids)):
            raise ValueError(f"message columns: senders must be agent indices in [0, {len(self.ids)})")
        if len(to) and to.max() >= len(self.ids):
            raise ValueError(f"message columns: receivers must be agent indices in [0, {len(self.ids)}) or -1")
        # send order: by sender; within one, objects (block -1) first, then blocks in order, rows in order
        order = np.lexsort((row, block, senders))
        return senders[order], to[order], block[order], row[order], objects

    def _send_columns(self, k: int, graph: CommGraph, outboxes: Sequence[Sequence[Message]],
                      columns: list[MessageColumns]) -> LinkReport:
        """The vectorised send (module docstring): the same receivers, draws, stamps and report."""
        n = len(self.ids)
        fast = len(columns) == 1 and columns[0].to is None and not any(outboxes)
        if fast:  # the usual batched send: one block of broadcasts
            s = columns[0].senders
            m = len(s)
            fast = m < 2 or bool((s[1:] > s[:-1]).all())  # at most one message per sender, in order
            if fast and m and (s[0] < 0 or s[-1] >= n):
                raise ValueError(f"message columns: senders must be agent indices in [0, {n})")
        if fast:
            to, block, row, objects = np.full(m, -1, np.int64), np.zeros(m, np.int64), np.arange(m), []
            seq = self._seq[s]
            self._seq[s] += 1
        else:
            s, to, block, row, objects = self._entries(outboxes, columns)
            m = len(s)
            # sequence numbers: each sender's counter, in its send order
            first = np.r_[True, s[1:] != s[:-1]] if m else np.zeros(0, bool)
            start = np.maximum.accumulate(np.where(first, np.arange(m), 0)) if m else np.zeros(0, np.int64)
            seq = self._seq[s] + (np.arange(m) - start)
            self._seq += np.bincount(s, minlength=n)
        due = k + 1 + self.link.latency
        if fast and self.link.loss == 0.0 and m == n:  # every agent broadcast once: the graph's rows
            report = LinkReport(delivered=np.stack([graph.rows, graph.indices], -1), dropped=np.zeros((0, 2), np.int64),
                                sent=m)
            self._columnar[due].append(Delivery(self.ids, s, seq, block, row, columns, [], graph.rows, graph.indices,
                                                graph.indptr))
            return report
        if fast and self.link.loss == 0.0:
            # every neighbour of a sender receives: the graph's rows are the candidates, read by
            # sender (the report, in send order) and by receiver (the inboxes, in inbox order)
            entry_of = np.full(n, -1, np.int64)
            entry_of[s] = np.arange(m)
            e = entry_of[graph.indices]
            by_recv = e >= 0
            sent_rows = entry_of[graph.rows] >= 0
            report = LinkReport(delivered=np.stack([graph.rows[sent_rows], graph.indices[sent_rows]], -1),
                                dropped=np.zeros((0, 2), np.int64), sent=m)
            self._columnar[due].append(Delivery(self.ids, s, seq, block, row, columns, [], graph.rows[by_recv], e[by_recv]))
            return report
        # candidates (entry, receiver): a broadcast's neighbours by index, a unicast's receiver
        bcast = to < 0
        starts = graph.indptr[s]
        cnt = np.where(bcast, graph.indptr[s + 1] - starts, 1)
        cand = np.repeat(np.arange(m), cnt)
        off = np.arange(len(cand)) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        recv = to[cand]
        cb = bcast[cand]
        recv[cb] = graph.indices[starts[cand[cb]] + off[cb]]
        in_range = np.ones(len(cand), bool)
        uni = np.flatnonzero(~cb)
        if len(uni):
            in_range[uni] = graph.has_edges(s[cand[uni]], recv[uni])
        lost = np.zeros(len(cand), bool)
        if self.link.loss > 0.0:
            lost[in_range] = self.rng.random(int(in_range.sum())) < self.link.loss
        ok = in_range & ~lost
        pairs = np.stack([s[cand], recv], -1)
        report = LinkReport(delivered=pairs[ok], dropped=pairs[~ok], sent=m)
        obj = np.flatnonzero(block < 0)
        stamped = [msgspec.structs.replace(objects[r], sender=self.ids[a], seq=q)
                   for a, q, r in zip(s[obj].tolist(), seq[obj].tolist(), row[obj].tolist())]
        if len(obj):
            row = row.copy()
            row[obj] = np.arange(len(obj))  # the stamped objects, in send order
        # inbox order: by receiver, then (sender, seq), which is the candidates' order
        key = np.sort(recv[ok] * max(m, 1) + cand[ok])
        d_recv, d_entry = np.divmod(key, max(m, 1))
        self._columnar[due].append(Delivery(self.ids, s, seq, block, row, columns, stamped, d_recv, d_entry))
        return report

    def deliver(self, k: int) -> list[list[Message]] | ColumnarInboxes:
        """Inboxes due at step k, one per agent, ordered by (sender index, seq): lists of
        messages, or (after a columnar send) ColumnarInboxes, which read the same."""
        slot = self._queue.pop(k, {})
        parts = self._columnar.pop(k, [])
        inboxes: list[list[Message]] = [[] for _ in self.ids]
        for r, items in slot.items():
            items.sort(key=lambda it: (it[0], it[1]))
            inboxes[r] = [m for _, _, m in items]
        if not parts:
            return inboxes
        if slot:
            parts = [Delivery.from_lists(self.ids, self.index, inboxes)] + parts
        return ColumnarInboxes(Delivery.merge(self.ids, parts))

    def pending(self) -> int:
        return (sum(len(v) for slot in self._queue.values() for v in slot.values())
                + sum(len(p.recv) for parts in self._columnar.values() for p in parts))
