"""Resolution with link quality: the maximum error cut.

Source: 000_591438af36df7527.txt, "Distributed Data Association" ("Links with quality
information -> maximum error cut: for each pair of inconsistent features belonging to same
robot, select and erase the link with the largest error that breaks the inconsistency").

Reading used here (the extracted slide gives the rule, not the procedure): take the links of an
inconsistent component in increasing order of error (ties by the two keys) and keep a link
unless keeping it would join, through the links kept so far, two features of the same robot.
A link is erased only when there is a path through it between two features of one robot whose
other links all have smaller errors and are kept: it is the largest-error link of that path and
erasing it breaks that inconsistency. The result is consistent (every kept piece has at most one
feature per robot), keeps every link of a consistent component, and keeps the low-error links,
which are the good ones when the error is a descriptor distance.

Distributed form (views.py): the robots of an inconsistent component relay its link reports
(each feature's links and errors) among themselves; a robot's view of the component is complete
when it holds the report of every member of its row and no reported link leaves the row. Every
robot runs :func:`max_error_cut` on the same complete view and takes the same decisions; the
confirmation of views.py makes sure they all hold the same one before the labels are final.
"""

from __future__ import annotations

import numpy as np

from agents.multi.association.labels import robot_of


def max_error_cut(a: np.ndarray, b: np.ndarray, err: np.ndarray) -> np.ndarray:
    """Kept mask (L,) of links (a[l], b[l]) with errors err[l]; see the module docstring."""
    a = np.asarray(a, dtype=np.int64)
    b = np.asarray(b, dtype=np.int64)
    err = np.asarray(err, dtype=float)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    order = np.lexsort((hi, lo, err))
    parent: dict[int, int] = {}
    robots: dict[int, set[int]] = {}

    def find(x: int) -> int:
        parent.setdefault(x, x)
        root = x
        while parent[root] != root:
            root = parent[root]
        while parent[x] != root:
            parent[x], x = root, parent[x]
        return root

    kept = np.zeros(len(a), dtype=bool)
    ra, rb = robot_of(lo), robot_of(hi)
    for l in order.tolist():
        x, y = int(lo[l]), int(hi[l])
        fx, fy = find(x), find(y)
        if fx == fy:
            kept[l] = True
            continue
        sx = robots.setdefault(fx, {int(ra[l])})
        sy = robots.setdefault(fy, {int(rb[l])})
        if sx.isdisjoint(sy):
            if len(sx) < len(sy):
                fx, fy, sx, sy = fy, fx, sy, sx
            parent[fy] = fx
            sx |= sy
            del robots[fy]
            kept[l] = True
    return kept


def pieces(nodes: np.ndarray, a: np.ndarray, b: np.ndarray) -> dict[int, int]:
    """key -> smallest key of its piece, for the graph (nodes, kept links a-b)."""
    parent = {int(n): int(n) for n in np.asarray(nodes).tolist()}

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for x, y in zip(np.asarray(a).tolist(), np.asarray(b).tolist()):
        fx, fy = find(int(x)), find(int(y))
        if fx != fy:
            parent[max(fx, fy)] = min(fx, fy)
    # the root of each set is its smallest member: we always hang the larger root under the smaller
    return {n: find(n) for n in parent}
