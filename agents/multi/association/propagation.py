"""Propagation of local associations: rows of the powers of the adjacency matrix, asynchronously.

Source: 000_591438af36df7527.txt, "Distributed Data Association" ("Formal. Distributed
computation of the powers of the adjacency matrix: each robot maintains A^t, i.e. the rows of
the adjacency matrix power associated to its own features, and updates them using data from its
neighbors").

With A_ii = I the sparsity pattern of A^t is "joined by a path of at most t links", and

    A^{t+1} = A A^t   =>   [A^{t+1}]_i = sum_{j in N_i u {i}} A_ij [A^t]_j          (rows of i)

We keep the pattern (the boolean semiring), which is all detection needs. Robot i applies the
update as soon as a neighbour's rows arrive instead of in lockstep rounds:

    row(r) <- {r}  u  U_{q linked to r} row(q)       (row(q): the latest received from q's owner)

Rows only grow and links only appear (a pair, once established, is never dropped), so this is a
monotone map on a finite lattice: whatever the delays, losses, repetitions and the order of the
messages, once every growth has been delivered the rows are the connected components of the
association graph. Without latency and loss robot i merges its neighbours' rows of the previous
tick, so after t ticks row(r) holds the features within t links: one power of A per tick, as in
the slides. A row says nothing about whether it is complete; that is views.py (confirmation).

Update log (:class:`UpdateLog`): every growth of an own row (own feature f now reaches key k)
and every link report the robot relays is appended under a version number (one per tick with
news). The log goes out as broadcast deltas (versions lo < v <= hi). A receiver holds a sender's
log "up to have" when it has received deltas with no gap (a delta with lo <= have raises have to
hi) and says so in its status; a sender that sees a peer's status, composed after version v
would have reached it (node.py: lockstep ticks give the delay), show less than v sends the
missing part to that peer alone (the entries of its features linked to the peer, and the
reports). Entries are idempotent (set union, longest report), so duplicates and out-of-order
deltas are harmless.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field

import numpy as np

from agents.multi.association.labels import ROBOT_SHIFT


class Rows:
    """Own rows (a set of keys per own feature) and the rows received from other robots (their
    feature index -> set of keys), with the links that join them (pair established)."""

    def __init__(self, keys: np.ndarray) -> None:
        self.keys = np.asarray(keys, np.int64)
        self.own: list[set[int]] = [{int(k)} for k in self.keys.tolist()]
        self.peer: dict[int, dict[int, set[int]]] = {}
        self.linked: dict[int, dict[int, list[int]]] = {}   # robot j -> its feature q -> own features
        self.reached: set[int] = set(self.keys.tolist())     # union of the own rows
        self._sorted: list[np.ndarray] = [self.keys[r:r + 1] for r in range(len(self.keys))]
        self._tuple: list[tuple[int, ...] | None] = [None] * len(self.keys)

    def members(self, r: int) -> np.ndarray:
        """Sorted keys of own feature r's row (a row only grows: its size names it)."""
        if len(self._sorted[r]) != len(self.own[r]):
            self._sorted[r] = np.array(sorted(self.own[r]), dtype=np.int64)
            self._tuple[r] = None
        return self._sorted[r]

    def members_tuple(self, r: int) -> tuple[int, ...]:
        """The same as a tuple (hashable)."""
        mem = self.members(r)
        t = self._tuple[r]
        if t is None:
            t = self._tuple[r] = tuple(mem.tolist())
        return t

    def _grow(self, mine: list[int], keys: set[int] | list[int]) -> list[tuple[int, int]]:
        out = []
        for r in mine:
            row = self.own[r]
            for k in keys:
                if k not in row:
                    row.add(k)
                    self.reached.add(k)
                    out.append((r, k))
        return out

    def add_links(self, j: int, mine: np.ndarray, theirs: np.ndarray) -> list[tuple[int, int]]:
        """Pair (i, j) established with links A_ij; returns the new own entries (r, key)."""
        lk = self.linked.setdefault(j, {})
        got = self.peer.get(j, {})
        out = []
        for r, q in zip(np.asarray(mine).tolist(), np.asarray(theirs).tolist()):
            lk.setdefault(q, []).append(r)
            out += self._grow([r], [(j << ROBOT_SHIFT) | q, *sorted(got.get(q, ()))])
        return out

    def receive(self, j: int, feats: np.ndarray, keys: np.ndarray) -> list[tuple[int, int]]:
        """Store robot j's row entries (its feature feats[e] reaches keys[e]); returns the new own
        entries they give through the links to j."""
        rows = self.peer.setdefault(j, {})
        lk = self.linked.get(j, {})
        out = []
        for q, k in zip(np.asarray(feats).tolist(), np.asarray(keys).tolist()):
            row = rows.setdefault(q, set())
            if k in row:
                continue
            row.add(k)
            if q in lk:
                out += self._grow(lk[q], [k])
        return out


@dataclass
class UpdateLog:
    """The versioned log of a robot's row growths and relayed reports (module docstring)."""

    version: int = 0
    sent: int = 0                                   # last version broadcast
    batches: list[tuple[list[tuple[int, int]], list[int]]] = field(default_factory=list)
    pending_rows: list[tuple[int, int]] = field(default_factory=list)
    pending_reports: list[int] = field(default_factory=list)
    report_sizes: dict[int, int] = field(default_factory=dict)     # size of each report logged
    hist_ticks: list[int] = field(default_factory=list)   # ticks of the broadcasts ...
    hist_hi: list[int] = field(default_factory=list)      # ... and the version each reached
    to_ticks: dict[int, list[int]] = field(default_factory=dict)   # per peer: catch-up ticks ...
    to_hi: dict[int, list[int]] = field(default_factory=dict)      # ... and versions

    def append_rows(self, entries: list[tuple[int, int]]) -> None:
        self.pending_rows.extend(entries)

    def append_report(self, key: int, size: int) -> None:
        """Log a report to relay, unless one as long was logged already."""
        if size > self.report_sizes.get(key, -1):
            self.report_sizes[key] = size
            self.pending_reports.append(key)

    def close(self) -> bool:
        """Seal this tick's news as one version; True when there was any."""
        if not self.pending_rows and not self.pending_reports:
            return False
        self.batches.append((self.pending_rows, self.pending_reports))
        self.pending_rows, self.pending_reports = [], []
        self.version += 1
        return True

    def entries(self, lo: int, hi: int, feats: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, list[int]]:
        """(own features, keys, report keys) of versions lo < v <= hi; ``feats`` (bool mask over
        own features) keeps only the row entries of those features."""
        rows = [e for b in self.batches[lo:hi] for e in b[0]]
        reps = sorted({k for b in self.batches[lo:hi] for k in b[1]})
        f = np.array([e[0] for e in rows], dtype=np.int32)
        k = np.array([e[1] for e in rows], dtype=np.int64)
        if feats is not None and len(f):
            keep = feats[f]
            f, k = f[keep], k[keep]
        return f, k, reps

    def broadcast(self, tick: int) -> tuple[int, int]:
        lo, self.sent = self.sent, self.version
        self.hist_ticks.append(tick)
        self.hist_hi.append(self.version)
        return lo, self.version

    def catch_up(self, j: int, tick: int) -> None:
        self.to_ticks.setdefault(j, []).append(tick)
        self.to_hi.setdefault(j, []).append(self.version)

    def expected(self, j: int, tick: int) -> int:
        """Highest version sent to peer j (broadcast or to it) at ticks <= ``tick``."""
        best = 0
        n = bisect.bisect_right(self.hist_ticks, tick)
        if n:
            best = self.hist_hi[n - 1]
        ts = self.to_ticks.get(j)
        if ts:
            n = bisect.bisect_right(ts, tick)
            if n:
                best = max(best, self.to_hi[j][n - 1])
        return best

    def last_catch_up(self, j: int) -> int:
        ts = self.to_ticks.get(j)
        return ts[-1] if ts else -1
