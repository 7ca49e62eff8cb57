"""The state one robot's association protocol keeps (node.py), grouped by what it is about.

- :class:`OwnFeatures`: the robot's own features and what it knows of their components (rows
  of A^t, link reports, the views built from them);
- :class:`Neighbour`: what it knows of one neighbour (exchange, pair, the neighbour's latest
  status and how much of its log it holds);
- :class:`Sending`: what it has sent (its versioned log, the ticks of its last features and status);
- :class:`Termination`: confirmations, final features, settled, done;
- :class:`Progress`: counters for the behaviour's info and the benchmarks.

Records only: the protocol that changes them is node.AssociationNode.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from agents.multi.association.labels import make_keys
from agents.multi.association.matching import PairLinks
from agents.multi.association.messages import AssocStatus
from agents.multi.association.propagation import Rows, UpdateLog
from agents.multi.association.views import Confirmations, ReportStore, ViewTable


@dataclass
class OwnFeatures:
    """Robot i's own features: descriptors S_i and keys (labels.py), rows of A^t (propagation.py),
    link reports (own and relayed) and the views built from them (views.py). ``changed``: rows,
    links or reports of own rows changed since the views were last built."""

    desc: np.ndarray | None
    keys: np.ndarray
    rows: Rows
    reports: ReportStore
    table: ViewTable
    changed: bool = True

    @classmethod
    def empty(cls, resolution: str) -> OwnFeatures:
        keys = np.zeros(0, np.int64)
        return cls(None, keys, Rows(keys), ReportStore(), ViewTable(keys, resolution))

    def set(self, robot: int, desc: np.ndarray, resolution: str) -> None:
        """New descriptors: new keys, rows and views (the reports held are kept)."""
        self.desc = desc
        self.keys = make_keys(robot, len(desc))
        self.rows = Rows(self.keys)
        self.table = ViewTable(self.keys, resolution)
        self.changed = True


@dataclass
class Neighbour:
    """What robot i knows of robot j."""

    heard: int = -1                  # own tick at which j was last heard
    delay: int = 1                   # ticks a message takes from j (1 + latency)
    agent: str = ""                  # j's agent id (to address messages)
    status: AssocStatus | None = None
    view_status: AssocStatus | None = None   # latest status listing views ...
    fresh: bool = False                      # ... not yet merged into the confirmations
    desc: np.ndarray | None = None   # S_j once received
    links: PairLinks | None = None   # A_ij once the pair is established
    log_have: int = 0                # j's log held without a gap up to this version

    def live(self, tick: int, timeout: int) -> bool:
        """Heard within the last ``timeout`` ticks."""
        return self.heard >= 0 and tick - self.heard <= timeout

    def arrived_by(self) -> int:
        """Messages this robot sent at ticks <= this had reached j (or were lost) when j composed
        its latest status (the robots step in lockstep and links are symmetric)."""
        return -1 if self.status is None else self.status.tick - self.delay

    def log_have_of(self, robot: int) -> int:
        """How much of ``robot``'s log j's latest status says it holds."""
        s = self.status
        if s is None:
            return 0
        try:
            return s.log_have[s.log_from.index(robot)]
        except ValueError:
            return 0


@dataclass
class Sending:
    """What robot i has sent: its versioned log of row growths and relayed reports (with the
    broadcasts and catch-ups of it, propagation.py) and the ticks of its last broadcast of S_i
    and its last status (-1: never)."""

    log: UpdateLog = field(default_factory=UpdateLog)
    features_sent: int = -1
    status_sent: int = -1


@dataclass
class Termination:
    """conf(V) of the complete views (views.py), ``final[f]`` per own feature, ``settled`` (heard
    back from the network and finished the exchange with every neighbour heard; monotone) and
    ``done`` (settled and every feature final)."""

    conf: Confirmations = field(default_factory=Confirmations)
    final: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    settled: bool = False
    done: bool = False


@dataclass
class Progress:
    """Counters for the behaviour's info and the benchmarks."""

    rounds: int = 0          # ticks at which own rows grew (propagation rounds)
    done_tick: int = -1      # tick at which the robot last became done
    withdrawn: int = 0       # times done was withdrawn
    messages: int = 0        # messages sent
