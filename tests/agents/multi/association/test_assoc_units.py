"""Units of the association package against independent references (networkx, brute force)."""

from __future__ import annotations

import networkx as nx
import numpy as np
from hypothesis import given, settings, strategies as st

from agents.multi.association.detection import conflicting
from agents.multi.association.labels import feature_of, make_keys, robot_of
from agents.multi.association.matching import local_links
from agents.multi.association.max_error_cut import max_error_cut, pieces
from agents.multi.association.propagation import Rows, UpdateLog
from agents.multi.association.views import Confirmations, ReportStore, make_view, resolve

PROP = settings(max_examples=25, deadline=None)


def test_keys_roundtrip():
    k = make_keys(7, 5)
    assert robot_of(k).tolist() == [7] * 5 and feature_of(k).tolist() == list(range(5))


@PROP
@given(st.integers(0, 10_000), st.integers(1, 30), st.integers(1, 30))
def test_matching_is_symmetric_and_mutual(seed, m1, m2):
    rng = np.random.default_rng(seed)
    d1 = rng.standard_normal((m1, 8)).astype(np.float32)
    d2 = np.concatenate([d1[: m1 // 2] + 0.05 * rng.standard_normal((m1 // 2, 8)), rng.standard_normal((m2, 8))]).astype(np.float32)[:m2]
    a = local_links(2, d1, 5, d2, max_dist=1.5, ratio=0.9)
    b = local_links(5, d2, 2, d1, max_dist=1.5, ratio=0.9)
    assert np.array_equal(a.matrix(m1, m2), b.matrix(m2, m1).T)          # A_ij = A_ji^T, bit for bit
    assert np.array_equal(a.err[np.lexsort((a.theirs, a.mine))], a.err)  # sorted by own feature
    D = np.linalg.norm(d1[:, None].astype(float) - d2[None].astype(float), axis=2)
    for r, s, e in zip(a.mine, a.theirs, a.err):                          # mutual nearest neighbours
        assert D[r].argmin() == s and D[:, s].argmin() == r and abs(D[r, s] - e) < 1e-5 and e < 1.5


def _random_feature_graph(rng, n_rob, m, p):
    keys = [make_keys(i, m) for i in range(n_rob)]
    edges = []
    for i in range(n_rob):
        for j in range(i + 1, n_rob):
            for r in range(m):
                for s in range(m):
                    if rng.random() < p:
                        edges.append((int(keys[i][r]), int(keys[j][s]), float(rng.random())))
    return keys, edges


def _links_by_robot(keys, edges):
    """Per robot i, per robot j: (mine, theirs) feature indices of the links A_ij."""
    links = {i: {} for i in range(len(keys))}
    for a, b, _ in edges:
        for x, y in ((a, b), (b, a)):
            i, j = x >> 20, y >> 20
            mi, th = links[i].setdefault(j, ([], []))
            mi.append(x & 0xFFFFF), th.append(y & 0xFFFFF)
    return {i: {j: (np.array(v[0]), np.array(v[1])) for j, v in d.items()} for i, d in links.items()}


@PROP
@given(st.integers(0, 10_000), st.integers(2, 5), st.integers(1, 6), st.floats(0.0, 0.3), st.integers(0, 10_000))
def test_rows_converge_to_the_components_whatever_the_delivery(seed, n_rob, m, p, order_seed):
    """Asynchronous rows: links established at random times, row entries delivered in random
    order, late, duplicated; once everything is delivered every row is its component (networkx)
    and detection finds exactly the robots with two features in it."""
    rng = np.random.default_rng(seed)
    keys, edges = _random_feature_graph(rng, n_rob, m, p)
    g = nx.Graph()
    g.add_nodes_from(np.concatenate(keys).tolist())
    g.add_edges_from((a, b) for a, b, _ in edges)
    links = _links_by_robot(keys, edges)
    rows = [Rows(keys[i]) for i in range(n_rob)]
    sched = np.random.default_rng(order_seed)
    queue = []                                       # (receiver, sender, feats, keys) in flight
    pending = [(i, j) for i in range(n_rob) for j in links[i]]
    sched.shuffle(pending)
    while pending or queue:
        if pending and (not queue or sched.random() < 0.3):      # a pair established at one end
            i, j = pending.pop()
            new = rows[i].add_links(j, *links[i][j])
        else:
            x = int(sched.integers(len(queue)))
            r, j, f, k = queue[x] if sched.random() < 0.2 else queue.pop(x)   # sometimes a duplicate
            i, new = r, rows[r].receive(j, f, k)
        if new:
            f = np.array([e[0] for e in new]); k = np.array([e[1] for e in new])
            queue += [(r, i, f, k) for r in range(n_rob) if r != i]
    for i in range(n_rob):
        for r in range(m):
            k = int(keys[i][r])
            comp = nx.node_connected_component(g, k)
            assert set(rows[i].members(r).tolist()) == comp
            rob = [x >> 20 for x in comp]
            assert set(conflicting(rows[i].members(r)).tolist()) == {x for x in comp if rob.count(x >> 20) > 1}


def test_update_log_versions_filters_and_what_was_sent_by_when():
    log = UpdateLog()
    log.append_rows([(0, 11), (2, 12)])
    assert log.close() and not log.close()              # one version per tick with news
    assert log.broadcast(tick=5) == (0, 1)
    log.append_rows([(1, 13)])
    log.append_report(42, size=3)
    log.append_report(42, size=3)                       # as long as the one logged: not again
    log.close()
    assert log.broadcast(tick=7) == (1, 2)
    f, k, reps = log.entries(0, 2, feats=np.array([True, False, True]))
    assert f.tolist() == [0, 2] and k.tolist() == [11, 12] and reps == [42] and log.batches[1][1] == [42]
    assert log.expected(3, 4) == 0 and log.expected(3, 6) == 1 and log.expected(3, 9) == 2
    log.catch_up(3, tick=8)
    assert log.last_catch_up(3) == 8 and log.last_catch_up(4) == -1


def _view_data(rng, n_rob, m, p):
    keys, edges = _random_feature_graph(rng, n_rob, m, p)
    g = nx.Graph()
    g.add_nodes_from(np.concatenate(keys).tolist())
    g.add_edges_from((a, b, {"err": e}) for a, b, e in edges)
    rep = ReportStore()
    for x in g.nodes:
        nb = sorted(g.neighbors(x))
        rep.hold(x, np.array(nb, np.int64), np.array([g.edges[x, y]["err"] for y in nb]))
    return g, rep


@PROP
@given(st.integers(0, 10_000), st.integers(2, 5), st.integers(2, 6), st.floats(0.05, 0.4), st.sampled_from(["trees", "max_error_cut"]))
def test_resolving_each_view_equals_the_oracle_on_the_whole_graph(seed, n_rob, m, p, resolution):
    from agents.multi.association import oracle

    g, rep = _view_data(np.random.default_rng(seed), n_rob, m, p)
    o = oracle.solve(g, resolution)
    for c in nx.connected_components(g):
        v = make_view(np.array(sorted(c), np.int64), rep, needs_links=True)
        assert v.complete and v.inconsistent == bool(o.conflicts[min(c)])
        res = resolve(v, rep, resolution)
        assert res.labels == {k: o.labels[k] for k in c}
        erased = {(min(e), max(e)) for e in g.subgraph(c).edges()} - o.kept
        assert res.erased == erased
        for piece in set(res.labels.values()):                 # each label: one feature per robot
            rr = [x >> 20 for x, l in res.labels.items() if l == piece]
            assert len(rr) == len(set(rr))


def test_a_view_is_complete_only_with_every_report_and_closed_links():
    k0, k1, k2 = make_keys(0, 2), make_keys(1, 1), make_keys(2, 1)
    members = np.sort(np.array([k0[0], k0[1], k1[0], k2[0]]))      # two features of robot 0: inconsistent
    rep = ReportStore()
    rep.hold(int(k0[0]), np.array([k1[0]]), np.array([0.1]))
    rep.hold(int(k1[0]), np.array([k0[0], k2[0]]), np.array([0.1, 0.9]))
    rep.hold(int(k2[0]), np.array([k1[0], k0[1]]), np.array([0.9, 0.2]))
    assert not make_view(members, rep, True).complete                # k0[1]'s report missing
    assert make_view(members, rep, False).complete                   # resolution none: no links needed
    rep.hold(int(k0[1]), np.array([k2[0]]), np.array([0.2]))
    v = make_view(members, rep, True)
    assert v.complete and v.digest != make_view(members, rep, False).digest
    assert resolve(v, rep, "max_error_cut").erased == {(int(k1[0]), int(k2[0]))}
    assert not rep.hold(int(k1[0]), np.array([k0[0]]), np.array([0.1]))   # a shorter report is older
    rep.hold(int(k0[1]), np.array([k2[0], make_keys(3, 1)[0]]), np.array([0.2, 0.5]))
    v2 = make_view(members, rep, True)
    assert not v2.complete and v2.digest == 0                        # a link leaves the component


def test_confirmations_complete_from_own_marks_and_neighbour_bits():
    members = np.array([3, 5, 8, 9], np.int64)
    v = make_view(members, ReportStore(), False)
    c = Confirmations()
    assert c.track({v.digest: v}) == [v.digest]
    c.mark(v.digest, np.array([0]))
    c.merge(v.digest, np.packbits(np.array([0, 1, 0, 0], bool)))
    c.merge(12345, None)                                             # another view: ignored
    assert not c.full(v.digest)
    c.merge(v.digest, np.packbits(np.array([0, 0, 1, 1], bool)))
    assert c.full(v.digest) and c.grew
    assert c.track({}) == [] and not c.full(v.digest)                # the view changed: start afresh


def test_grown_trees_hold_one_feature_per_robot():
    from agents.multi.association.trees import grow_trees

    for seed in range(20):
        g, _ = _view_data(np.random.default_rng(seed), 4, 5, 0.25)
        for c in nx.connected_components(g):
            rob = [x >> 20 for x in c]
            roots = {x for x in c if rob.count(x >> 20) > 1}
            if not roots:
                continue
            tree, erased = grow_trees(list(g.subgraph(c).edges()), roots, set(c))
            h = g.subgraph(c).copy()
            h.remove_edges_from(erased)
            for piece in nx.connected_components(h):
                rr = [x >> 20 for x in piece]
                assert len(rr) == len(set(rr)) and len({tree[x] for x in piece}) == 1


@PROP
@given(st.integers(0, 10_000), st.integers(2, 6), st.integers(1, 6), st.floats(0.0, 0.5))
def test_max_error_cut_is_consistent_and_minimal(seed, n_rob, m, p):
    rng = np.random.default_rng(seed)
    keys, edges = _random_feature_graph(rng, n_rob, m, p)
    if not edges:
        return
    a = np.array([e[0] for e in edges]); b = np.array([e[1] for e in edges]); err = np.array([e[2] for e in edges])
    kept = max_error_cut(a, b, err)
    lab = pieces(np.concatenate(keys), a[kept], b[kept])
    by = {}
    for k, l in lab.items():
        assert (l, k >> 20) not in by, "a piece holds two features of one robot"
        by[(l, k >> 20)] = k
    # every erased link joins two pieces whose union would be inconsistent (nothing cut in vain)
    for l in np.flatnonzero(~kept):
        la, lb = lab[int(a[l])], lab[int(b[l])]
        assert la != lb
        ra = {k >> 20 for k, x in lab.items() if x == la}
        rb = {k >> 20 for k, x in lab.items() if x == lb}
        assert ra & rb
    # a consistent component keeps every link
    g = nx.Graph(); g.add_edges_from(zip(a.tolist(), b.tolist()))
    for c in nx.connected_components(g):
        rr = [x >> 20 for x in c]
        if len(rr) == len(set(rr)):
            idx = [l for l in range(len(a)) if int(a[l]) in c]
            assert kept[idx].all()


def test_max_error_cut_erases_the_largest_error_link_of_a_conflict_path():
    # robot 0 features 0, 1 joined through robot 1 and robot 2: 0a -(0.1)- 1a -(0.9)- 2a -(0.2)- 0b
    k0, k1, k2 = make_keys(0, 2), make_keys(1, 1), make_keys(2, 1)
    a = np.array([k0[0], k1[0], k2[0]]); b = np.array([k1[0], k2[0], k0[1]]); e = np.array([0.1, 0.9, 0.2])
    assert max_error_cut(a, b, e).tolist() == [True, False, True]
