"""Resolution when all links are equal: the tree-based algorithm.

Source: 000_591438af36df7527.txt, "Distributed Data Association" ("All local links are equal ->
resolution algorithm based on trees: for each conflictive feature belonging to the same robot,
use it as root of its tree and incrementally add features linked to it. If a feature already
belongs to a tree, or receives requests from more than a tree, it selects one of the trees and
erases links to the others").

The literal algorithm (:func:`grow_trees`, used by the centralised oracle) is a synchronous
breadth-first growth: at round 0 each conflicting feature roots its own tree; at round t+1
every feature not yet in a tree that receives requests from features that joined at round t
joins one of those trees (we take the smallest root key: "it selects one of the trees"), and
every link whose two ends end up in different trees is erased.

Distributed form: under latency, loss and switching links a literal distributed growth would
pick trees by message arrival order. Instead the robots of an inconsistent component gather its
links (the link reports of views.py, also used by the maximum error cut) and each runs
:func:`grow_trees` on them: the trees of the synchronous algorithm, the same at every robot
whatever the timing. Every tree holds exactly one feature of each robot it meets (roots are all
the features of robots with two or more in the component, and each tree has one root), so the
result is consistent.
"""

from __future__ import annotations

from collections import defaultdict


def grow_trees(links: list[tuple[int, int]], roots: set[int], nodes: set[int]) -> tuple[dict[int, int], set[tuple[int, int]]]:
    """Literal synchronous tree growth on one component (centralised reference).

    ``links``: undirected (a, b) pairs; ``roots``: conflicting features. Returns the tree (root
    key) of each node and the set of erased links (a < b).
    """
    adj: dict[int, list[int]] = defaultdict(list)
    for a, b in links:
        adj[a].append(b)
        adj[b].append(a)
    tree: dict[int, int] = {r: r for r in roots}
    frontier = sorted(roots)
    while frontier:
        requests: dict[int, list[int]] = defaultdict(list)
        for p in frontier:
            for q in adj[p]:
                if q not in tree:
                    requests[q].append(tree[p])
        for q, trees in requests.items():
            tree[q] = min(trees)
        frontier = sorted(requests)
    missing = nodes - set(tree)
    if missing:
        raise ValueError(f"grow_trees: {len(missing)} nodes not reached from any root (component not connected?)")
    erased = {(min(a, b), max(a, b)) for a, b in links if tree[a] != tree[b]}
    return tree, erased
