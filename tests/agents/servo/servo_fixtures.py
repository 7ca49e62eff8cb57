"""Servo tests: a runner that keeps every step's ground truth, metrics, info and events."""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))


@dataclass
class Trace:
    states: list[np.ndarray] = field(default_factory=list)   # per step, (N, state_dim) of group 0
    metrics: list[dict[str, float]] = field(default_factory=list)
    info: list[list[dict]] = field(default_factory=list)
    events: list[tuple[int, str, str]] = field(default_factory=list)
    truths: list[list[dict]] = field(default_factory=list)

    def metric(self, name: str) -> np.ndarray:
        return np.array([m[name] for m in self.metrics])

    def info_of(self, agent: int, key: str) -> np.ndarray:
        return np.array([float(i[agent].get(key, np.nan)) if i[agent] is not None else np.nan for i in self.info])

    def events_of(self, agent_id: str) -> list[str]:
        return [e for _, a, e in self.events if a == agent_id]


class Collector:
    def __init__(self, trace: Trace) -> None:
        self.trace = trace

    def start(self, sim) -> None:
        pass

    def record(self, r) -> None:
        self.trace.states.append(r.world.states[0].copy())
        self.trace.metrics.append(dict(r.metrics))
        self.trace.info.append([d.info if d is not None else None for d in r.decisions])
        self.trace.events.extend((r.k, a, e) for a, e in r.events)
        self.trace.truths.append(r.truths)

    def close(self, status: str) -> None:
        pass


def run(name: str, *overrides: str, steps: int | None = None) -> Trace:
    from swarm.config import load
    from swarm.runtime.tick import Simulation

    sc = load(name, list(overrides))
    trace = Trace()
    Simulation(sc, observers=[Collector(trace)]).run(steps)
    return trace


@pytest.fixture
def run_scenario():
    return run
