"""Helpers: run the distributed protocol on an instance, compare it with the oracle, check the
agreement invariant at every tick."""

from __future__ import annotations

import numpy as np

from agents.multi.association import oracle
from agents.multi.association.detection import conflicting
from agents.multi.association.node import AssociationNode, NodeConfig
from agents.multi.association.offline import Instance, distributed_labels, distributed_links


def agreed_pairs(run) -> list[tuple[int, int]]:
    """Association-neighbour pairs established at both ends."""
    pairs = set()
    for nd in run.nodes:
        for j in nd.peers:
            if nd.robot in run.nodes[j].peers:
                pairs.add((min(nd.robot, j), max(nd.robot, j)))
    return sorted(pairs)


def check_against_oracle(inst: Instance, cfg: NodeConfig, run, pairs=None) -> oracle.OracleResult:
    """The run completed; every robot's components, inconsistencies, links, kept links and labels
    equal those of the centralised oracle on ``pairs`` (default: the pairs established)."""
    assert run.completed, f"protocol did not finish in {run.ticks} ticks"
    pairs = agreed_pairs(run) if pairs is None else pairs
    g = oracle.association_graph(inst.desc, pairs, cfg.max_dist, cfg.ratio)
    o = oracle.solve(g, cfg.resolution)
    members_of: dict[int, set[int]] = {}
    for k, c in o.component_of.items():
        members_of.setdefault(c, set()).add(k)
    for nd in run.nodes:
        assert nd.done and nd.final.all()
        for r, k in enumerate(nd.keys.tolist()):
            comp = nd.component(r)
            cid = o.component_of[k]
            assert set(comp.tolist()) == members_of[cid], f"robot {nd.robot} feature {r}: component differs from the oracle"
            assert set(conflicting(comp).tolist()) == o.conflicts[cid], f"robot {nd.robot} feature {r}: inconsistencies differ"
    allv, kept, _ = distributed_links(run.nodes)
    assert allv == {(min(a, b), max(a, b)) for a, b in g.edges()}
    assert kept == o.kept
    labels = distributed_labels(run.nodes)
    assert labels == o.labels
    for x, y in kept:                                   # both ends of a kept link share the label
        assert labels[x] == labels[y]
    return o


def assert_consistent(labels: dict[int, int]) -> None:
    """No label holds two features of one robot."""
    seen = set()
    for k, lab in labels.items():
        if lab < 0:
            continue
        key = (lab, int(k) >> 20)
        assert key not in seen, f"label {lab} holds two features of robot {int(k) >> 20}"
        seen.add(key)


class AgreementChecker:
    """``each_tick`` callback of run_offline: at every tick, final features whose views share a
    member hold the same view, their labels agree (the feature a label is named after carries
    it), and no final label holds two features of one robot (views.py). Counts withdrawals."""

    def __init__(self, check_labels: bool = True) -> None:
        self.check_labels = check_labels
        self.ticks = 0
        self.finals_seen = 0
        self.withdrawals = 0
        self._done: dict[int, bool] = {}

    def __call__(self, k: int, nodes: list[AssociationNode]) -> None:
        self.ticks += 1
        view_of: dict[int, int] = {}          # final key -> digest
        members: dict[int, np.ndarray] = {}
        label: dict[int, int] = {}
        for nd in nodes:
            was = self._done.get(nd.robot, False)
            self.withdrawals += was and not nd.done
            self._done[nd.robot] = nd.done
            own = nd.own_labels()
            for r in np.flatnonzero(own.final).tolist():
                key = int(nd.keys[r])
                v = nd.views[r]
                view_of[key], members[key], label[key] = v.digest, v.members, int(own.labels[r])
        self.finals_seen += len(view_of)
        for key, d in view_of.items():
            for y in members[key].tolist():
                if y in view_of:
                    assert view_of[y] == d, f"tick {k}: final features {key} and {y} hold different views"
        if self.check_labels:
            assert_consistent(label)
            for key, lab in label.items():
                if lab in label:
                    assert label[lab] == lab, f"tick {k}: label {lab} is not carried by its own feature"


def spurious_rate(inst: Instance, run) -> float:
    allv, _, _ = distributed_links(run.nodes)
    truth = inst.truth()
    return sum(truth[a] != truth[b] for a, b in allv) / max(1, len(allv))
