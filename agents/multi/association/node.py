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

One tick is the stage table :attr:`AssociationNode.STAGES`, run in order; each stage is a method
whose docstring gives its entry condition (when it acts) and its exit condition (what holds after
it). The stages above map onto it: exchange -> ``_receive``, ``_send_features``; association ->
``_establish_pairs``; propagation -> ``_count_round``, ``_broadcast_log``, ``_catch_up_peers``;
detection and resolution -> ``_rebuild_views``; labels and termination -> ``_settle``,
``_merge_confirmations``, ``_decide_done`` (which also withdraws done); quiet -> ``_send_status``.
The state is a few records (node_state.py): own features, neighbours, what was sent, termination.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from agents.multi.association.labels import ROBOT_SHIFT
from agents.multi.association.matching import local_links
from agents.multi.association.messages import AssocFeatures, AssocStatus, AssocUpdate
from agents.multi.association.node_state import Neighbour, OwnFeatures, Progress, Sending, Termination
from agents.multi.association.views import RESOLUTIONS, Resolution, View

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
class Tick:
    """What the stages of one tick hand on: the inbox, ``news`` (the views were rebuilt this
    tick) and the outbox."""

    inbox: list
    news: bool = False
    out: list = field(default_factory=list)


class AssociationNode:
    """State of robot ``robot``'s association protocol; feed it with :meth:`step`.

    State: ``own`` (OwnFeatures), ``nbrs`` (Neighbour per robot heard), ``sent`` (Sending),
    ``term`` (Termination), ``progress`` (Progress), all in node_state.py."""

    def __init__(self, robot: int, cfg: NodeConfig) -> None:
        self.robot = int(robot)
        self.cfg = cfg
        self.tick = 0
        self.own = OwnFeatures.empty(cfg.resolution)
        self.nbrs: dict[int, Neighbour] = {}
        self.sent = Sending()
        self.term = Termination()
        self.progress = Progress()
        self._outputs: dict[str, object] = {}        # own_labels, link_list until the state changes

    # ------------------------------------------------------------------ inputs
    def set_features(self, desc: np.ndarray) -> None:
        d = np.ascontiguousarray(np.asarray(desc, dtype=np.float32))
        if d.ndim != 2:
            raise ValueError(f"features: expected descriptors (m, D), got shape {d.shape}")
        self.own.set(self.robot, d, self.cfg.resolution)
        self.term.final = np.zeros(len(d), bool)

    # ------------------------------------------------------------------ the step
    def step(self, inbox: list) -> list:
        """Advance one tick with the messages received (the stages of :attr:`STAGES`, in order);
        returns the messages to send."""
        if self.own.desc is None:
            raise RuntimeError("AssociationNode.step before set_features")
        self.tick += 1
        t = Tick(inbox)
        for stage in self.STAGES:
            stage(self, t)
        self.progress.messages += len(t.out)
        return t.out

    # ------------------------------------------------------------------ stages: exchange and association
    def _receive(self, t: Tick) -> None:
        """Entry: a protocol message from another robot in the inbox. Exit: its sender's record
        holds when it was heard, the delay, its agent id, S_j (the first copy), its latest
        status (and latest status listing views, marked fresh); an update's row entries and
        reports are merged (:meth:`_receive_update`)."""
        for m in t.inbox:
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
                self._receive_update(nb, m)

    def _receive_update(self, nb: Neighbour, m: AssocUpdate) -> None:
        """j's log versions lo..hi: held without a gap when they extend ``log_have``; own rows grow
        by the entries (the growths are logged to relay), reports are held; ``own.changed`` when
        an own row or the report of one of its members changed."""
        own = self.own
        if m.lo <= nb.log_have < m.hi:
            nb.log_have = m.hi
        grown = own.rows.receive(m.robot, m.feats, m.keys)
        if grown:
            self.sent.log.append_rows(grown)
            own.changed = True
        for r, k in enumerate(m.rkeys.tolist()):
            a, b = m.rptr[r], m.rptr[r + 1]
            if own.reports.hold(k, m.rnbr[a:b], m.rerr[a:b]):
                own.changed |= k in own.rows.reached

    def _establish_pairs(self, t: Tick) -> None:
        """Entry, per neighbour j (in robot order): S_j held, j's latest status says it holds S_i,
        and the pair is not established. Exit: A_ij = F(S_i, S_j) is held (never dropped), own
        rows grew by its links (logged), the own report of every linked feature is held and
        ``own.changed`` is set."""
        own = self.own
        for j in sorted(self.nbrs):
            nb = self.nbrs[j]
            if nb.links is not None or nb.desc is None or nb.status is None or self.robot not in nb.status.have:
                continue
            nb.links = local_links(self.robot, own.desc, j, nb.desc, self.cfg.max_dist, self.cfg.ratio)
            grown = own.rows.add_links(j, nb.links.mine, nb.links.theirs)
            if grown:
                self.sent.log.append_rows(grown)
            for r in sorted(set(nb.links.mine.tolist())):
                own.reports.hold(int(own.keys[r]), *self._own_report(r))
            own.changed = True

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

    # ------------------------------------------------------------------ stages: propagation, detection, resolution
    def _count_round(self, t: Tick) -> None:
        """Entry: own rows grew this tick (growths pending in the log). Exit: one more
        propagation round counted."""
        if self.sent.log.pending_rows:
            self.progress.rounds += 1

    def _rebuild_views(self, t: Tick) -> None:
        """Entry: ``own.changed``. Exit: the views of the own features are rebuilt from the rows
        and reports (detection and resolution input, views.py), the reports to relay are logged,
        the confirmations track the complete views (new ones start empty), ``t.news`` is set
        and ``own.changed`` cleared."""
        own = self.own
        if not own.changed:
            return
        for k, size in own.table.rebuild(own.rows, own.reports):
            self.sent.log.append_report(k, size)
        self.term.conf.track(own.table.complete())
        own.changed = False
        t.news = True

    # ------------------------------------------------------------------ stages: termination
    def _settle(self, t: Tick) -> None:
        """Entry: every tick (settled is monotone, :meth:`_settled`). Exit: ``term.settled``
        updated; when settled and the views are news or the robot just settled, its own members
        of every complete view are marked in the confirmations."""
        term = self.term
        settled = self._settled()
        if settled and (t.news or not term.settled):
            for d, pos in self.own.table.own_pos.items():
                term.conf.mark(d, pos)
        term.settled = settled

    def _settled(self) -> bool:
        """Heard back from the network and finished the exchange with every live neighbour: once
        true it stays true (a neighbour met later changes the views only through its links)."""
        if self.term.settled:
            return True
        heard_back = False
        for nb in self.nbrs.values():
            if nb.status is not None and self.robot in nb.status.heard:
                heard_back = True
            if self._live(nb) and nb.links is None:
                return False
        return heard_back

    def _merge_confirmations(self, t: Tick) -> None:
        """Entry, per neighbour: its latest status listing views is fresh, or the views are news.
        Exit: its confirmation set of each view it lists is merged into conf(V) (a neighbour that
        says done holds its views fully confirmed); the status is no longer fresh."""
        conf = self.term.conf
        for nb in self.nbrs.values():
            s = nb.view_status
            if s is None or not (t.news or nb.fresh):
                continue
            nb.fresh = False
            for x, d in enumerate(s.views.tolist()):
                conf.merge(d, None if s.done else s.conf_bits[s.conf_ptr[x]:s.conf_ptr[x + 1]])

    def _decide_done(self, t: Tick) -> None:
        """Entry: every tick; ``final`` is recomputed when the views are news or a confirmation
        became complete. Exit: ``done`` = settled and every feature final. Becoming done records
        the tick; losing it (news changed a view: its confirmation starts afresh) is the
        withdrawal of done, counted. The cached outputs are dropped when either changed."""
        term = self.term
        was = term.done
        if t.news or term.conf.grew:
            term.final = np.array([term.conf.full(v.digest) for v in self.own.table.views], dtype=bool)
            term.conf.grew = False
            self._outputs.clear()
        term.done = term.settled and bool(term.final.all())
        if term.done != was:
            self._outputs.clear()
            if term.done:
                self.progress.done_tick = self.tick
            else:
                self.progress.withdrawn += 1

    # ------------------------------------------------------------------ stages: sending
    def _send_features(self, t: Tick) -> None:
        """Entry: S_i is owed (:meth:`_features_owed`). Exit: S_i broadcast, its tick recorded."""
        if self._features_owed():
            t.out.append(AssocFeatures(robot=self.robot, tick=self.tick, desc=self.own.desc))
            self.sent.features_sent = self.tick

    def _features_owed(self) -> bool:
        """At the first step; then when a live neighbour's status, composed after the last
        broadcast of S_i would have reached it, still lacks S_i (lost, or it was out of range)."""
        if self.sent.features_sent < 0:
            return True
        for nb in self.nbrs.values():
            s = nb.status
            if s is not None and self._live(nb) and self.robot not in s.have and nb.arrived_by() >= self.sent.features_sent:
                return True
        return False

    def _broadcast_log(self, t: Tick) -> None:
        """Entry: row growths or reports were logged since the last version. Exit: they are
        sealed as a new version and broadcast as one update."""
        log = self.sent.log
        if log.close():
            lo, hi = log.broadcast(self.tick)
            t.out.append(self._update_msg(lo, hi))

    def _catch_up_peers(self, t: Tick) -> None:
        """Entry, per established live peer j with a status (in robot order): j's latest status
        still lacks versions that would have reached it when it was composed, and the last
        catch-up to j would have reached it too. Exit: j is sent every version from the one it
        lacks (addressed, only the entries of features linked to j, when j's agent id is known;
        else in full to all), the catch-up recorded."""
        log = self.sent.log
        for j in sorted(self.nbrs):
            nb = self.nbrs[j]
            if nb.links is None or nb.status is None or not self._live(nb):
                continue
            upto = nb.arrived_by()
            have = nb.log_have_of(self.robot)
            if have < log.expected(j, upto) and upto >= log.last_catch_up(j) and have < log.version:
                feats = self._linked_mask(j) if nb.agent else None
                t.out.append(self._update_msg(have, log.version, feats, to=nb.agent or None))
                log.catch_up(j, self.tick)

    def _send_status(self, t: Tick) -> None:
        """Entry: something else goes out this tick or the robot is not :meth:`quiet`; else every
        ``hello_every`` ticks. Exit: a status (a beacon without views when quiet) goes out, its
        tick recorded."""
        quiet = not t.out and self.quiet()
        if not quiet or self.tick - self.sent.status_sent >= self.cfg.hello_every:
            t.out.append(self._status(beacon=quiet))
            self.sent.status_sent = self.tick

    #: One tick, in order (module docstring): each entry is a stage method ``(node, tick)``.
    STAGES: tuple[Callable[[AssociationNode, Tick], None], ...] = (
        _receive,               # exchange in, statuses, updates (propagation in)
        _establish_pairs,       # association: A_ij once S crossed both ways
        _count_round,           # propagation rounds
        _rebuild_views,         # detection and resolution input: the views
        _settle,                # termination: own confirmations
        _merge_confirmations,   # termination: the neighbours' confirmations
        _decide_done,           # final labels, done, withdrawal of done
        _send_features,         # exchange out (first step, resend)
        _broadcast_log,         # propagation out
        _catch_up_peers,        # propagation resent to a peer that misses a part
        _send_status,           # status, or a beacon when quiet
    )

    # ------------------------------------------------------------------ message composition
    def _live(self, nb: Neighbour) -> bool:
        return nb.live(self.tick, self.cfg.neighbour_timeout)

    def _linked_mask(self, j: int) -> np.ndarray:
        mask = np.zeros(len(self.own.keys), bool)
        mask[self.nbrs[j].links.mine] = True
        return mask

    def _update_msg(self, lo: int, hi: int, feats: np.ndarray | None = None, to: str | None = None) -> AssocUpdate:
        reports = self.own.reports
        f, k, reps = self.sent.log.entries(lo, hi, feats)
        nbr = [reports.nbr[x] for x in reps]
        err = [reports.err[x] for x in reps]
        return AssocUpdate(to=to, robot=self.robot, tick=self.tick, lo=lo, hi=hi, feats=f, keys=k,
                           rkeys=np.asarray(reps, np.int64), rptr=np.concatenate([[0], np.cumsum([len(x) for x in nbr])]).astype(np.int64),
                           rnbr=np.concatenate(nbr).astype(np.int64) if nbr else np.zeros(0, np.int64),
                           rerr=np.concatenate(err).astype(float) if err else np.zeros(0))

    def _status(self, beacon: bool) -> AssocStatus:
        live = sorted(j for j, nb in self.nbrs.items() if self._live(nb))
        logs = sorted(j for j, nb in self.nbrs.items() if nb.log_have > 0)
        views = np.zeros(0, np.int64)
        ptr = np.zeros(1, np.int64)
        bits = np.zeros(0, np.uint8)
        if not beacon:
            ds = sorted({v.digest for v in self.own.table.views if v.complete and len(v.members) > 1})
            views = np.asarray(ds, np.int64)
            if not self.term.done and ds:
                packed = [self.term.conf.packed(d) for d in ds]
                ptr = np.concatenate([[0], np.cumsum([len(p) for p in packed])]).astype(np.int64)
                bits = np.concatenate(packed)
            else:
                ptr = np.zeros(len(ds) + 1, np.int64)
        return AssocStatus(robot=self.robot, tick=self.tick, done=self.term.done, heard=live,
                           have=sorted(j for j, nb in self.nbrs.items() if nb.desc is not None),
                           log_from=logs, log_have=[self.nbrs[j].log_have for j in logs],
                           views=views, conf_ptr=ptr, conf_bits=bits)

    # ------------------------------------------------------------------ results
    @property
    def desc(self) -> np.ndarray | None:
        """S_i, None before :meth:`set_features`."""
        return self.own.desc

    @property
    def keys(self) -> np.ndarray:
        """Keys of the own features (labels.py)."""
        return self.own.keys

    @property
    def final(self) -> np.ndarray:
        """Per own feature: its label is final."""
        return self.term.final

    @property
    def done(self) -> bool:
        """Settled and every own feature final."""
        return self.term.done

    @property
    def phase(self) -> int:
        """DISCOVER (not settled), PROPAGATE, RESOLVE (a component waits for link reports), DONE."""
        if self.term.done:
            return DONE
        if not self.term.settled:
            return DISCOVER
        return RESOLVE if any(not v.complete for v in self.own.table.views) else PROPAGATE

    def quiet(self) -> bool:
        """Done, no exchange under way with a live neighbour, and every live peer says done and
        holds this robot's whole log."""
        if not self.term.done:
            return False
        for nb in self.nbrs.values():
            if not self._live(nb):
                continue
            if nb.links is None:
                return False
            s = nb.status
            if s is None or not s.done or self.robot not in s.have or nb.log_have_of(self.robot) < self.sent.log.version:
                return False
        return True

    @property
    def peers(self) -> set[int]:
        """Association neighbours: robots whose pair with this one is established."""
        return {j for j, nb in self.nbrs.items() if nb.links is not None}

    @property
    def views(self) -> list[View]:
        """The view of each own feature (views.py)."""
        return self.own.table.views

    @property
    def n_inconsistent(self) -> int:
        """Own features in inconsistent components."""
        return self.own.table.n_inconsistent

    def resolution(self, v: View) -> Resolution:
        """The resolution of a complete view of this robot."""
        return self.own.table.resolution_of(v, self.own.reports)

    def own_labels(self) -> OwnLabels:
        """Global labels of the own features (-1 while not final); see :class:`OwnLabels`."""
        if "labels" in self._outputs:
            return self._outputs["labels"]
        keys, final = self.own.keys, self.term.final
        lab = np.full(len(keys), -1, np.int64)
        for r in np.flatnonzero(final).tolist():
            lab[r] = self.resolution(self.views[r]).labels[int(keys[r])]
        out = self._outputs["labels"] = OwnLabels(lab, final.copy(), self.term.done)
        return out

    def component(self, r: int) -> np.ndarray:
        """Sorted keys of the current row of own feature r."""
        return self.own.rows.members(r)

    def waiting(self) -> list[int]:
        """Robots this one waits for: live neighbours with the exchange unfinished and owners of
        members that have not confirmed a view."""
        if self.term.done:
            return []
        conf = self.term.conf
        out = {j for j, nb in self.nbrs.items() if self._live(nb) and nb.links is None}
        for v in self.views:
            if not v.complete:
                out.update((v.members >> ROBOT_SHIFT).tolist())
            elif not conf.full(v.digest):
                s = conf.sets[v.digest]
                out.update((v.members[~s] >> ROBOT_SHIFT).tolist())
        out.discard(self.robot)
        return sorted(out)

    def link_list(self) -> list[tuple[int, int, float, bool]]:
        """Own links as (own key, neighbour key, error, kept) for evaluation; kept is the
        resolution's decision where the view is final, True elsewhere."""
        if "links" in self._outputs:
            return self._outputs["links"]
        keys, fin = self.own.keys, self.term.final
        out = []
        for j in sorted(self.peers):
            pl = self.nbrs[j].links
            for r, q, e in zip(pl.mine.tolist(), pl.theirs.tolist(), pl.err.tolist()):
                a, b = int(keys[r]), int((j << ROBOT_SHIFT) | q)
                kept = True
                if fin[r]:
                    kept = (min(a, b), max(a, b)) not in self.resolution(self.views[r]).erased
                out.append((a, b, float(e), kept))
        self._outputs["links"] = out
        return out
