"""The distributed protocol on random instances against the centralised oracle (networkx), over
the framework's router with latency, loss and switching links.

Instances: 4..30 robots (50 at the corners), random connected range graphs, descriptor noise and
matcher gates that give spurious-link rates from 0 to about 20 %. Every run checks, at every
tick, that final features whose views share a member hold the same view and that no final label
holds two features of one robot (assoc_helpers.AgreementChecker), and at the end that every
robot's components, inconsistencies, kept links and labels equal the oracle's on the pairs
whose descriptors crossed both ways (the association graph's exact condition, node.py).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from assoc_helpers import AgreementChecker, agreed_pairs, assert_consistent, check_against_oracle, spurious_rate
from agents.multi.association import oracle
from agents.multi.association.node import NodeConfig
from agents.multi.association.offline import circling_graphs, distributed_labels, random_instance, run_offline
from comms.graph import CommGraph


def edges_of(g: CommGraph) -> list[tuple[int, int]]:
    return sorted(map(tuple, g.edges.tolist()))


def oracle_recall(inst, cfg: NodeConfig, pairs) -> float:
    o = oracle.solve(oracle.association_graph(inst.desc, pairs, cfg.max_dist, cfg.ratio), cfg.resolution)
    return oracle.precision_recall(o.labels, inst.truth())[1]


@st.composite
def instances(draw):
    n = draw(st.integers(4, 30))
    m = draw(st.integers(10, min(120, max(10, 480 // n))))
    seed = draw(st.integers(0, 2**31 - 1))
    gate = draw(st.sampled_from([0.8, 1.1, 1.3, 1.45]))
    return random_instance(np.random.default_rng(seed), n, m, noise=0.1), gate


@pytest.mark.slow
@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(instances(), st.sampled_from(["trees", "max_error_cut", "none"]))
def test_distributed_equals_oracle_on_random_instances(inst_gate, resolution):
    inst, gate = inst_gate
    cfg = NodeConfig(max_dist=gate, resolution=resolution)
    check = AgreementChecker(check_labels=resolution != "none")
    run = run_offline(inst, cfg, wire=False, each_tick=check)
    assert agreed_pairs(run) == edges_of(inst.graph()) == run.exchanged_pairs()   # no loss: every edge
    assert check.withdrawals == 0                                   # nothing new: done is never withdrawn
    check_against_oracle(inst, cfg, run)
    assert spurious_rate(inst, run) <= 0.3
    if resolution != "none":
        assert_consistent(distributed_labels(run.nodes))


def test_instances_cover_spurious_rates_up_to_20_percent():
    rates = []
    for gate in (0.8, 1.45):
        inst = random_instance(np.random.default_rng(5), 10, 40, noise=0.1)
        run = run_offline(inst, NodeConfig(max_dist=gate, resolution="none"), wire=False)
        rates.append(spurious_rate(inst, run))
    assert rates[0] < 0.02 and 0.1 < rates[1] < 0.3


@pytest.mark.slow
@pytest.mark.parametrize("latency", [0, 1, 2, 3])
def test_latency_and_loss_give_the_centralised_labels(latency):
    """Latency 0..3 ticks, loss 0, 0.1, 0.3 (seeded), 4..30 robots with spurious links: labels
    equal the oracle's on every communication edge (so the recall is the centralised recall),
    all robots agree at every tick."""
    rng = np.random.default_rng(100 + latency)
    inconsistent = 0
    for x, (loss, sizes) in enumerate([(l, s) for l in (0.0, 0.1, 0.3) for s in ((4, 16), (16, 31))]):
        n = int(rng.integers(*sizes))
        inst = random_instance(np.random.default_rng(rng.integers(2**31)), n, max(10, 360 // n), noise=0.1)
        cfg = NodeConfig(max_dist=(1.1, 1.3)[x % 2], resolution=("max_error_cut", "trees")[(latency + x // 2) % 2])
        check = AgreementChecker()
        run = run_offline(inst, cfg, loss=loss, latency=latency, seed=x, max_ticks=3000, wire=False, each_tick=check)
        pairs = edges_of(inst.graph())
        assert agreed_pairs(run) == pairs == run.exchanged_pairs()
        assert loss > 0 or check.withdrawals == 0
        o = check_against_oracle(inst, cfg, run, pairs)
        labels = distributed_labels(run.nodes)
        assert abs(oracle.precision_recall(labels, inst.truth())[1] - oracle_recall(inst, cfg, pairs)) <= 0.02
        assert_consistent(labels)
        inconsistent += sum(1 for c in o.conflicts.values() if c)
    assert inconsistent > 0                                         # the resolutions had work to do


@pytest.mark.slow
@pytest.mark.parametrize("latency, loss", [(0, 0.0), (1, 0.1), (3, 0.3)])
def test_switching_graph_gives_the_centralised_labels_of_the_pairs_that_met(latency, loss):
    """Robots circling (links appear and disappear during the exchange): the association graph is
    the set of pairs whose descriptors crossed both ways; every pair in range for 2 latency + 3
    consecutive ticks is in it when nothing is lost; labels equal the oracle's on it."""
    rng = np.random.default_rng(7 + latency)
    inst = random_instance(rng, 12, 25, noise=0.1)
    period = 60
    graph_at = circling_graphs(inst, rng, 0.5, period)
    cfg = NodeConfig(max_dist=1.1, resolution="max_error_cut")
    check = AgreementChecker()
    run = run_offline(inst, cfg, loss=loss, latency=latency, seed=3, max_ticks=3000, wire=False, graph_at=graph_at,
                      min_ticks=period, each_tick=check)
    ever, long_enough, streak = set(), set(), {}
    for k in range(2 * period):
        now = set(edges_of(graph_at(k)))
        ever |= now
        streak = {e: streak.get(e, 0) + 1 for e in now}
        long_enough |= {e for e, c in streak.items() if c >= 2 * latency + 3}
    assert ever != set(edges_of(graph_at(0)))                      # the graph does switch
    pairs = run.exchanged_pairs()
    assert agreed_pairs(run) == pairs and set(pairs) <= ever
    if loss == 0:
        assert long_enough <= set(pairs)
    check_against_oracle(inst, cfg, run, pairs)
    labels = distributed_labels(run.nodes)
    assert abs(oracle.precision_recall(labels, inst.truth())[1] - oracle_recall(inst, cfg, sorted(ever))) <= 0.02


@pytest.mark.parametrize("latency", [0, 2])
def test_a_neighbour_met_later_is_associated_and_done_is_withdrawn(latency):
    """Two halves of the team apart until tick 80: each half finishes with its own labels (those of
    the oracle on its own pairs), then the robots that meet associate, re-propagate, withdraw
    done and finish with the labels of the whole graph."""
    inst = random_instance(np.random.default_rng(20), 10, 30, noise=0.1)
    g = inst.graph()
    west = inst.positions[:, 0] < np.median(inst.positions[:, 0])
    apart = CommGraph.from_edges(inst.n, [e for e in g.edges.tolist() if west[e[0]] == west[e[1]]])
    assert apart.n_components() == 2
    meet = 80
    cfg = NodeConfig(max_dist=1.1, resolution="max_error_cut")
    before = {}

    def snapshot(k, nodes):
        check(k, nodes)
        if k == meet - 1:
            before.update(distributed_labels(nodes))
            assert all(nd.done for nd in nodes), "each half is done before the halves meet"

    check = AgreementChecker()
    run = run_offline(inst, cfg, latency=latency, seed=1, graph_at=lambda k: apart if k < meet else g,
                      min_ticks=meet + 1, max_ticks=1000, wire=False, each_tick=snapshot)
    half = edges_of(apart)
    o_half = oracle.solve(oracle.association_graph(inst.desc, half, cfg.max_dist), cfg.resolution)
    assert before == o_half.labels
    check_against_oracle(inst, cfg, run, edges_of(g))
    assert distributed_labels(run.nodes) != before                  # the meeting changed labels
    assert check.withdrawals > 0
    assert max(nd.progress.done_tick for nd in run.nodes) > meet


def test_links_gone_for_good_never_give_wrong_labels():
    """Half the links vanish at tick 3, during the exchange: the robots that cannot finish wait
    and say so; every label that is final is that of the oracle on the pairs established."""
    inst = random_instance(np.random.default_rng(2), 12, 30, noise=0.1)
    g = inst.graph()
    cut = CommGraph.from_edges(inst.n, g.edges[::2])
    cfg = NodeConfig(max_dist=1.3, resolution="max_error_cut")
    check = AgreementChecker()
    run = run_offline(inst, cfg, latency=1, graph_at=lambda k: cut if k >= 3 else g, max_ticks=150, wire=False, each_tick=check)
    assert not run.completed
    waiting = [nd for nd in run.nodes if not nd.done]
    assert waiting and all(nd.waiting() for nd in waiting)
    o = oracle.solve(oracle.association_graph(inst.desc, agreed_pairs(run), cfg.max_dist), cfg.resolution)
    n_final = 0
    for nd in run.nodes:
        own = nd.own_labels()
        for r in np.flatnonzero(own.final).tolist():
            k = int(nd.keys[r])
            assert set(nd.component(r).tolist()) == {x for x, c in o.component_of.items() if c == o.component_of[k]}
            assert own.labels[r] == o.labels[k]
            n_final += 1
    assert n_final > 0


@pytest.mark.slow
def test_message_loss_costs_ticks_not_labels():
    inst = random_instance(np.random.default_rng(11), 10, 30, noise=0.1)
    cfg = NodeConfig(max_dist=1.3, resolution="trees")
    clean = run_offline(inst, cfg, latency=2)
    lossy = run_offline(inst, cfg, latency=2, loss=0.3, seed=4, max_ticks=2000)
    assert distributed_labels(lossy.nodes) == distributed_labels(clean.nodes)
    check_against_oracle(inst, cfg, lossy, edges_of(inst.graph()))
    assert lossy.ticks > clean.ticks and lossy.messages.sum() > clean.messages.sum()


@pytest.mark.parametrize("latency", [0, 2])
def test_rounds_equal_the_largest_eccentricity(latency):
    """Without loss, every pair is established at the same tick and the rows grow by one link per
    delivery: a robot's propagation rounds are the largest eccentricity of its features."""
    import networkx as nx

    inst = random_instance(np.random.default_rng(9), 16, 30, noise=0.1)
    cfg = NodeConfig(max_dist=1.1, resolution="none")
    run = run_offline(inst, cfg, latency=latency, wire=False)
    g = oracle.association_graph(inst.desc, agreed_pairs(run), cfg.max_dist)
    for nd in run.nodes:
        ecc = max(nx.eccentricity(g.subgraph(nx.node_connected_component(g, int(k)))).get(int(k)) for k in nd.keys)
        assert nd.progress.rounds == ecc


@pytest.mark.slow
def test_max_error_cut_loses_fewer_good_links_than_trees():
    from agents.multi.association.offline import distributed_links

    lost = {}
    for res in ("trees", "max_error_cut"):
        tot = 0
        for seed in range(3):
            inst = random_instance(np.random.default_rng(100 + seed), 10, 40, noise=0.1)
            run = run_offline(inst, NodeConfig(max_dist=1.3, resolution=res), wire=False)
            allv, kept, _ = distributed_links(run.nodes)
            truth = inst.truth()
            tot += sum(1 for a, b in allv - kept if truth[a] == truth[b])
        lost[res] = tot
    assert lost["max_error_cut"] < lost["trees"]


@pytest.mark.slow
@pytest.mark.parametrize("n, m, gate, resolution", [(50, 12, 1.3, "max_error_cut"), (4, 200, 1.45, "trees"),
                                                    (30, 10, 1.45, "trees"), (4, 200, 1.3, "max_error_cut")])
def test_corners_of_the_instance_range(n, m, gate, resolution):
    inst = random_instance(np.random.default_rng(n * m), n, m, noise=0.1)
    cfg = NodeConfig(max_dist=gate, resolution=resolution)
    run = run_offline(inst, cfg, wire=False, latency=1)
    check_against_oracle(inst, cfg, run, edges_of(inst.graph()))
    assert_consistent(distributed_labels(run.nodes))


def test_phases_run_forward_and_a_quiet_team_only_beacons():
    """Without news (fixed graph, no loss): a robot leaves DISCOVER once (settled is monotone),
    stays DONE once done, and once the whole team is quiet each robot sends one beacon status
    every ``hello_every`` ticks and nothing else (node.py, Quiet)."""
    from agents.multi.association.node import DISCOVER, DONE

    inst = random_instance(np.random.default_rng(3), 6, 20, noise=0.1)
    cfg = NodeConfig(max_dist=1.3, resolution="max_error_cut", hello_every=3)
    phases, sent, quiet = [], [], []

    def record(k, nodes):
        phases.append([nd.phase for nd in nodes])
        sent.append([nd.progress.messages for nd in nodes])
        quiet.append(all(nd.quiet() for nd in nodes))

    run = run_offline(inst, cfg, latency=1, min_ticks=60, wire=False, each_tick=record)
    assert run.completed and run.ticks >= 60
    phases, sent = np.array(phases), np.diff(np.array(sent), axis=0, prepend=0)
    assert (phases[0] == DISCOVER).all() and (phases[-1] == DONE).all()
    for p in phases.T:
        left = np.flatnonzero(p != DISCOVER)[0]
        assert (p[left:] != DISCOVER).all()
        assert (p[np.flatnonzero(p == DONE)[0]:] == DONE).all()
    start = max(k for k in range(len(quiet)) if not quiet[k]) + 2   # sends after every robot was quiet
    assert len(quiet) - start > 4 * cfg.hello_every
    for s in sent[start:].T:
        assert set(s.tolist()) <= {0, 1}
        assert (np.diff(np.flatnonzero(s)) == cfg.hello_every).all()
