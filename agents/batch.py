"""What a batched step reads and returns: a group's observations stacked, its decisions in columns.

A behaviour may provide ``step_batch(agents, obs, inbox) -> BatchDecision`` (agents/base.py): one
call for all the agents of its group, with

- ``obs`` a :class:`StackedObservation`: per sensor, the readings of every agent of the batch in
  arrays (:class:`CompassColumns`, :class:`CameraColumns`, :class:`BearingColumns`), or a list of
  per-agent readings for a sensor without a stacked form;
- ``inbox`` a :class:`comms.columns.ColumnarInbox` (``inbox.of(MsgType)``);
- the result a :class:`BatchDecision`: actions (n, action_dim), the outbox as
  :class:`comms.columns.MessageColumns`, info as columns, events by row.

Row j of everything is ``agents[j]``. ``BatchDecision.decision(j)`` is agent j's
:class:`~agents.base.Decision`, which must equal what ``agents[j].step`` gives on the same input,
to the bit (the per-agent step is the reference; tests/swarm/runtime/test_batched.py checks it).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from agents.observations import BearingReading, CameraReading, CompassReading
from comms.columns import ColumnarInbox, InboxColumns, MessageColumns


def spans(indptr: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) of each row of compressed rows ``indptr`` (n + 1,)."""
    ends = indptr.tolist()
    return list(zip(ends[:-1], ends[1:]))


@dataclass(frozen=True, eq=False)
class CompassColumns:
    """Compass readings of n agents: ``heading`` (n,) rad (CompassReading, stacked)."""

    heading: np.ndarray

    def __len__(self) -> int:
        return len(self.heading)

    def reading(self, j: int) -> CompassReading:
        return CompassReading(heading=float(self.heading[j]))


@dataclass(frozen=True, eq=False)
class CameraColumns:
    """Pinhole readings of n agents in compressed rows: agent j's features are rows
    ``indptr[j]:indptr[j + 1]`` of ``uv`` (M, 2) and ``desc`` (M, D), in its raster order;
    ``K`` and ``size`` are the camera's, ``stamp`` the frame's time (CameraReading, stacked; no
    images)."""

    uv: np.ndarray
    desc: np.ndarray
    indptr: np.ndarray
    K: np.ndarray
    size: tuple[int, int]
    stamp: float = 0.0

    def __len__(self) -> int:
        return len(self.indptr) - 1

    def reading(self, j: int) -> CameraReading:
        a, b = int(self.indptr[j]), int(self.indptr[j + 1])
        return CameraReading(uv=self.uv[a:b], desc=self.desc[a:b], K=self.K, size=self.size, image=None, stamp=self.stamp)


@dataclass(frozen=True, eq=False)
class BearingColumns:
    """Bearing readings of n agents in compressed rows: agent j's bearings (rad, sorted) and
    descriptors are rows ``indptr[j]:indptr[j + 1]`` of ``bearings`` (M,) and ``desc`` (M, D),
    ``stamp`` the frame's time (BearingReading, stacked; no images)."""

    bearings: np.ndarray
    desc: np.ndarray
    indptr: np.ndarray
    stamp: float = 0.0

    def __len__(self) -> int:
        return len(self.indptr) - 1

    def reading(self, j: int) -> BearingReading:
        a, b = int(self.indptr[j]), int(self.indptr[j + 1])
        return BearingReading(bearings=self.bearings[a:b], desc=self.desc[a:b], image=None, stamp=self.stamp)


@dataclass(frozen=True, eq=False)
class StackedObservation:
    """What the n agents of a batch perceive at step k: ``readings`` by sensor name, each a
    stacked record (above) or a list of the n per-agent readings."""

    k: int
    t: float
    n: int
    readings: dict[str, Any]

    def __getitem__(self, name: str) -> Any:
        try:
            return self.readings[name]
        except KeyError:
            raise KeyError(f"these agents have no sensor {name!r}; they have {sorted(self.readings)}") from None


@dataclass(eq=False)
class BatchDecision:
    """The decisions of the n agents of a batch, row j for ``agents[j]``.

    ``action`` (n, action_dim); ``outbox`` message columns whose ``senders`` are rows (a row's
    messages are, in its outbox order, its rows of each block in block order); ``info`` one
    column per key, (n,) numbers or (n, ...) arrays (agent j's ``info[key]`` is column[j], a
    Python number for a (n,) column); ``events`` (row, text) pairs.
    """

    action: np.ndarray
    outbox: list[MessageColumns] = field(default_factory=list)
    info: dict[str, np.ndarray] = field(default_factory=dict)
    events: list[tuple[int, str]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._info_lists: dict[str, list] | None = None
        self._rows: list[list[tuple[int, int]]] | None = None

    def info_of(self, j: int) -> dict[str, Any]:
        if self._info_lists is None:
            self._info_lists = {k: (v.tolist() if np.ndim(v) == 1 else list(v)) for k, v in self.info.items()}
        return {k: v[j] for k, v in self._info_lists.items()}

    def outbox_of(self, j: int, ids: Sequence[str]) -> list:
        """Row j's outbox as message objects (unstamped), in its outbox order."""
        if self._rows is None:
            rows: list[list[tuple[int, int]]] = [[] for _ in range(len(self.action))]
            for b, block in enumerate(self.outbox):
                for r, s in enumerate(block.senders.tolist()):
                    rows[s].append((b, r))
            self._rows = rows
        return [self.outbox[b].unstamped(r, ids) for b, r in self._rows[j]]

    def decision(self, j: int, ids: Sequence[str] = ()):
        """Agent j's Decision (what its per-agent step gives)."""
        from agents.base import Decision

        return Decision(action=self.action[j], outbox=self.outbox_of(j, ids),
                        info=self.info_of(j), events=[e for r, e in self.events if r == j])


__all__ = ["BatchDecision", "BearingColumns", "CameraColumns", "ColumnarInbox", "CompassColumns", "InboxColumns",
           "MessageColumns", "StackedObservation", "spans"]
