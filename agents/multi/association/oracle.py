"""The centralised oracle: the whole association graph in one place (networkx).

Given every robot's descriptors and the association neighbour pairs, it builds the graph whose
nodes are all features (keys) and whose edges are the local links A_ij (same matcher as the
robots, matching.py), takes its connected components (``networkx.connected_components``), and
finds the inconsistent ones (two features of one robot). It also runs both resolutions
centrally (the literal tree growth of trees.py, the maximum error cut of max_error_cut.py on the
whole graph) and gives the global labels. Tests compare every robot's distributed result with it
exactly; benchmarks use it as the centralised baseline. It is evaluation code: behaviours never
call it.
"""

from __future__ import annotations

from dataclasses import dataclass

import networkx as nx
import numpy as np

from agents.multi.association.labels import make_keys, robot_of
from agents.multi.association.matching import local_links
from agents.multi.association.max_error_cut import max_error_cut
from agents.multi.association.trees import grow_trees


@dataclass
class OracleResult:
    graph: nx.Graph
    components: list[set[int]]
    component_of: dict[int, int]
    conflicts: dict[int, set[int]]          # component id -> conflicting keys
    kept: set[tuple[int, int]]              # links kept by the resolution (a < b)
    labels: dict[int, int]                  # key -> global label


def association_graph(desc: list[np.ndarray], pairs: list[tuple[int, int]], max_dist: float, ratio: float = 1.0) -> nx.Graph:
    """Nodes: every feature key (attribute ``robot``); edges: local links with ``err``."""
    g = nx.Graph()
    for i, d in enumerate(desc):
        g.add_nodes_from(make_keys(i, len(d)).tolist(), robot=i)
    for i, j in pairs:
        i, j = min(i, j), max(i, j)
        pl = local_links(i, desc[i], j, desc[j], max_dist, ratio)
        ki, kj = make_keys(i, len(desc[i])), make_keys(j, len(desc[j]))
        for a, b, e in zip(ki[pl.mine].tolist(), kj[pl.theirs].tolist(), pl.err.tolist()):
            g.add_edge(a, b, err=e)
    return g


def solve(g: nx.Graph, resolution: str) -> OracleResult:
    """Components, inconsistencies, resolution and labels of the whole graph."""
    comps = [set(c) for c in nx.connected_components(g)]
    comp_of = {}
    conflicts: dict[int, set[int]] = {}
    for c in comps:
        cid = min(c)
        for k in c:
            comp_of[k] = cid
        rob = robot_of(np.fromiter(c, np.int64, len(c)))
        vals, cnt = np.unique(rob, return_counts=True)
        bad = set(vals[cnt > 1].tolist())
        conflicts[cid] = {k for k in c if (k >> 20) in bad}
    edges = [(min(a, b), max(a, b)) for a, b in g.edges()]
    roots: dict[int, int] = {}
    if resolution == "none":
        kept = set(edges)
    elif resolution == "trees":
        kept = set(edges)
        for c in comps:
            cid = min(c)
            if conflicts[cid]:
                sub = g.subgraph(c)
                tree, erased = grow_trees(list(sub.edges()), conflicts[cid], set(c))
                kept -= erased
                roots.update(tree)
    elif resolution == "max_error_cut":
        a = np.array([e[0] for e in edges], np.int64)
        b = np.array([e[1] for e in edges], np.int64)
        err = np.array([g.edges[e]["err"] for e in edges], float)
        keep = max_error_cut(a, b, err)
        kept = {e for e, k in zip(edges, keep.tolist()) if k}
    else:
        raise ValueError(f"resolution: expected trees, max_error_cut or none, got {resolution!r}")
    h = nx.Graph()
    h.add_nodes_from(g.nodes())
    h.add_edges_from(kept)
    labels = {}
    for c in nx.connected_components(h):
        lab = min(c)
        for k in c:
            labels[k] = roots.get(k, lab)  # a tree is named by its root (labels.py)
    return OracleResult(g, comps, comp_of, conflicts, kept, labels)


def pair_counts(labels: dict[int, int], truth: dict[int, int]) -> tuple[int, int, int]:
    """(true positives, predicted pairs, true pairs) over pairs of features of different robots:
    predicted = same label, true = same ground-truth landmark id."""

    def pairs(groups: dict) -> int:
        tot = 0
        for members in groups.values():
            n = len(members)
            per_robot: dict[int, int] = {}
            for k in members:
                per_robot[k >> 20] = per_robot.get(k >> 20, 0) + 1
            tot += n * (n - 1) // 2 - sum(c * (c - 1) // 2 for c in per_robot.values())
        return tot

    by_label: dict[int, list[int]] = {}
    by_truth: dict[int, list[int]] = {}
    by_both: dict[tuple[int, int], list[int]] = {}
    for k, lab in labels.items():
        by_label.setdefault(lab, []).append(k)
        t = truth.get(k, -1 - k)
        by_truth.setdefault(t, []).append(k)
        by_both.setdefault((lab, t), []).append(k)
    return pairs(by_both), pairs(by_label), pairs(by_truth)


def precision_recall(labels: dict[int, int], truth: dict[int, int]) -> tuple[float, float]:
    """Pairwise precision and recall of a labelling against ground-truth landmark ids (NaN when
    nothing is predicted / nothing is true); a negative label predicts nothing."""
    tp, pred, true = pair_counts({k: (l if l >= 0 else -1 - k) for k, l in labels.items()}, truth)
    return (tp / pred if pred else float("nan")), (tp / true if true else float("nan"))


def link_precision_recall(links: set[tuple[int, int]], truth: dict[int, int], possible: int) -> tuple[float, float, int]:
    """Precision, recall and number of good links of a link set; ``possible``: good links a
    perfect matcher would make (same landmark seen by two association neighbours)."""
    good = sum(1 for a, b in links if truth.get(a, -1) == truth.get(b, -2))
    return (good / len(links) if links else float("nan")), (good / possible if possible else float("nan")), good
