"""Association and map-merging metrics that cannot hide a failure, against brute force."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import given, settings, strategies as st

from swarm.metrics.association import ceiling_pairs, pair_counts, pair_scores, sighting_groups


def test_precision_is_nan_when_nothing_is_predicted():
    ids = [np.array([1, 2, 3]), np.array([2, 3, 4])]
    nothing = [np.array([-1, -1, -1]), np.array([-1, -1, -1])]        # no final label
    p, r = pair_scores(nothing, ids)
    assert np.isnan(p) and r == 0.0
    singletons = [np.array([0, 1, 2]), np.array([1 << 20, (1 << 20) + 1, (1 << 20) + 2])]
    p, r = pair_scores(singletons, ids)
    assert np.isnan(p) and r == 0.0


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000), st.integers(2, 5), st.integers(1, 6))
def test_pair_counts_equal_brute_force(seed, n_rob, m):
    rng = np.random.default_rng(seed)
    ids = [rng.integers(0, 6, m) for _ in range(n_rob)]
    labels = [np.where(rng.random(m) < 0.3, -1, rng.integers(0, 4, m)) for _ in range(n_rob)]
    feats = [(r, f) for r in range(n_rob) for f in range(m)]
    tp = pred = true = 0
    for (r1, f1), (r2, f2) in itertools.combinations(feats, 2):
        if r1 == r2:
            continue
        same_l = labels[r1][f1] >= 0 and labels[r1][f1] == labels[r2][f2]
        same_t = ids[r1][f1] == ids[r2][f2]
        pred += same_l
        true += same_t
        tp += same_l and same_t
    assert pair_counts(labels, ids) == (tp, pred, true)


def test_ceiling_counts_the_pairs_a_path_of_robots_seeing_the_landmark_allows():
    ids = [np.array([7]), np.array([7]), np.array([8]), np.array([7])]
    # 0-1 in range, 1-2 in range (2 does not see 7), 2-3 in range: 3 is cut off from 0 and 1 for landmark 7
    edges = {(0, 1), (1, 2), (2, 3)}
    assert ceiling_pairs(ids, [1, 1, 1, 1], edges) == 1
    assert ceiling_pairs(ids, [1, 1, 1, 1], edges | {(1, 3)}) == 3
    assert sighting_groups([0, 1, 3], edges) == [[0, 1], [3]]


def test_recall_against_the_ceiling_stays_below_one_when_wrong_links_join_the_right_features():
    from types import SimpleNamespace

    from swarm.metrics.association import assoc_recall, assoc_recall_graph

    ids = [np.array([7, 1]), np.array([7, 2]), np.array([3, 2]), np.array([7, 3])]
    # 0-1 and 2-3 in range only: robot 3's view of landmark 7 cannot be joined to 0's and 1's ...
    graph = SimpleNamespace(edges=np.array([[0, 1], [1, 2], [2, 3]]))
    key = lambda r, f: (r << 20) | f                                        # noqa: E731
    # ... but wrong links (1:2 - 2:2 right, 2:0 - 3:1 right, 2:2 - 3:0 wrong) put all four 7s under one label
    lab = [[key(0, 0), -1], [key(0, 0), key(1, 1)], [key(3, 1), key(1, 1)], [key(0, 0), key(3, 1)]]
    info = [{"labels": np.array(l, float)} for l in lab]
    from swarm.config import load
    from swarm.metrics import MetricContext

    ctx = MetricContext(k=0, world=None, graph=graph, decisions=[SimpleNamespace(info=i) for i in info],
                        truths=[{"camera": {"ids": x}} for x in ids], scenario=load("data_association", ["agents[0].count=4"]),
                        links=None, scratch={}, active=None)
    assert assoc_recall(ctx) == 1.0
    assert assoc_recall_graph(ctx) == 1.0          # 0-1 (landmark 7) and 1-2 (landmark 2): both allowed, both found
    lab[3][0] = -1                                  # robot 3's 7 not associated: still 1 against the ceiling
    ctx.k, ctx.scratch = 1, {}
    ctx.decisions = [SimpleNamespace(info={"labels": np.array(l, float)}) for l in lab]
    assert assoc_recall_graph(ctx) == 1.0 and assoc_recall(ctx) < 1.0
