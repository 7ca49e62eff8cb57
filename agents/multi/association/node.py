"""The protocol one robot runs: exchange -> local association -> propagation -> detection ->
resolution -> global labels, over one-hop messages only, correct under latency, loss and
switching links. Pure state machine, no I/O.

Source: 000_591438af36df7527.txt, "Distributed Data Association" (the slides give the stages;
the message protocol that keeps them correct over the network is ours, described here).

Every tick the robot reads its inbox, updates its state and answers; nothing depends on a tick
count, the stages run concurrently (different components may be at different stages), and the
robot keeps running them as long as it lives, so a neighbour met later is associated then.
Resending needs no timer: the robots step in lockstep, so a message's ``tick`` gives the one-way
delay d, and a status composed at tick s says what arrived of everything sent up to s - d.

Exchange      robot i broadcasts S_i (its descriptors) at its first step, and again whenever a
              live neighbour's status, composed after that broadcast would have reached it,
              still lacks them (lost, or the neighbour was out of range).
Association   the pair (i, j) is *established* at i when i holds S_j and j's status says it holds
              S_i; i then computes A_ij = F(S_i, S_j) (matching.py, canonical order: both ends
              compute the same links bit for bit). Exact condition: the association graph is
              the set of pairs whose descriptors crossed in both directions, each end
              establishing the pair when a status of the other reaches it; with latency L that
              takes a contact of about 2 L + 3 ticks without loss (a status, the descriptors, a
              status back); parts that got across in a shorter contact are kept for the next one.
              Pairs are never dropped.
Propagation   rows of A^t, updated as rows arrive (propagation.py); growths and relayed reports
              go out through a versioned log, acknowledged in the statuses and resent to the
              peer that misses a part.
Detection     each row is checked for two features of one robot (detection.py).
Resolution    robots of inconsistent components relay the members' link reports; every robot
              resolves each complete view alike (views.py).
Labels        a feature's label is final when every member of its component holds the same view
              (confirmation, views.py): final labels agree across robots at every step. The robot
              is done when it has *settled* (heard back from the network and completed the
              exchange with every neighbour it heard, once, at start) and every feature is final.
              News (a pair met later with links, a longer row, a new report) changes the views:
              done is withdrawn until the new views are confirmed.
Quiet         a done robot with no exchange under way, whose live peers all say done and hold its
              whole log, sends only a beacon status every ``hello_every`` ticks (so that robots
              meeting later find each other); it answers any request.

``neighbour_timeout`` only decides whom a robot waits for (liveness), never a label: a robot that
waits for a neighbour gone out of range says so (``waiting``) and resumes when it is back; a
robot that has heard nobody yet is not done (it cannot tell being alone from being early).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agents.multi.association.labels import ROBOT_SHIFT, make_keys
from agents.multi.association.matching import PairLinks, local_links
from agents.multi.association.messages import AssocFeatures, AssocStatus, AssocUpdate
from agents.multi.association.propagation import Rows, UpdateLog
from agents.multi.association.views import RESOLUTIONS, Confirmations, ReportStore, Resolution, View, ViewTable

DISCOVER, PROPAGATE, RESOLVE, DONE = 0, 1, 2, 3


@dataclass(frozen=True)
class NodeConfig:
    """Matcher gate and ratio (matching.py), resolution, and the liveness constants (ticks)."""

    max_dist: float = 0.6
    ratio: float = 1.0
    resolution: str = "max_error_cut"
    hello_every: int = 4
    neighbour_timeout: int = 12

    def __post_init__(self) -> None:
        if self.resolution not in RESOLUTIONS:
            raise ValueError(f"resolution: expected one of {RESOLUTIONS}, got {self.resolution!r}")
        if self.hello_every < 1 or self.neighbour_timeout < 1:
            raise ValueError("hello_every and neighbour_timeout: expected integers >= 1")


@dataclass(frozen=True, eq=False)
class OwnLabels:
    """A robot's global labels for its own features, for the layers stacked on it.

    ``labels[f]``: global label of feature f (a feature key, labels.py), -1 while not final;
    ``final[f]``: the label is confirmed by every robot of its component (views.py);
    ``done``: every feature is final and the robot has settled its neighbourhood."""

    labels: np.ndarray
    final: np.ndarray
    done: bool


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

    def arrived_by(self) -> int:
        """Messages this robot sent at ticks <= this had reached j (or were lost) when j composed
        its latest status (the robots step in lockstep and links are symmetric)."""
        return -1 if self.status is None else self.status.tick - self.delay

    def log_have_of(self, robot: int) -> int:
        s = self.status
        if s is None:
            return 0
        try:
            return s.log_have[s.log_from.index(robot)]
        except ValueError:
            return 0


@dataclass
class Progress:
    """Counters for the behaviour's info and the benchmarks."""

    rounds: int = 0          # ticks at which own rows grew (propagation rounds)
    done_tick: int = -1      # tick at which the robot last became done
    withdrawn: int = 0       # times done was withdrawn
    messages: int = 0        # messages sent


class AssociationNode:
    """State of robot ``robot``'s association protocol; feed it with :meth:`step`."""

    def __init__(self, robot: int, cfg: NodeConfig) -> None:
        self.robot = int(robot)
        self.cfg = cfg
        self.tick = 0
        self.desc: np.ndarray | None = None
        self.keys = np.zeros(0, np.int64)
        self.nbrs: dict[int, Neighbour] = {}         # exchange and pairs (what i knows of j)
        self.rows = Rows(self.keys)                  # propagation
        self.log = UpdateLog()                       # what i sends of it, and to whom
        self.reports = ReportStore()                 # link reports (resolution)
        self.table = ViewTable(self.keys, cfg.resolution)   # views of the own features
        self.conf = Confirmations()                  # termination
        self.final = np.zeros(0, bool)               # per own feature: label final
        self.settled = False
        self.done = False
        self.features_sent = -1                      # tick of the last broadcast of S_i
        self.status_sent = -1
        self.progress = Progress()
        self._dirty = True                           # rows, links or reports of own rows changed
        self._outputs: dict[str, object] = {}        # own_labels, link_list until the state changes

    # ------------------------------------------------------------------ inputs
    def set_features(self, desc: np.ndarray) -> None:
        d = np.ascontiguousarray(np.asarray(desc, dtype=np.float32))
        if d.ndim != 2:
            raise ValueError(f"features: expected descriptors (m, D), got shape {d.shape}")
        self.desc = d
        self.keys = make_keys(self.robot, len(d))
        self.rows = Rows(self.keys)
        self.table = ViewTable(self.keys, self.cfg.resolution)
        self.final = np.zeros(len(d), bool)
        self._dirty = True

    def _receive(self, inbox: list) -> None:
        for m in inbox:
            j = getattr(m, "robot", None)
            if j is None or j == self.robot or not isinstance(m, (AssocFeatures, AssocStatus, AssocUpdate)):
                continue
            nb = self.nbrs.setdefault(j, Neighbour())
            nb.heard = self.tick
            nb.delay = self.tick - m.tick
            nb.agent = m.sender or nb.agent
            if isinstance(m, AssocFeatures):
                if nb.desc is None:
                    nb.desc = m.desc
            elif isinstance(m, AssocStatus):
                if nb.status is None or m.tick >= nb.status.tick:
                    nb.status = m
                    if len(m.views):
                        nb.view_status, nb.fresh = m, True
            else:
                self._receive_update(j, nb, m)

    def _receive_update(self, j: int, nb: Neighbour, m: AssocUpdate) -> None:
        if m.lo <= nb.log_have < m.hi:
            nb.log_have = m.hi
        grown = self.rows.receive(j, m.feats, m.keys)
        if grown:
            self.log.append_rows(grown)
            self._dirty = True
        for r, k in enumerate(m.rkeys.tolist()):
            a, b = m.rptr[r], m.rptr[r + 1]
            if self.reports.hold(k, m.rnbr[a:b], m.rerr[a:b]):
                self._dirty |= k in self.rows.reached

    # ------------------------------------------------------------------ stages
    def _live(self, nb: Neighbour) -> bool:
        return nb.heard >= 0 and self.tick - nb.heard <= self.cfg.neighbour_timeout

    def _establish(self) -> None:
        for j in sorted(self.nbrs):
            nb = self.nbrs[j]
            if nb.links is not None or nb.desc is None or nb.status is None or self.robot not in nb.status.have:
                continue
            nb.links = local_links(self.robot, self.desc, j, nb.desc, self.cfg.max_dist, self.cfg.ratio)
            grown = self.rows.add_links(j, nb.links.mine, nb.links.theirs)
            if grown:
                self.log.append_rows(grown)
            for r in sorted(set(nb.links.mine.tolist())):
                self.reports.hold(int(self.keys[r]), *self._own_report(r))
            self._dirty = True

    def _own_report(self, r: int) -> tuple[np.ndarray, np.ndarray]:
        """(neighbour keys sorted, errors) of own feature r's links to every peer."""
        q, e = [], []
        for j, nb in self.nbrs.items():
            if nb.links is not None:
                sel = nb.links.mine == r
                q.append((np.int64(j) << ROBOT_SHIFT) | nb.links.theirs[sel])
                e.append(nb.links.err[sel])
        q, e = np.concatenate(q), np.concatenate(e)
        order = np.argsort(q, kind="stable")
        return q[order], e[order]

    def _update_views(self) -> None:
        changed = self._dirty
        if changed:
            for k, size in self.table.rebuild(self.rows, self.reports):
                self.log.append_report(k, size)
            self.conf.track(self.table.complete())
            self._dirty = False
        settled = self._settled()
        if settled and (changed or not self.settled):
            for d, pos in self.table.own_pos.items():
                self.conf.mark(d, pos)
        self.settled = settled
        for nb in self.nbrs.values():
            s = nb.view_status
            if s is None or not (changed or nb.fresh):
                continue
            nb.fresh = False
            for x, d in enumerate(s.views.tolist()):
                self.conf.merge(d, None if s.done else s.conf_bits[s.conf_ptr[x]:s.conf_ptr[x + 1]])
        was = self.done
        if changed or self.conf.grew:
            self.final = np.array([self.conf.full(v.digest) for v in self.table.views], dtype=bool)
            self.conf.grew = False
            self._outputs.clear()
        self.done = self.settled and bool(self.final.all())
        if self.done != was:
            self._outputs.clear()
            if self.done:
                self.progress.done_tick = self.tick
            else:
                self.progress.withdrawn += 1

    def _settled(self) -> bool:
        """Heard back from the network and finished the exchange with every live neighbour: once
        true it stays true (a neighbour met later changes the views only through its links)."""
        if self.settled:
            return True
        heard_back = False
        for nb in self.nbrs.values():
            if nb.status is not None and self.robot in nb.status.heard:
                heard_back = True
            if self._live(nb) and nb.links is None:
                return False
        return heard_back

    # ------------------------------------------------------------------ outputs
    def _features_owed(self) -> bool:
        """At the first step; then when a live neighbour's status, composed after the last
        broadcast of S_i would have reached it, still lacks S_i (lost, or it was out of range)."""
        if self.features_sent < 0:
            return True
        for nb in self.nbrs.values():
            s = nb.status
            if s is not None and self._live(nb) and self.robot not in s.have and nb.arrived_by() >= self.features_sent:
                return True
        return False

    def _linked_mask(self, j: int) -> np.ndarray:
        mask = np.zeros(len(self.keys), bool)
        mask[self.nbrs[j].links.mine] = True
        return mask

    def _update_msg(self, lo: int, hi: int, feats: np.ndarray | None = None, to: str | None = None) -> AssocUpdate:
        f, k, reps = self.log.entries(lo, hi, feats)
        nbr = [self.reports.nbr[x] for x in reps]
        err = [self.reports.err[x] for x in reps]
        return AssocUpdate(to=to, robot=self.robot, tick=self.tick, lo=lo, hi=hi, feats=f, keys=k,
                           rkeys=np.asarray(reps, np.int64), rptr=np.concatenate([[0], np.cumsum([len(x) for x in nbr])]).astype(np.int64),
                           rnbr=np.concatenate(nbr).astype(np.int64) if nbr else np.zeros(0, np.int64),
                           rerr=np.concatenate(err).astype(float) if err else np.zeros(0))

    def quiet(self) -> bool:
        """Done, no exchange under way with a live neighbour, and every live peer says done and
        holds this robot's whole log."""
        if not self.done:
            return False
        for nb in self.nbrs.values():
            if not self._live(nb):
                continue
            if nb.links is None:
                return False
            s = nb.status
            if s is None or not s.done or self.robot not in s.have or nb.log_have_of(self.robot) < self.log.version:
                return False
        return True

    def _status(self, beacon: bool) -> AssocStatus:
        live = sorted(j for j, nb in self.nbrs.items() if self._live(nb))
        logs = sorted(j for j, nb in self.nbrs.items() if nb.log_have > 0)
        views = np.zeros(0, np.int64)
        ptr = np.zeros(1, np.int64)
        bits = np.zeros(0, np.uint8)
        if not beacon:
            ds = sorted({v.digest for v in self.table.views if v.complete and len(v.members) > 1})
            views = np.asarray(ds, np.int64)
            if not self.done and ds:
                packed = [self.conf.packed(d) for d in ds]
                ptr = np.concatenate([[0], np.cumsum([len(p) for p in packed])]).astype(np.int64)
                bits = np.concatenate(packed)
            else:
                ptr = np.zeros(len(ds) + 1, np.int64)
        return AssocStatus(robot=self.robot, tick=self.tick, done=self.done, heard=live,
                           have=sorted(j for j, nb in self.nbrs.items() if nb.desc is not None),
                           log_from=logs, log_have=[self.nbrs[j].log_have for j in logs],
                           views=views, conf_ptr=ptr, conf_bits=bits)

    def _outbox(self) -> list:
        out: list = []
        if self._features_owed() and self.desc is not None:
            out.append(AssocFeatures(robot=self.robot, tick=self.tick, desc=self.desc))
            self.features_sent = self.tick
        if self.log.close():
            lo, hi = self.log.broadcast(self.tick)
            out.append(self._update_msg(lo, hi))
        for j in sorted(self.nbrs):
            nb = self.nbrs[j]
            if nb.links is None or nb.status is None or not self._live(nb):
                continue
            upto = nb.arrived_by()
            have = nb.log_have_of(self.robot)
            if have < self.log.expected(j, upto) and upto >= self.log.last_catch_up(j) and have < self.log.version:
                # addressed (only the entries j needs) when j's agent id is known, else in full to all
                feats = self._linked_mask(j) if nb.agent else None
                out.append(self._update_msg(have, self.log.version, feats, to=nb.agent or None))
                self.log.catch_up(j, self.tick)
        quiet = not out and self.quiet()
        if not quiet or self.tick - self.status_sent >= self.cfg.hello_every:
            out.append(self._status(beacon=quiet))
            self.status_sent = self.tick
        self.progress.messages += len(out)
        return out

    # ------------------------------------------------------------------ the step
    def step(self, inbox: list) -> list:
        """Advance one tick with the messages received; returns the messages to send."""
        if self.desc is None:
            raise RuntimeError("AssociationNode.step before set_features")
        self.tick += 1
        self._receive(inbox)
        self._establish()
        if self.log.pending_rows:
            self.progress.rounds += 1
        self._update_views()
        return self._outbox()

    # ------------------------------------------------------------------ results
    @property
    def phase(self) -> int:
        """DISCOVER (not settled), PROPAGATE, RESOLVE (a component waits for link reports), DONE."""
        if self.done:
            return DONE
        if not self.settled:
            return DISCOVER
        return RESOLVE if any(not v.complete for v in self.table.views) else PROPAGATE

    @property
    def peers(self) -> set[int]:
        """Association neighbours: robots whose pair with this one is established."""
        return {j for j, nb in self.nbrs.items() if nb.links is not None}

    @property
    def views(self) -> list[View]:
        """The view of each own feature (views.py)."""
        return self.table.views

    @property
    def n_inconsistent(self) -> int:
        """Own features in inconsistent components."""
        return self.table.n_inconsistent

    def resolution(self, v: View) -> Resolution:
        """The resolution of a complete view of this robot."""
        return self.table.resolution_of(v, self.reports)

    def own_labels(self) -> OwnLabels:
        """Global labels of the own features (-1 while not final); see :class:`OwnLabels`."""
        if "labels" in self._outputs:
            return self._outputs["labels"]
        lab = np.full(len(self.keys), -1, np.int64)
        for r in np.flatnonzero(self.final).tolist():
            lab[r] = self.resolution(self.views[r]).labels[int(self.keys[r])]
        out = self._outputs["labels"] = OwnLabels(lab, self.final.copy(), self.done)
        return out

    def component(self, r: int) -> np.ndarray:
        """Sorted keys of the current row of own feature r."""
        return self.rows.members(r)

    def waiting(self) -> list[int]:
        """Robots this one waits for: live neighbours with the exchange unfinished and owners of
        members that have not confirmed a view."""
        if self.done:
            return []
        out = {j for j, nb in self.nbrs.items() if self._live(nb) and nb.links is None}
        for v in self.views:
            if not v.complete:
                out.update((v.members >> ROBOT_SHIFT).tolist())
            elif not self.conf.full(v.digest):
                s = self.conf.sets[v.digest]
                out.update((v.members[~s] >> ROBOT_SHIFT).tolist())
        out.discard(self.robot)
        return sorted(out)

    def link_list(self) -> list[tuple[int, int, float, bool]]:
        """Own links as (own key, neighbour key, error, kept) for evaluation; kept is the
        resolution's decision where the view is final, True elsewhere."""
        if "links" in self._outputs:
            return self._outputs["links"]
        fin = self.final
        out = []
        for j in sorted(self.peers):
            pl = self.nbrs[j].links
            for r, q, e in zip(pl.mine.tolist(), pl.theirs.tolist(), pl.err.tolist()):
                a, b = int(self.keys[r]), int((j << ROBOT_SHIFT) | q)
                kept = True
                if fin[r]:
                    kept = (min(a, b), max(a, b)) not in self.resolution(self.views[r]).erased
                out.append((a, b, float(e), kept))
        self._outputs["links"] = out
        return out
