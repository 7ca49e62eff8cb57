"""Composed behaviours (agents.compose): routing by message type, earlier layers' products in the
same step, one owner of the action, phases switched by the robot's own conditions, and the same
bits on every executor."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

import compose_behaviours  # noqa: F401 - registers t_counter, t_reader, t_phased
from agents.compose import Stack
from agents.events import PHASE
from swarm import config
from swarm.runtime import Simulation
from swarm_factories import composed_raw, run_raw


def _raw(behaviour, params=None, n=3, steps=8):
    return {"name": "tiny_stack", "seed": 1, "sim": {"dt": 0.1, "steps": steps}, "comms": {"range": 10.0},
            "agents": [{"group": "robot", "count": n, "behaviour": behaviour, "params": params or {},
                        "body": {"kind": "unicycle"},
                        "init": {"poses": [[float(i), 0.0, 0.0] for i in range(n)]}}]}


def _run(raw, executor="inprocess"):
    return run_raw(raw, executor)[1]


def _digest(results) -> str:
    h = hashlib.sha256()
    for r in results:
        for x in (*r.world.states, *r.actions):
            h.update(np.ascontiguousarray(x, float).tobytes())
    return h.hexdigest()


def test_a_list_routes_messages_by_type_and_passes_products_down_in_the_same_step():
    res = _run(_raw(["t_counter", "t_reader"], {"t_reader": {"gain": 0.02}}))
    for r in res:
        for d in r.decisions:
            # the reader saw this step's total of the counter (products, not last step's)
            assert d.info["t_reader.upstream_total"] == d.info["t_counter.total"]
            assert d.action[1] == pytest.approx(0.02 * d.info["t_counter.total"])  # the last layer owns the action
            assert d.action[0] == 0.0
    # from step 1 on each robot hears its 2 neighbours: 2 CountMsg to the counter, 2 PingMsg to the
    # reader, and the 2 OtherMsg nobody declared are dropped and counted
    last = res[-1].decisions[0]
    assert last.info["t_counter.total"] == 2 * (len(res) - 1)
    assert last.info["unrouted"] == 2 and last.info["phase"] == 0
    assert len(res[-1].decisions[0].outbox) == 3


def test_layers_get_their_own_generators_from_the_agents():
    res = _run(_raw(["t_counter", "t_reader"]), "inprocess")
    draws = [d.info["t_counter.draw"] for d in res[0].decisions]
    alone = [d.info["draw"] for d in _run(_raw("t_counter"))[0].decisions]
    assert len(set(draws)) == 3 and set(draws).isdisjoint(alone)  # a child of the agent's generator, not the generator


def test_a_named_composite_switches_phase_on_its_own_condition_and_idles_inactive_layers():
    res = _run(_raw("t_phased", {"after": 4}, steps=6))
    phases = [d.info["phase"] for r in res for d in r.decisions[:1]]
    totals = [r.decisions[0].info["t_counter.total"] for r in res]
    switch = next(k for k, t in enumerate(totals) if t >= 4)
    assert phases == [0] * (switch + 1) + [1] * (len(res) - switch - 1)
    said = [PHASE.fields(e) for r in res for a, e in r.events if a == "robot_0" and PHASE.matches(e)]
    assert said == [{"old": "count", "new": "read", "k": switch}]
    first_read = res[switch + 1].decisions[0]
    assert first_read.info["t_reader.steps"] == 1  # the reader did not step while its phase had not come
    assert "t_reader.steps" not in res[switch].decisions[0].info
    assert np.array_equal(res[switch].decisions[0].action, [0.1, 0.0])  # the counter owned the action


def test_composition_gives_the_same_bits_in_process_and_in_processes():
    raw = _raw(["t_counter", "t_reader"], n=3, steps=6)
    assert _digest(_run(raw)) == _digest(_run(raw, "processes"))
    raw = _raw("t_phased", n=3, steps=6)
    assert _digest(_run(raw)) == _digest(_run(raw, "processes"))


@pytest.mark.slow
def test_association_composed_with_a_consumer_of_its_labels():
    """[data_association, epipole_consensus]: consensus pairs neighbours' features by the
    association's final global labels (no pairwise matching of its own), so it has no link before
    the association has final labels, and aligns the headings after."""
    raw = composed_raw(steps=50)
    res = _run(raw)
    for r in res:  # a robot links only once it has final labels
        assert all(d.info["epipole_consensus.links"] == 0 for d in r.decisions if not d.info["data_association.final"])
    assert not any(d.info["data_association.final"] for d in res[0].decisions)
    assert all(d.info["epipole_consensus.links"] > 0 for d in res[-1].decisions)
    spread = [r.metrics["heading_spread"] for r in res]
    assert spread[0] > 20 and spread[-1] < 0.5
    assert _digest(res) == _digest(_run(raw, "processes"))


def test_the_stack_class_is_what_a_list_runs():
    sim = Simulation(config.validate(_raw(["t_counter", "t_reader"])))
    specs = sim.reset()
    try:
        assert isinstance(sim.executor.behaviours[0], Stack)
        assert specs[0].behaviour == "t_counter+t_reader" and [r.name for r in specs[0].layers] == ["t_counter", "t_reader"]
    finally:
        sim.close()
