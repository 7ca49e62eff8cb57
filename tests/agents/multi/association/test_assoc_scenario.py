"""The data_association scenario through the framework: both executors, metrics, discovery."""

from __future__ import annotations

import numpy as np
import pytest

from swarm.config import ConfigError, load
from swarm.runtime.tick import Simulation
from swarm_factories import run_scenario


def _run(executor: str, overrides=(), keep=None):
    sc = load("data_association", ["sim.steps=30", "agents[0].count=5", f"sim.executor={executor}", *overrides])
    sim = Simulation(sc)
    sim.reset()
    out = []
    try:
        for _ in range(sc.sim.steps):
            r = sim.step()
            out.append(r)
        if keep is not None:
            keep.extend(b.node for b in sim.executor.behaviours)
    finally:
        sim.close()
    return out


def test_scenario_robots_detect_exactly_the_oracle_inconsistencies():
    from types import SimpleNamespace

    from assoc_helpers import check_against_oracle
    from agents.multi.association.node import NodeConfig

    nodes: list = []
    _run("inprocess", ["agents[0].params.max_dist=1.2", "agents[0].params.ratio=1.0"], keep=nodes)
    inst = SimpleNamespace(desc=[nd.desc for nd in nodes])
    run = SimpleNamespace(nodes=nodes, completed=all(nd.done for nd in nodes), ticks=30)
    o = check_against_oracle(inst, NodeConfig(max_dist=1.2, ratio=1.0, resolution="max_error_cut"), run)
    assert any(o.conflicts.values())                                # the matcher did make mistakes here


@pytest.mark.slow
def test_inprocess_and_processes_give_identical_labels_and_metrics():
    net = ["sim.steps=40", "comms.latency=1", "comms.loss=0.3"]     # retransmissions, addressed catch-ups
    a = _run("inprocess", net)
    b = _run("processes", net)
    la = np.stack([d.info["labels"] for d in a[-1].decisions])
    lb = np.stack([d.info["labels"] for d in b[-1].decisions])
    assert np.array_equal(la, lb, equal_nan=True)
    assert [r.metrics for r in a] == [r.metrics for r in b] or all(
        np.allclose(list(x.metrics.values()), list(y.metrics.values()), equal_nan=True) for x, y in zip(a, b))
    for key in ("inconsistent", "kept", "links", "round"):
        assert [d.info[key] for d in a[-1].decisions] == [d.info[key] for d in b[-1].decisions]
    fin = a[-1].metrics
    assert fin["assoc_done"] == 1.0 and fin["assoc_consistent"] == 1.0
    assert fin["assoc_precision"] > 0.8 and fin["assoc_recall"] > 0.6


def test_labels_are_shared_across_robots_and_match_truth_mostly():
    res = _run("inprocess", ["agents[0].params.resolution=trees"])
    last = res[-1]
    ids = [t["camera"]["ids"] for t in res[0].truths]
    labels = [d.info["labels"][~np.isnan(d.info["labels"])] for d in last.decisions]
    agree = total = 0
    for i in range(len(ids)):
        for j in range(i + 1, len(ids)):
            common = np.intersect1d(ids[i][: len(labels[i])], ids[j][: len(labels[j])])
            for t in common:
                li = labels[i][np.flatnonzero(ids[i] == t)[0]]
                lj = labels[j][np.flatnonzero(ids[j] == t)[0]]
                total += 1
                agree += li == lj
    assert total > 20 and agree / total > 0.5


def test_bad_params_name_the_field():
    with pytest.raises(ConfigError, match=r"agents\[0\]\.params\.resolution"):
        load("data_association", ["agents[0].params.resolution=kruskal"])
    with pytest.raises(ConfigError, match=r"agents\[0\]\.params\.max_dist"):
        load("data_association", ["agents[0].params.max_dist=-1"])


def test_package_is_discovered():
    from swarm.registry import IMPORT_ERRORS, behaviours

    assert "data_association" in behaviours()
    assert not {k: v for k, v in IMPORT_ERRORS.items() if "association" in k or "map_merging" in k}


OPENCV = ["agents[0].params.features=opencv", "agents[0].sensors.camera.render=true", "agents[0].params.max_dist=150",
          "agents[0].params.ratio=0.8", "agents[0].params.max_features=120", "agents[0].count=3",
          "agents[0].init.poses=[[-1.0, 0.0, 1.57], [0.0, 0.2, 1.4], [1.0, 0.0, 1.7]]", "agents[0].init.random=null",
          "metrics=[assoc_done, assoc_consistent, assoc_precision_3d, assoc_recall_3d]", "goal={assoc_precision_3d: '>= 0.95'}"]


def test_opencv_features_on_rendered_images_associate_the_same_3d_points():
    res = _run("inprocess", ["sim.steps=11", *OPENCV])
    fin = res[-1].metrics
    assert fin["assoc_done"] == 1.0 and fin["assoc_consistent"] == 1.0
    assert sum(d.info["links"] for d in res[-1].decisions) > 20
    assert fin["assoc_precision_3d"] > 0.9 and fin["assoc_recall_3d"] > 0.1


def _final_metrics(overrides=()) -> dict:
    return run_scenario("data_association", overrides)[1][-1].metrics


@pytest.mark.slow
def test_latency_and_loss_keep_the_nominal_recall():
    """The shipped scenario at latency 1 and at loss 0.3 finishes within its 40 steps with the
    recall of the latency-0, loss-0 run (within 0.05)."""
    nominal = _final_metrics()
    assert nominal["assoc_done"] == 1.0 and nominal["assoc_recall_graph"] == 1.0
    for o in ("comms.latency=1", "comms.loss=0.3"):
        m = _final_metrics([o])
        assert m["assoc_done"] == 1.0 and m["assoc_consistent"] == 1.0, o
        assert abs(m["assoc_recall"] - nominal["assoc_recall"]) <= 0.05, o
        assert m["assoc_peers"] == nominal["assoc_peers"] and m["assoc_msgs"] > nominal["assoc_msgs"], o


def test_precision_is_undefined_when_nothing_is_associated():
    m = _final_metrics(["agents[0].params.max_dist=0.01", "agents[0].count=4", "sim.steps=20"])
    assert m["assoc_done"] == 1.0 and m["assoc_pairs"] == 0
    assert np.isnan(m["assoc_precision"]) and m["assoc_recall"] == 0 and m["assoc_recall_graph"] == 0


def test_moving_robots_associate_the_neighbours_they_meet():
    """Robots driving circles at latency 1: links appear during the protocol; the robots that meet
    later associate, done is withdrawn and comes back, and the final labels are those of the
    oracle on the pairs that exchanged descriptors."""
    from types import SimpleNamespace

    from assoc_helpers import agreed_pairs, check_against_oracle
    from agents.multi.association.node import NodeConfig

    sc = load("data_association", ["agents[0].params.v=0.3", "agents[0].params.w=0.4", "sim.steps=220",
                                   "agents[0].count=6", "comms.latency=1"])
    sim = Simulation(sc)
    sim.reset()
    withdrawn, done, first_graph, edges = 0, None, None, set()
    try:
        for _ in range(sc.sim.steps):
            r = sim.step()
            first_graph = first_graph if first_graph is not None else set(map(tuple, r.graph.edges.tolist()))
            edges |= set(map(tuple, r.graph.edges.tolist()))
            now = np.array([d.info["done"] for d in r.decisions])
            withdrawn += 0 if done is None else int(np.sum((done == 1) & (now == 0)))  # info["done"] 1 -> 0
            done = now
            for d in r.decisions:  # what a layer stacked on the robot reads (Decision.products)
                own = d.products
                assert np.array_equal(own["labels"], d.info["labels"][: len(own["labels"])]) and own["done"] == bool(d.info["done"])
                assert np.all((own["labels"] >= 0) == own["final"])
        nodes = [b.node for b in sim.executor.behaviours]
    finally:
        sim.close()
    assert edges != first_graph
    assert withdrawn > 0
    assert r.metrics["assoc_done"] == 1.0 and r.metrics["assoc_consistent"] == 1.0
    run = SimpleNamespace(nodes=nodes, completed=True, ticks=sc.sim.steps)
    pairs = agreed_pairs(run)
    assert set(pairs) <= edges and len(pairs) > len(first_graph)
    p = sc.agents[0].params
    check_against_oracle(SimpleNamespace(desc=[nd.desc for nd in nodes]),
                         NodeConfig(max_dist=p["max_dist"], ratio=p["ratio"], resolution=p["resolution"]), run)
