"""The point-cloud scene of a large swarm: one cloud per group, edges thinned, nothing per robot."""

from __future__ import annotations

import numpy as np

from swarm import config
from swarm.runtime.tick import Simulation
from swarm.viz.geometry import edge_states
from swarm.viz.live import LiveViewer
from swarm.viz.scene import EDGES_MAX, POINTS_ABOVE, every_kth, thinned_edge_states

from viz_support import free_port


def test_thinned_edge_states_are_the_full_states_of_every_kth_pair():
    rng = np.random.default_rng(0)
    n = 3000
    i = rng.integers(0, n, 20000)
    j = rng.integers(0, n, 20000)
    keep = i < j
    edges = np.unique(np.stack([i[keep], j[keep]], 1), axis=0)
    sent = edges[rng.random(len(edges)) < 0.7]
    lost = rng.random(len(sent)) < 0.2
    delivered = np.concatenate([sent[~lost], sent[~lost][:, ::-1]])  # both ways, as the router reports
    dropped = np.concatenate([sent[lost][:, ::-1], [[5, 2999]]])       # and a unicast out of range
    full = edge_states(edges, delivered, dropped)
    thin = thinned_edge_states(edges, delivered, dropped, 1000)
    state_of = {tuple(p): s for s, pairs in full.items() for p in pairs.tolist()}
    drawn = every_kth(edges, 1000)
    assert len(drawn) <= 1000 and sum(len(thin[s]) for s in ("delivered", "idle")) + \
        sum(state_of[tuple(p)] == "dropped" for p in drawn.tolist()) == len(drawn)
    for s in ("delivered", "idle"):
        assert len(thin[s]) and all(state_of[tuple(p)] == s for p in thin[s].tolist())
    assert len(thin["dropped"]) <= 1000 and all(state_of[tuple(p)] == "dropped" for p in thin["dropped"].tolist())


def test_a_swarm_of_thousands_is_drawn_as_a_point_cloud_with_thinned_edges():
    n = POINTS_ABOVE + 500
    h = 86.6 * (n / 10000) ** 0.5
    sc = config.load("swarm_10k", [f"agents[0].count={n}", "sim.steps=3", "metrics=[]", "goal={}", "comms.loss=0.2",
                                   f"agents[0].init.random.low=[{-h},{-h},-3.1]", f"agents[0].init.random.high=[{h},{h},3.1]"])
    v = LiveViewer(port=free_port(), options={"speed": 0})
    sim = Simulation(sc, observers=[v])
    sim.reset()
    try:
        r = sim.step()
        r = sim.step()  # messages sent at step 0 are delivered (and some dropped) on step 1's links
        fr = v._frame(r)
        v.scene.draw(fr, selected=7)
        sv = v.scene
        assert sv.points and sv.names == [] and sv.frames == {} and sv.frustums == {}
        cloud = sv.bodies[0]
        np.testing.assert_allclose(cloud.points, sim.world.positions().astype(np.float32))
        assert len(r.graph.edges) > EDGES_MAX  # thinned: fewer drawn than the graph has
        for state in ("delivered", "dropped"):  # every robot broadcasts: no idle edge
            h = sv.graph[state]
            assert h.visible and 0 < len(h.points) <= EDGES_MAX
        assert not sv.graph["idle"].visible
        np.testing.assert_allclose(sv.marker.position[:2], sim.world.positions()[7, :2])
        assert fr.info[7] == r.decisions[7].info  # one agent's info, read on its own
    finally:
        sim.close("completed")
