"""Router: one-hop delivery at k + 1 + latency, seeded loss, ordering by (sender, seq)."""

from __future__ import annotations

import numpy as np
import pytest

from comms.graph import CommGraph
from comms.messages import Message
from comms.router import LinkModel, Router


class RouterPing(Message):
    n: int


def line_graph(n):
    return CommGraph.from_edges(n, [(i, i + 1) for i in range(n - 1)])


@pytest.mark.parametrize("latency", [0, 2])
def test_broadcast_reaches_one_hop_neighbours_after_latency(latency):
    ids = ["a_0", "a_1", "a_2"]
    r = Router(ids, LinkModel(range=1.0, latency=latency), np.random.default_rng(0))
    rep = r.send(5, line_graph(3), [[RouterPing(n=1)], [], []])
    assert rep.delivered == [(0, 1)]
    for k in range(6, 6 + latency):
        assert r.deliver(k) == [[], [], []]
    inbox = r.deliver(6 + latency)
    assert inbox[0] == [] and inbox[2] == []
    (m,) = inbox[1]
    assert m.sender == "a_0" and m.seq == 0 and m.n == 1


def test_unicast_to_non_neighbour_is_dropped_and_unknown_id_is_an_error():
    r = Router(["a", "b", "c"], LinkModel(range=1.0), np.random.default_rng(0))
    rep = r.send(0, line_graph(3), [[RouterPing(n=1, to="c"), RouterPing(n=2, to="b")], [], []])
    assert rep.dropped == [(0, 2)] and rep.delivered == [(0, 1)]
    assert [m.n for m in r.deliver(1)[1]] == [2]
    with pytest.raises(ValueError, match="unknown agent"):
        r.send(1, line_graph(3), [[RouterPing(n=1, to="zz")], [], []])


def test_inbox_ordered_by_sender_then_sequence():
    g = CommGraph.from_edges(3, [(0, 1), (1, 2)])
    r = Router(["a", "b", "c"], LinkModel(range=1.0), np.random.default_rng(0))
    r.send(0, g, [[RouterPing(n=10), RouterPing(n=11)], [], [RouterPing(n=30), RouterPing(n=31)]])
    inbox = r.deliver(1)[1]
    assert [(m.sender, m.seq, m.n) for m in inbox] == [("a", 0, 10), ("a", 1, 11), ("c", 0, 30), ("c", 1, 31)]


def test_loss_rate_is_the_configured_probability_and_seeded():
    n = 2
    g = CommGraph.from_edges(n, [(0, 1)])

    def run(seed):
        r = Router(["a", "b"], LinkModel(range=1.0, loss=0.2), np.random.default_rng(seed))
        dropped = 0
        for k in range(5000):
            dropped += len(r.send(k, g, [[RouterPing(n=k)], []]).dropped)
        return dropped

    d = run(1)
    assert abs(d / 5000 - 0.2) < 0.02  # 4.5 sigma
    assert run(1) == d  # same seed, same losses


def test_link_model_rejects_bad_values():
    with pytest.raises(ValueError, match="comms.loss"):
        LinkModel(range=1.0, loss=1.5)
    with pytest.raises(ValueError, match="comms.range"):
        LinkModel(range=0.0)
