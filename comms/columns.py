"""Messages in columns: many messages of one type with scalar fields, held as arrays.

A batched behaviour (``step_batch``, agents/base.py) sends the messages of all the agents of its
group as :class:`MessageColumns` (one row per message: sender, receiver or broadcast, one array per
field) and reads its group's inboxes as a :class:`ColumnarInbox` (``inbox.of(HeadingMsg)``: the
receiver, sender, seq and fields of every such message, in inbox order). The router
(comms/router.py) routes columns without making an object per message; a broadcast is delivered by
reference (one row, read by every receiver), and a message is made an object only when a
per-agent step (or an observer) reads one inbox.

Example::

    out = MessageColumns(HeadingMsg, senders=np.arange(n), fields={"heading": theta})  # n broadcasts
    msgs = inbox.of(HeadingMsg)       # msgs.receiver (d,), msgs.sender (d,), msgs["heading"] (d,)

A message built from row r is ``cls(**fields[r], to=..., sender=<id>, seq=<seq>)``: equal to the
one a per-agent step would have sent and the router stamped.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any, Sequence

import msgspec
import numpy as np

from comms.messages import Message

_STAMPS = ("to", "sender", "seq")
_DTYPES = {float: np.float64, int: np.int64, bool: np.bool_}


@lru_cache(maxsize=None)
def column_dtypes(cls: type[Message]) -> dict[str, np.dtype]:
    """The columns of message type ``cls``: every field but to/sender/seq, each a float, int or
    bool (a TypeError names a field of another type: such a message cannot travel in columns)."""
    if not (isinstance(cls, type) and issubclass(cls, Message)):
        raise TypeError(f"message columns need a Message subclass, got {cls!r}")
    out = {}
    for f in msgspec.structs.fields(cls):
        if f.name in _STAMPS:
            continue
        dtype = _DTYPES.get(f.type)
        if dtype is None:
            raise TypeError(f"{cls.__name__}.{f.name} is a {f.type}: message columns hold float, int or bool fields only")
        out[f.name] = np.dtype(dtype)
    return out


class MessageColumns:
    """Messages of one type ``cls``, one row each, in outbox order.

    ``senders`` (m,) int: the sending agent of each row (its row in the batch, in a
    :class:`~agents.batch.BatchDecision`; its agent index once the executor hands the columns to
    the router). ``to``: None (every row a broadcast to the one-hop neighbours) or (m,) int agent
    indices, -1 for a broadcast. ``fields``: one (m,) array per field of ``cls`` (to, sender and
    seq excepted; see :func:`column_dtypes`). Rows of one sender go out in row order.
    """

    __slots__ = ("cls", "senders", "to", "fields", "_lists")

    def __init__(self, cls: type[Message], senders: Any, fields: dict[str, Any], to: Any = None) -> None:
        dtypes = column_dtypes(cls)
        self.cls = cls
        self.senders = np.asarray(senders, dtype=np.int64).reshape(-1)
        m = len(self.senders)
        if set(fields) != set(dtypes):
            raise ValueError(f"{cls.__name__} columns: expected fields {sorted(dtypes)}, got {sorted(fields)}")
        self.fields = {}
        for name, dtype in dtypes.items():
            col = np.asarray(fields[name]).astype(dtype, copy=False).reshape(-1)
            if len(col) != m:
                raise ValueError(f"{cls.__name__} columns: field {name!r} has {len(col)} rows, senders {m}")
            self.fields[name] = col
        self.to = None if to is None else np.asarray(to, dtype=np.int64).reshape(-1)
        if self.to is not None and len(self.to) != m:
            raise ValueError(f"{cls.__name__} columns: 'to' has {len(self.to)} rows, senders {m}")
        self._lists: dict[str, list] | None = None

    def __len__(self) -> int:
        return len(self.senders)

    def take(self, rows: np.ndarray, senders: np.ndarray | None = None) -> "MessageColumns":
        """These columns' ``rows`` (an index or mask array), with ``senders`` replaced if given."""
        out = MessageColumns.__new__(MessageColumns)
        out.cls = self.cls
        out.senders = self.senders[rows] if senders is None else np.asarray(senders, np.int64)
        out.fields = {k: v[rows] for k, v in self.fields.items()}
        out.to = None if self.to is None else self.to[rows]
        out._lists = None
        return out

    def receivers(self) -> np.ndarray:
        """(m,) the receiver of each row, -1 for a broadcast."""
        return np.full(len(self), -1, np.int64) if self.to is None else self.to

    def message(self, row: int, sender: str, seq: int, ids: Sequence[str]) -> Message:
        """Row ``row`` as a stamped message object."""
        if self._lists is None:
            self._lists = {k: v.tolist() for k, v in self.fields.items()}
        to = None if self.to is None or self.to[row] < 0 else ids[int(self.to[row])]
        return self.cls(**{k: v[row] for k, v in self._lists.items()}, to=to, sender=sender, seq=seq)

    def unstamped(self, row: int, ids: Sequence[str]) -> Message:
        """Row ``row`` as the behaviour would have put it in its outbox (sender and seq unset)."""
        return self.message(row, "", 0, ids)


class InboxColumns:
    """The messages of one type in the inboxes of a batch, in inbox order: by receiver, then
    (sender, seq). ``receiver`` (d,) the receiving agent's row in the batch; ``sender`` (d,) and
    ``seq`` (d,) the sending agent's index and sequence number; ``msgs[name]`` a field (d,)."""

    __slots__ = ("receiver", "sender", "seq", "fields")

    def __init__(self, receiver: np.ndarray, sender: np.ndarray, seq: np.ndarray, fields: dict[str, np.ndarray]) -> None:
        self.receiver, self.sender, self.seq, self.fields = receiver, sender, seq, fields

    def __len__(self) -> int:
        return len(self.receiver)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.fields[name]


class Delivery:
    """Messages due at one step, in columns (what the router's columnar path queues).

    Entries (one per message sent): ``e_sender``, ``e_seq``, ``e_block`` (index in ``blocks``, or
    -1 for a message object, ``objects[e_row]``) and ``e_row`` (its row in that block). Deliveries:
    ``recv`` and ``entry`` (D,), sorted by (receiver, sender, seq); ``indptr`` (n + 1,) gives each
    receiver's span. A broadcast is one entry, referenced by each of its deliveries.
    """

    def __init__(self, ids: Sequence[str], e_sender: np.ndarray, e_seq: np.ndarray, e_block: np.ndarray,
                 e_row: np.ndarray, blocks: list[MessageColumns], objects: list[Message], recv: np.ndarray,
                 entry: np.ndarray, indptr: np.ndarray | None = None) -> None:
        self.ids = ids
        self.e_sender, self.e_seq, self.e_block, self.e_row = e_sender, e_seq, e_block, e_row
        self.blocks, self.objects = blocks, objects
        self.recv, self.entry = recv, entry
        if indptr is None:
            indptr = np.zeros(len(ids) + 1, np.int64)
            np.cumsum(np.bincount(recv, minlength=len(ids)), out=indptr[1:])
        self.indptr = indptr
        self._made: dict[int, Message] = {}

    @staticmethod
    def from_lists(ids: Sequence[str], index: dict[str, int], inboxes: Sequence[Sequence[Message]]) -> "Delivery":
        """The delivery of per-agent inboxes of message objects (each already in inbox order)."""
        objects = [m for box in inboxes for m in box]
        counts = np.fromiter((len(b) for b in inboxes), np.int64, len(inboxes))
        e = np.arange(len(objects), dtype=np.int64)
        sender = np.fromiter((index.get(m.sender, -1) for m in objects), np.int64, len(objects))
        seq = np.fromiter((m.seq for m in objects), np.int64, len(objects))
        recv = np.repeat(np.arange(len(inboxes), dtype=np.int64), counts)
        indptr = np.zeros(len(inboxes) + 1, np.int64)
        np.cumsum(counts, out=indptr[1:])
        return Delivery(ids, sender, seq, np.full(len(objects), -1, np.int64), e, [], objects, recv, e, indptr)

    @staticmethod
    def merge(ids: Sequence[str], parts: list["Delivery"]) -> "Delivery":
        """One delivery of several (sends into the same step), in inbox order."""
        if len(parts) == 1:
            return parts[0]
        blocks, objects, cols = [], [], {k: [] for k in ("s", "q", "b", "r", "recv", "entry")}
        ne = 0
        for p in parts:
            cols["s"].append(p.e_sender)
            cols["q"].append(p.e_seq)
            cols["b"].append(np.where(p.e_block >= 0, p.e_block + len(blocks), -1))
            cols["r"].append(np.where(p.e_block >= 0, p.e_row, p.e_row + len(objects)))
            cols["recv"].append(p.recv)
            cols["entry"].append(p.entry + ne)
            blocks += p.blocks
            objects += p.objects
            ne += len(p.e_sender)
        s, q, b, r, recv, entry = (np.concatenate(cols[k]) for k in ("s", "q", "b", "r", "recv", "entry"))
        order = np.lexsort((q[entry], s[entry], recv))
        return Delivery(ids, s, q, b, r, blocks, objects, recv[order], entry[order])

    def message(self, e: int) -> Message:
        """Entry e as a stamped message object (made once: every receiver gets the same one)."""
        m = self._made.get(e)
        if m is None:
            b = int(self.e_block[e])
            if b < 0:
                m = self.objects[int(self.e_row[e])]
            else:
                m = self.blocks[b].message(int(self.e_row[e]), self.ids[int(self.e_sender[e])], int(self.e_seq[e]), self.ids)
            self._made[e] = m
        return m

    def inbox(self, i: int) -> list[Message]:
        """Agent i's inbox as message objects, ordered by (sender, seq)."""
        return [self.message(e) for e in self.entry[self.indptr[i]:self.indptr[i + 1]].tolist()]

    def of(self, cls: type[Message], lo: int, hi: int) -> InboxColumns:
        """The messages of type ``cls`` (or a subclass) to receivers lo..hi-1, as columns."""
        dtypes = column_dtypes(cls)
        a, b = int(self.indptr[lo]), int(self.indptr[hi])
        ent, rec = self.entry[a:b], self.recv[a:b]
        if lo:
            rec = rec - lo
        if not self.objects and len(self.blocks) == 1 and len(ent):  # the usual case: one block, no objects
            src = self.blocks[0]
            if not issubclass(src.cls, cls):
                ent, rec = ent[:0], rec[:0]
            rows = self.e_row[ent]
            return InboxColumns(rec, self.e_sender[ent], self.e_seq[ent], {k: src.fields[k][rows] for k in dtypes})
        blk = self.e_block[ent]
        matching = [bi for bi, blkc in enumerate(self.blocks) if issubclass(blkc.cls, cls)]
        if len(matching) == 1 and len(blk) and (blk == matching[0]).all():  # one block of this type
            src = self.blocks[matching[0]]
            rows = self.e_row[ent]
            return InboxColumns(rec, self.e_sender[ent], self.e_seq[ent], {k: src.fields[k][rows] for k in dtypes})
        keep = np.zeros(len(ent), bool)
        vals = {k: np.zeros(len(ent), dt) for k, dt in dtypes.items()}
        for bi in matching:
            m = blk == bi
            keep |= m
            rows = self.e_row[ent[m]]
            for k in dtypes:
                vals[k][m] = self.blocks[bi].fields[k][rows]
        for j in np.flatnonzero(blk < 0).tolist():
            obj = self.objects[int(self.e_row[ent[j]])]
            if isinstance(obj, cls):
                keep[j] = True
                for k in dtypes:
                    vals[k][j] = getattr(obj, k)
        ent = ent[keep]
        return InboxColumns(rec[keep], self.e_sender[ent], self.e_seq[ent], {k: v[keep] for k, v in vals.items()})


class ColumnarInbox:
    """The inboxes of a batch of agents (agent indices lo..hi-1), for a batched step.

    ``of(cls)`` gives the messages of one type as :class:`InboxColumns`; ``inbox[j]`` is agent
    j's inbox (row j of the batch) as message objects, what its per-agent step would get.
    """

    def __init__(self, delivery: Delivery, lo: int, hi: int) -> None:
        self.delivery, self.lo, self.hi = delivery, lo, hi

    def __len__(self) -> int:
        return self.hi - self.lo

    def of(self, cls: type[Message]) -> InboxColumns:
        return self.delivery.of(cls, self.lo, self.hi)

    def __getitem__(self, j: int) -> list[Message]:
        if not 0 <= j < len(self):
            raise IndexError(j)
        return self.delivery.inbox(self.lo + j)


class ColumnarInboxes(Sequence):
    """Every agent's inbox at one step (``inboxes[i]``, built on first access and kept), from a
    :class:`Delivery`; ``batch(lo, hi)`` gives a batch's :class:`ColumnarInbox` without objects."""

    def __init__(self, delivery: Delivery) -> None:
        self.delivery = delivery
        self._boxes: list[list[Message] | None] = [None] * len(delivery.ids)

    def __len__(self) -> int:
        return len(self._boxes)

    def __getitem__(self, i):  # type: ignore[override]
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        box = self._boxes[i]
        if box is None:
            box = self._boxes[i] = self.delivery.inbox(range(len(self))[i])
        return box

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Sequence) and len(other) == len(self) and all(a == b for a, b in zip(self, other))

    def batch(self, lo: int, hi: int) -> ColumnarInbox:
        return ColumnarInbox(self.delivery, lo, hi)


def columnar_inbox(inboxes: Sequence[Sequence[Message]], lo: int, hi: int, ids: Sequence[str],
                   index: dict[str, int]) -> ColumnarInbox:
    """The columnar inbox of agents lo..hi-1 from ``inboxes``: the router's columns when it gave
    them, else made from the message objects."""
    if isinstance(inboxes, ColumnarInboxes):
        return inboxes.batch(lo, hi)
    return ColumnarInbox(Delivery.from_lists(list(ids), index, inboxes[lo:hi]), 0, hi - lo)
