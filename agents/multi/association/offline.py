"""Random association instances and a message-passing runner over a given graph.

Used by the tests and the benchmark to run the very protocol the behaviour runs
(node.AssociationNode) on many random instances quickly: messages go through the framework's
own router (comms.router: one-hop delivery, latency, loss) over a fixed or switching graph and,
with ``wire=True``, through the byte codec (comms.messages.encode/decode), exactly as they cross
process boundaries.

An instance: robots at random positions with a connected range graph; landmarks uniform in the
area with hidden ids and unit descriptors; robot i sees its m nearest landmarks, so neighbours
share part of their views, and gets each one's descriptor with Gaussian noise ``noise`` (the
synthetic-descriptor model of swarm/world/landmarks.py). Features a neighbour does not see, and
noise, make the matcher link wrong features: the spurious links.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from agents.multi.association.labels import make_keys
from agents.multi.association.messages import AssocFeatures, AssocStatus
from agents.multi.association.node import AssociationNode, NodeConfig
from comms.graph import CommGraph
from comms.messages import decode, encode
from comms.router import LinkModel, Router


@dataclass
class Instance:
    positions: np.ndarray
    range: float
    desc: list[np.ndarray]
    ids: list[np.ndarray]

    @property
    def n(self) -> int:
        return len(self.desc)

    def graph(self) -> CommGraph:
        return CommGraph.from_positions(self.positions, self.range)

    def truth(self) -> dict[int, int]:
        out = {}
        for i, ids in enumerate(self.ids):
            for k, t in zip(make_keys(i, len(ids)).tolist(), ids.tolist()):
                out[k] = int(t)
        return out

    def possible_links(self) -> int:
        g = self.graph()
        tot = 0
        for i, j in g.edges.tolist():
            tot += len(np.intersect1d(self.ids[i], self.ids[j]))
        return tot


def random_instance(rng: np.random.Generator, n: int, m: int, noise: float = 0.15, dim: int = 32,
                    density: float = 1.0, range_: float = 1.6) -> Instance:
    """n robots (connected range graph), m features each (see the module docstring)."""
    side = np.sqrt(n) * 1.0
    for _ in range(200):
        pos = rng.uniform(0, side, (n, 2))
        if CommGraph.from_positions(pos, range_).is_connected():
            break
    else:
        raise RuntimeError("could not draw a connected range graph")
    n_lm = max(m + 1, int(density * m * n / 3))
    lm = rng.uniform(-0.3, side + 0.3, (n_lm, 2))
    ldesc = rng.standard_normal((n_lm, dim))
    ldesc /= np.linalg.norm(ldesc, axis=1, keepdims=True)
    desc, ids = [], []
    for i in range(n):
        d2 = np.linalg.norm(lm - pos[i], axis=1)
        seen = np.sort(np.argsort(d2, kind="stable")[:m])
        ids.append(seen.astype(np.int64))
        desc.append((ldesc[seen] + rng.normal(0, noise, (m, dim))).astype(np.float32))
    return Instance(pos, range_, desc, ids)


@dataclass
class OfflineRun:
    """A finished offline run: the nodes, ticks run, messages and bytes sent per robot, whether
    the protocol completed (every robot done and quiet, no update in flight), the tick at which
    each robot last became done, and ``exchanged[i, j]``: robot i received S_j."""

    nodes: list[AssociationNode]
    ticks: int
    messages: np.ndarray
    bytes: np.ndarray
    completed: bool
    done_ticks: np.ndarray = field(default_factory=lambda: np.zeros(0))
    exchanged: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), bool))

    def exchanged_pairs(self) -> list[tuple[int, int]]:
        """Pairs whose descriptors crossed in both directions (the association graph's pairs)."""
        both = self.exchanged & self.exchanged.T
        return [(int(i), int(j)) for i, j in zip(*np.nonzero(np.triu(both, 1)))]


def run_offline(inst: Instance, cfg: NodeConfig, loss: float = 0.0, seed: int = 0, max_ticks: int = 500,
                wire: bool = True, graph_at: Callable[[int], CommGraph] | None = None, latency: int = 0,
                min_ticks: int = 0, each_tick: Callable[[int, list[AssociationNode]], None] | None = None) -> OfflineRun:
    """Run every robot's node through the framework's router until all are done and quiet, no
    update is in flight and, for long enough to let beacons find new neighbours, every link of
    the graph has joined a pair established at both ends (after at least ``min_ticks``), or
    ``max_ticks``.

    ``graph_at(k)`` gives the communication graph at tick k (default: the instance's, fixed);
    ``each_tick(k, nodes)`` is called after every tick (invariant checks)."""
    n = inst.n
    nodes = [AssociationNode(i, cfg) for i in range(n)]
    for i, d in enumerate(inst.desc):
        nodes[i].set_features(d)
    ids = [f"robot_{i}" for i in range(n)]
    router = Router(ids, LinkModel(range=inst.range, loss=loss, latency=latency), np.random.default_rng(seed))
    g0 = inst.graph()
    msgs = np.zeros(n, dtype=np.int64)
    nbytes = np.zeros(n, dtype=np.int64)
    exchanged = np.eye(n, dtype=bool)
    completed = False
    last_data = last_new = -10**9
    settle = cfg.hello_every + 2 * (1 + latency) + 1
    k = 0
    for k in range(max_ticks):
        g = graph_at(k) if graph_at is not None else g0
        if any(j not in nodes[i].peers or i not in nodes[j].peers for i, j in g.edges.tolist()):
            last_new = k
        inbox = router.deliver(k)
        for i, box in enumerate(inbox):
            for mm in box:
                if isinstance(mm, AssocFeatures):
                    exchanged[i, mm.robot] = True
        outboxes = []
        for i, node in enumerate(nodes):
            out = node.step(inbox[i])
            if wire:
                enc = [encode(mm) for mm in out]
                nbytes[i] += sum(len(e) for e in enc)
                out = [decode(e) for e in enc]
            msgs[i] += len(out)
            if any(not isinstance(mm, AssocStatus) for mm in out):
                last_data = k
            outboxes.append(out)
        router.send(k, g, outboxes)
        if each_tick is not None:
            each_tick(k, nodes)
        if (k + 1 >= min_ticks and k > last_data + 1 + latency and k > last_new + settle
                and all(nd.done and nd.quiet() for nd in nodes)):
            completed = True
            break
    done = np.array([nd.progress.done_tick for nd in nodes])
    return OfflineRun(nodes, k + 1, msgs, nbytes, completed, done, exchanged)


def distributed_links(nodes: list[AssociationNode]) -> tuple[set[tuple[int, int]], set[tuple[int, int]], dict[tuple[int, int], float]]:
    """(all links, kept links, error) as seen by the robots, each link once (a < b)."""
    allv, kept, err = set(), set(), {}
    for nd in nodes:
        for a, b, e, k in nd.link_list():
            key = (min(a, b), max(a, b))
            allv.add(key)
            err[key] = e
            if k:
                kept.add(key)
    return allv, kept, err


def distributed_labels(nodes: list[AssociationNode]) -> dict[int, int]:
    """key -> global label of every feature (-1 where not final)."""
    out = {}
    for nd in nodes:
        for k, lab in zip(nd.keys.tolist(), nd.own_labels().labels.tolist()):
            out[int(k)] = int(lab)
    return out


def circling_graphs(inst: Instance, rng: np.random.Generator, radius: float, period: int) -> Callable[[int], CommGraph]:
    """A switching graph: every robot circles its instance position (radius ``radius``, random
    phase, one turn per ``period`` ticks), so links appear and disappear during the protocol and
    every pair that ever meets meets again each period."""
    phase = rng.uniform(0, 2 * np.pi, inst.n)
    cache: dict[int, CommGraph] = {}

    def graph_at(k: int) -> CommGraph:
        key = k % period
        if key not in cache:
            a = 2 * np.pi * key / period + phase
            pos = inst.positions + radius * np.column_stack([np.cos(a), np.sin(a)])
            cache[key] = CommGraph.from_positions(pos, inst.range)
        return cache[key]

    return graph_at
