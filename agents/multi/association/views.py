"""Views: what a robot knows of each of its components, when its labels are final, and the
resolution every robot of a component computes alike.

Source: 000_591438af36df7527.txt, "Distributed Data Association" (detect the inconsistent
features, resolve them with trees or the maximum error cut, establish global labels).

A robot's *view* of a component is its row (the members S, sorted keys) and, when S is
inconsistent (two features of one robot, detection.py) and the resolution needs the links
(trees, max_error_cut), the link report of every member: that member's links and their matching
errors, as its owner computed them. A view is *complete* when it holds every member's report and
every reported link stays inside S. A complete view is named by a digest (blake2b of the members
and of the report sizes: a feature's links only grow, so its report's size names it).

Termination, from the protocol's own state. For each complete view V robot i keeps conf(V), the
members known to hold V: its own members of V (once it is *settled*: it has heard back from the
network and finished the exchange with every neighbour it hears), united with the sets its
neighbours report for the same digest (a neighbour that says done holds all of its views fully
confirmed). A feature is *final* when conf of its view holds every member; the robot is *done*
when it is settled and all its features are final.

Why final labels agree across robots at every step. Rows and reports only grow, so once x held V
it holds a view >= V ever after. If features x and y are final at one step and y is a member of
x's view V_x, y held V_x earlier, so V_y >= V_x; x is then a member of V_y, held it earlier, so
V_x >= V_y: the views are equal. Two final views are therefore equal or disjoint, and the labels,
a deterministic function of the view, agree. When news arrives (a new neighbour, a row growth, a
longer report) the view and its digest change and its confirmation starts afresh: the feature is
no longer final (done is withdrawn) until every member holds the new view.

Resolution of a complete view (:func:`resolve`): consistent -> every member is labelled by the
smallest key (labels.py); trees -> the literal synchronous tree growth of trees.py on the view's
links (every robot of the component computes the same trees whatever the message timing), each
member labelled by its root; max_error_cut -> max_error_cut.py on the view's links, each member
labelled by the smallest key of its piece; none -> the smallest key, inconsistent or not.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import numpy as np

from agents.multi.association.detection import conflicting
from agents.multi.association.max_error_cut import max_error_cut, pieces
from agents.multi.association.trees import grow_trees

RESOLUTIONS = ("trees", "max_error_cut", "none")


@dataclass
class ReportStore:
    """Link reports by feature key: (neighbour keys (sorted), errors); the longest is kept.
    ``changed``: keys whose report changed since the views were last rebuilt."""

    nbr: dict[int, np.ndarray] = field(default_factory=dict)
    err: dict[int, np.ndarray] = field(default_factory=dict)
    changed: set[int] = field(default_factory=set)

    def hold(self, key: int, nbr: np.ndarray, err: np.ndarray) -> bool:
        """Keep the report if it is longer than the one held; True when it was."""
        old = self.nbr.get(key)
        if old is not None and len(old) >= len(nbr):
            return False
        self.nbr[key] = np.asarray(nbr, np.int64)
        self.err[key] = np.asarray(err, float)
        self.changed.add(key)
        return True

    def size(self, key: int) -> int:
        r = self.nbr.get(key)
        return -1 if r is None else len(r)


@dataclass(frozen=True, eq=False)
class View:
    """One robot's view of one component (module docstring)."""

    members: np.ndarray
    conflicts: np.ndarray
    sizes: np.ndarray | None
    complete: bool
    digest: int

    @property
    def inconsistent(self) -> bool:
        return len(self.conflicts) > 0


def digest_of(members: np.ndarray, sizes: np.ndarray | None) -> int:
    h = hashlib.blake2b(np.ascontiguousarray(members, dtype="<i8").tobytes(), digest_size=8)
    if sizes is not None:
        h.update(b"|")
        h.update(np.ascontiguousarray(sizes, dtype="<i8").tobytes())
    return int.from_bytes(h.digest(), "little", signed=True)


def make_view(members: np.ndarray, reports: ReportStore, needs_links: bool) -> View:
    """The view of a component from its members and the reports held."""
    conf = conflicting(members)
    if not len(conf) or not needs_links:
        return View(members, conf, None, True, digest_of(members, None))
    keys = members.tolist()
    nbr = reports.nbr
    sizes = np.fromiter((len(nbr[k]) if k in nbr else -1 for k in keys), np.int64, len(keys))
    complete = bool((sizes >= 0).all())
    if complete:
        inside = set(keys)
        complete = all(inside.issuperset(nbr[k].tolist()) for k in keys)
    return View(members, conf, sizes, complete, digest_of(members, sizes) if complete else 0)


@dataclass(frozen=True)
class Resolution:
    """Labels of the members of a complete view and the links the resolution erased (a < b)."""

    labels: dict[int, int]
    erased: frozenset[tuple[int, int]]


def view_links(view: View, reports: ReportStore) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(a, b, err) of the view's links, each once (a < b): every link in a member's report (a pair
    established at one end only is in one report; both ends compute the same error)."""
    a, b, e = [], [], []
    for k in view.members.tolist():
        nb, er = reports.nbr[k], reports.err[k]
        a.append(np.minimum(nb, k)), b.append(np.maximum(nb, k)), e.append(er)
    a, b, e = np.concatenate(a), np.concatenate(b), np.concatenate(e)
    _, first = np.unique(np.stack([a, b], 1), axis=0, return_index=True)
    return a[first], b[first], e[first]


def resolve(view: View, reports: ReportStore, resolution: str) -> Resolution:
    """Global labels of a complete view (module docstring)."""
    members = view.members.tolist()
    smallest = members[0]
    if not view.inconsistent or resolution == "none":
        return Resolution({k: smallest for k in members}, frozenset())
    a, b, err = view_links(view, reports)
    if resolution == "trees":
        tree, erased = grow_trees(list(zip(a.tolist(), b.tolist())), set(view.conflicts.tolist()), set(members))
        return Resolution({k: int(tree[k]) for k in members}, frozenset(erased))
    if resolution == "max_error_cut":
        keep = max_error_cut(a, b, err)
        lab = pieces(view.members, a[keep], b[keep])
        return Resolution({k: lab[k] for k in members}, frozenset(zip(a[~keep].tolist(), b[~keep].tolist())))
    raise ValueError(f"resolution: expected one of {RESOLUTIONS}, got {resolution!r}")


class ViewTable:
    """The views of a robot's own features (features with the same row share one), rebuilt from
    the rows and reports when they change, and the resolution of each complete view."""

    def __init__(self, keys: np.ndarray, resolution: str) -> None:
        self.keys = keys
        self.resolution = resolution
        self.needs_links = resolution != "none"
        self.views: list[View] = []                  # per own feature
        self.by_row: dict[tuple, View] = {}          # members -> view, while its reports hold
        self.own_pos: dict[int, np.ndarray] = {}     # digest -> positions of the own members
        self.n_inconsistent = 0
        self._resolved: dict[int, Resolution] = {}

    def rebuild(self, rows, reports: ReportStore) -> list[tuple[int, int]]:
        """Views from ``rows`` (propagation.Rows) and ``reports``; returns the (key, size) of the
        reports of members of inconsistent views that are new or longer (to relay)."""
        new, reports.changed = reports.changed, set()
        prev, by_row, own, views = self.by_row, {}, {}, []
        for r in range(len(self.keys)):
            key = rows.members_tuple(r)
            v = by_row.get(key)
            if v is None:
                v = prev.get(key)
                if v is None or (v.inconsistent and self.needs_links and new and not new.isdisjoint(key)):
                    v = make_view(rows.members(r), reports, self.needs_links)
                by_row[key] = v
            views.append(v)
            if v.complete:
                own.setdefault(v.digest, []).append(int(np.searchsorted(v.members, self.keys[r])))
        relay = []
        if self.needs_links:
            for key, v in by_row.items():
                if v.inconsistent:
                    relay += [(k, len(reports.nbr[k])) for k in (key if key not in prev else new.intersection(key)) if k in reports.nbr]
        self.views, self.by_row = views, by_row
        self.own_pos = {d: np.array(p, np.int64) for d, p in own.items()}
        self.n_inconsistent = sum(v.inconsistent for v in views)
        return relay

    def complete(self) -> dict[int, View]:
        """The complete views by digest."""
        return {v.digest: v for v in self.by_row.values() if v.complete}

    def resolution_of(self, v: View, reports: ReportStore) -> Resolution:
        res = self._resolved.get(v.digest)
        if res is None:
            res = self._resolved[v.digest] = resolve(v, reports, self.resolution)
        return res


@dataclass
class Confirmations:
    """conf(V) per digest of the robot's current complete views: which members hold V."""

    sets: dict[int, np.ndarray] = field(default_factory=dict)
    complete: set[int] = field(default_factory=set)
    grew: bool = False            # a set became complete since the flag was cleared

    def track(self, views: dict[int, View]) -> list[int]:
        """Keep the digests of the current views (new ones start empty), drop the others;
        returns the new digests."""
        new = [d for d in views if d not in self.sets]
        self.sets = {d: self.sets[d] if d in self.sets else np.zeros(len(v.members), bool) for d, v in views.items()}
        self.complete &= set(self.sets)
        return new

    def _check(self, digest: int, s: np.ndarray) -> None:
        if digest not in self.complete and s.all():
            self.complete.add(digest)
            self.grew = True

    def mark(self, digest: int, pos: np.ndarray) -> None:
        s = self.sets[digest]
        s[pos] = True
        self._check(digest, s)

    def merge(self, digest: int, bits: np.ndarray | None) -> None:
        """A neighbour's set for ``digest`` (packed bits), or None when it says done."""
        s = self.sets.get(digest)
        if s is None or digest in self.complete:
            return
        if bits is None:
            s[:] = True
        else:
            s |= np.unpackbits(bits, count=len(s)).astype(bool)
        self._check(digest, s)

    def full(self, digest: int) -> bool:
        return digest in self.complete

    def packed(self, digest: int) -> np.ndarray:
        return np.packbits(self.sets[digest])
