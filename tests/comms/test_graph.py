"""Range-limited communication graph against brute force and networkx."""

from __future__ import annotations

import networkx as nx
import numpy as np
from hypothesis import given, settings, strategies as st
from hypothesis.extra.numpy import arrays

from comms.graph import CommGraph

# up to 100 robots: both the dense path (<= 64) and the k-d tree path are checked
positions = st.integers(1, 100).flatmap(
    lambda n: arrays(np.float64, (n, 3), elements=st.floats(-5, 5, allow_nan=False, width=32)))


@settings(max_examples=40, deadline=None)
@given(positions, st.floats(0.1, 6.0))
def test_disk_graph_matches_brute_force_and_networkx(pos, r):
    g = CommGraph.from_positions(pos, r)
    d = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
    expect = {(i, j) for i in range(len(pos)) for j in range(i + 1, len(pos)) if d[i, j] <= r}
    assert set(map(tuple, g.edges.tolist())) == expect
    for i in range(len(pos)):
        assert set(g.neighbours(i).tolist()) == {j for j in range(len(pos)) if j != i and d[i, j] <= r}
    G = nx.Graph()
    G.add_nodes_from(range(len(pos)))
    G.add_edges_from(expect)
    assert g.n_components() == nx.number_connected_components(G)
    assert sorted(map(sorted, map(list, g.components()))) == sorted(sorted(c) for c in nx.connected_components(G))
    if nx.is_connected(G) and len(pos) > 1:
        assert np.isclose(g.algebraic_connectivity(), nx.algebraic_connectivity(G, method="tracemin_lu", tol=1e-10), atol=1e-6)
        assert g.diameter() == nx.diameter(G)
    else:
        assert g.algebraic_connectivity() < 1e-9 or len(pos) == 1
        assert g.diameter() == float("inf") or len(pos) == 1


def test_graph_switches_as_robots_move_and_inactive_agents_drop_out():
    pos = np.array([[0.0, 0, 0], [1.0, 0, 0], [2.5, 0, 0]])
    assert CommGraph.from_positions(pos, 1.2).n_components() == 2
    pos[2, 0] = 2.0
    g = CommGraph.from_positions(pos, 1.2)
    assert g.is_connected() and g.diameter() == 2
    g2 = CommGraph.from_positions(pos, 1.2, active=np.array([True, False, True]))
    assert len(g2.edges) == 0
    assert isinstance(g.to_networkx(), nx.Graph)


def test_dense_and_tree_paths_agree_on_either_side_of_the_switch():
    from comms import graph as graph_module

    rng = np.random.default_rng(3)
    for n in (graph_module._DENSE_MAX, graph_module._DENSE_MAX + 1, 150):
        pos = rng.uniform(-4, 4, (n, 3))
        d = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
        expect = sorted((i, j) for i in range(n) for j in range(i + 1, n) if d[i, j] <= 2.0)
        assert CommGraph.from_positions(pos, 2.0).edges.tolist() == [list(e) for e in expect]
