"""The batched path (step_batch, columnar router, stacked sensing) equals the per-agent path to the bit.

The per-agent step (``InProcess(batched=False)``: every behaviour's ``step`` on message objects)
is the reference; the batched run must give the same states, actions, info, link reports and
inboxes at every tick, on the same seed, with loss, latency and sensor noise, on the dense graph
(a few dozen robots) and the tree graph (hundreds).
"""

from __future__ import annotations

import numpy as np
import pytest

from agents.multi.heading_consensus import HeadingConsensus, HeadingMsg
from comms.columns import ColumnarInboxes, MessageColumns
from comms.graph import CommGraph
from comms.messages import Message
from comms.router import LinkModel, Router
from swarm import config
from swarm.registry import register_behaviour
from swarm.runtime.executors import Decisions, InProcess
from swarm.runtime.tick import Simulation
from swarm_factories import consensus_raw


def _raw(n: int, half: float, steps: int, loss: float = 0.0, latency: int = 0, noise: float = 0.01,
         behaviour: str = "heading_consensus") -> dict:
    raw = consensus_raw(n=n, steps=steps)
    raw["comms"].update(loss=loss, latency=latency)
    raw["metrics"] = ["heading_spread"]
    g = raw["agents"][0]
    g["behaviour"] = behaviour
    g["sensors"]["compass"]["noise"] = noise
    g["init"]["random"].update(low=[-half, -half, -3.1], high=[half, half, 3.1])
    return raw


def _pairs(x) -> list[list[int]]:
    """A link report's pairs (a list of tuples, or an (E, 2) array) as a list of [sender, receiver]."""
    return np.asarray(x, dtype=np.int64).reshape(-1, 2).tolist()


def _trace(raw: dict, batched: bool) -> list[tuple]:
    """Per tick: state and action bytes, every agent's info and outbox, the link report, inboxes."""
    sim = Simulation(config.validate(raw), executor=InProcess(batched=batched))
    sim.reset()
    out = []
    try:
        for _ in range(raw["sim"]["steps"]):
            p = sim.decide()
            inboxes = [[(m.sender, m.seq, m.to, m.heading) for m in box] for box in p.inbox]
            r = sim.finish(p)
            decisions = [None if d is None else (d.action.tobytes(), sorted((k, type(v).__name__, v) for k, v in d.info.items()),
                                                 [(type(m).__name__, m.heading, m.to) for m in d.outbox])
                         for d in r.decisions]
            out.append((b"".join(x.tobytes() for x in r.world.states), b"".join(np.asarray(a).tobytes() for a in r.actions),
                        decisions, _pairs(r.links.delivered), _pairs(r.links.dropped), r.links.sent, inboxes,
                        isinstance(r.decisions, Decisions) and bool(r.decisions.batches)))
    finally:
        sim.close()
    return out


@pytest.mark.parametrize("n, half, loss, latency, noise", [
    (40, 3.0, 0.0, 0, 0.0),      # dense graph, every message delivered
    (40, 3.0, 0.3, 2, 0.05),     # dense graph, loss and latency, noisy compass
    (300, 12.0, 0.2, 1, 0.01),   # tree graph
])
def test_batched_run_equals_per_agent_run_to_the_bit(n, half, loss, latency, noise):
    raw = _raw(n, half, steps=25, loss=loss, latency=latency, noise=noise)
    batched, alone = _trace(raw, True), _trace(raw, False)
    assert all(t[-1] for t in batched) and not any(t[-1] for t in alone)  # the two paths did run
    assert sum(len(t[3]) for t in batched) > 0 and (loss == 0 or sum(len(t[4]) for t in batched) > 0)
    for k, (b, a) in enumerate(zip(batched, alone)):
        assert b[:-1] == a[:-1], f"tick {k} differs"


@register_behaviour
class FlakyBatch(HeadingConsensus):
    """heading_consensus whose batched step raises on every third call: the executor steps the
    group one by one on those ticks."""

    name = "test_flaky_batch"
    calls = 0

    @classmethod
    def step_batch(cls, agents, obs, inbox):
        FlakyBatch.calls += 1
        if FlakyBatch.calls % 3 == 0:
            raise RuntimeError("batched step failed")
        return HeadingConsensus.step_batch.__func__(cls, agents, obs, inbox)


def test_a_batched_step_that_raises_falls_back_to_the_agents_steps_with_the_same_bits():
    raw = _raw(30, 3.0, steps=12, loss=0.2, latency=1, behaviour="test_flaky_batch")
    FlakyBatch.calls = 0
    flaky = _trace(raw, True)
    assert FlakyBatch.calls == 12 and [t[-1] for t in flaky].count(False) == 4
    assert [t[:-1] for t in flaky] == [t[:-1] for t in _trace(_raw(30, 3.0, 12, 0.2, 1), False)]


def test_swarm_10k_at_2000_robots_batched_equals_per_agent():
    h = 86.6 * (2000 / 10000) ** 0.5
    overrides = ["agents[0].count=2000", "sim.steps=4", "metrics=[]", "goal={}", f"agents[0].init.random.low=[{-h},{-h},-3.1]",
                 f"agents[0].init.random.high=[{h},{h},3.1]", "comms.loss=0.1", "agents[0].sensors.compass.noise=0.01"]
    runs = []
    for batched in (True, False):
        sim = Simulation(config.load("swarm_10k", overrides), executor=InProcess(batched=batched))
        sim.reset()
        ticks = [sim.step() for _ in range(4)]
        runs.append([(r.world.states[0].tobytes(), _pairs(r.links.delivered), [d.info["w"] for d in r.decisions])
                     for r in ticks])
        sim.close()
    assert runs[0] == runs[1]
    assert len(runs[0][-1][1]) > 10000  # about 9 neighbours each


# -- the columnar router against the per-message one ------------------------------------------------

class Other(Message):
    x: float


@pytest.mark.parametrize("seed", range(4))
def test_columnar_send_equals_message_objects_send(seed):
    """Broadcasts and unicasts (to neighbours and not), objects and columns from the same senders,
    loss and latency: the same report, inboxes and loss draws as sending every message as an object."""
    rng = np.random.default_rng(seed)
    n = 25
    graph = CommGraph.from_positions(rng.uniform(0, 5, (n, 2)), 1.8)
    ids = [f"r_{i}" for i in range(n)]
    link = LinkModel(range=1.8, loss=0.25, latency=1)
    objects_router, columns_router = (Router(ids, link, np.random.default_rng(seed + 10)) for _ in range(2))
    for k in range(5):
        senders = np.sort(rng.choice(n, 15, replace=False))
        heading = rng.normal(size=15)
        to = np.where(rng.random(15) < 0.3, rng.integers(0, n, 15), -1)
        block = MessageColumns(HeadingMsg, senders=senders, fields={"heading": heading}, to=to)
        extra = [[Other(x=float(i), to=ids[(i + 1) % n])] if i % 4 == 0 else [] for i in range(n)]
        as_objects = [list(box) for box in extra]
        for r, s in enumerate(senders.tolist()):
            as_objects[s].append(block.unstamped(r, ids))
        rep_o = objects_router.send(k, graph, as_objects)
        rep_c = columns_router.send(k, graph, extra, [block])
        assert (_pairs(rep_o.delivered), _pairs(rep_o.dropped), rep_o.sent) == \
               (_pairs(rep_c.delivered), _pairs(rep_c.dropped), rep_c.sent)
        got_o, got_c = objects_router.deliver(k), columns_router.deliver(k)
        assert isinstance(got_c, ColumnarInboxes) == (k >= 2)  # latency 1: sent at k - 2
        assert [list(b) for b in got_o] == [list(b) for b in got_c]
    assert objects_router.rng.random() == columns_router.rng.random()
    assert objects_router.pending() == columns_router.pending()


def test_inbox_columns_read_the_messages_of_one_type_in_inbox_order():
    ids = ["a", "b", "c"]
    r = Router(ids, LinkModel(range=1.0), np.random.default_rng(0))
    g = CommGraph.from_edges(3, [(0, 1), (1, 2)])
    r.send(0, g, [[], [Other(x=5.0)], []], [MessageColumns(HeadingMsg, senders=[0, 1, 2], fields={"heading": [0.1, 0.2, 0.3]})])
    box = r.deliver(1).batch(0, 3).of(HeadingMsg)
    assert box.receiver.tolist() == [0, 1, 1, 2] and box.sender.tolist() == [1, 0, 2, 1]
    assert box["heading"].tolist() == [0.2, 0.1, 0.3, 0.2] and box.seq.tolist() == [1, 0, 0, 1]


# -- the graph's two builders ---------------------------------------------------------------------

@pytest.mark.parametrize("n", [5, 40, 64, 65, 400])
def test_disk_graph_rows_equal_the_pairs_in_range(n):
    """Dense (n <= 64) and tree builders: edges, compressed rows and has_edges equal brute force."""
    rng = np.random.default_rng(n)
    pos = rng.uniform(0, 0.5 * np.sqrt(n), (n, 3)) * [1, 1, 0.1]
    active = rng.random(n) > 0.1
    g = CommGraph.from_positions(pos, 1.0, active)
    d = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
    close = (d <= 1.0) & active[:, None] & active[None, :] & ~np.eye(n, dtype=bool)
    assert _pairs(g.edges) == [[i, j] for i, j in zip(*np.nonzero(close)) if i < j]
    for i in range(n):
        assert g.neighbours(i).tolist() == np.flatnonzero(close[i]).tolist()
    assert g.rows.tolist() == np.repeat(np.arange(n), close.sum(1)).tolist()
    i, j = rng.integers(0, n, (2, 200))
    assert g.has_edges(i, j).tolist() == close[i, j].tolist()


@register_behaviour
class OffByAnUlp(HeadingConsensus):
    """heading_consensus whose batched step's w is one ulp off the per-agent step's."""

    name = "test_off_by_an_ulp"

    @classmethod
    def step_batch(cls, agents, obs, inbox):
        d = HeadingConsensus.step_batch.__func__(cls, agents, obs, inbox)
        d.action[:, 1] = np.nextafter(d.action[:, 1], np.inf)
        return d


def test_the_kit_catches_a_batched_step_that_is_not_the_agents_step():
    from swarm.check import BehaviourCheckError, check_behaviour

    assert check_behaviour(config.validate(_raw(30, 3.0, steps=4, loss=0.2, latency=1)), steps=4) == 30 * 4
    with pytest.raises(BehaviourCheckError, match="batched step"):
        check_behaviour(config.validate(_raw(30, 3.0, steps=4, behaviour="test_off_by_an_ulp")), steps=4)
