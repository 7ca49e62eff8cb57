"""Build every agent's observation from the world, group by group (batched per sensor).

``Sensing.observe`` gives :class:`Observations` and :class:`Truths`: sequences over the agents,
held as each group's sensor stacks (swarm.sensing.stacks), each agent's Observation and truth
made when it is first read and kept. A batched step reads a group's stack at once
(``obs.stacked(lo, hi)``), so a group of thousands never makes per-agent records.
"""

from __future__ import annotations

from bisect import bisect_right
from typing import Any, Sequence

import numpy as np

from agents.batch import StackedObservation
from agents.observations import Observation
from swarm.sensing.images import Images, RenderJob
from swarm.sensing.sensors import Sensor
from swarm.sensing.stacks import Stack
from swarm.world.state import World


class _PerAgent(Sequence):
    """A sequence over every agent, each item made on first access from the group stacks."""

    def __init__(self, world: World, stacks: list[dict[str, Stack]]) -> None:
        self.world, self.stacks = world, stacks
        self._offsets = [g.offset for g in world.groups]
        self._items: list[Any] = [None] * world.n_agents

    def __len__(self) -> int:
        return len(self._items)

    def _where(self, i: int) -> tuple[int, int]:
        gi = bisect_right(self._offsets, i) - 1
        return gi, i - self._offsets[gi]

    def __getitem__(self, i):  # type: ignore[override]
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        i = range(len(self._items))[i]
        item = self._items[i]
        if item is None:
            item = self._items[i] = self._make(i, *self._where(i))
        return item

    def _make(self, i: int, gi: int, j: int) -> Any:
        raise NotImplementedError


class Truths(_PerAgent):
    """``truths[i]``: sensor name -> the ground truth behind agent i's reading (kept by the framework)."""

    def _make(self, i: int, gi: int, j: int) -> dict[str, Any]:
        return {name: st.truth(j) for name, st in self.stacks[gi].items()}


class Observations(_PerAgent):
    """``obs[i]``: agent i's Observation; ``stacked(lo, hi)``: a whole group's, stacked."""

    def __init__(self, world: World, stacks: list[dict[str, Stack]], oracle: list[bool]) -> None:
        super().__init__(world, stacks)
        self.oracle = oracle
        self.truths = Truths(world, stacks)

    def _make(self, i: int, gi: int, j: int) -> Observation:
        oracle = None
        if self.oracle[gi]:
            oracle = {"state": self.world.state_of(i).copy(), "truth": self.truths[i]}
        return Observation(k=self.world.k, t=self.world.t, readings={n: st.reading(j) for n, st in self.stacks[gi].items()},
                           oracle=oracle)

    def stacked(self, lo: int, hi: int) -> StackedObservation | None:
        """The observations of agents lo..hi-1, stacked, when they are one whole group without the
        oracle switch (None otherwise)."""
        for gi, g in enumerate(self.world.groups):
            if g.offset == lo and g.offset + g.count == hi and not self.oracle[gi]:
                return StackedObservation(k=self.world.k, t=self.world.t, n=g.count,
                                          readings={n: st.columns for n, st in self.stacks[gi].items()})
        return None


class Sensing:
    """The sensors of every group, in scenario order; ``sensors[g]`` maps name -> Sensor.

    ``deferred``: images are rendered where each agent runs (swarm.sensing.images): readings come
    without them, and :meth:`jobs` gives, after each ``observe``, what each agent renders.
    """

    def __init__(self, sensors: list[dict[str, Sensor]], oracle: list[bool], deferred: bool = False, dt: float = 0.1) -> None:
        self.sensors = sensors
        self.oracle = oracle
        self.images = Images(deferred)
        self.dt = dt
        self.frames: dict[tuple[int, str], Stack] = {}  # the last frame of each slow camera
        for group in sensors:
            for sensor in group.values():
                sensor.images = self.images

    def jobs(self, n: int) -> list[list[RenderJob]]:
        """The render jobs of the last ``observe``, one list per agent (empty when not deferred)."""
        taken = self.images.take()
        return [taken.get(i, []) for i in range(n)]

    def observe(self, world: World, rng: np.random.Generator) -> tuple[Observations, Truths]:
        """Observations (what behaviours get) and truths (what the framework keeps), per agent."""
        stacks: list[dict[str, Stack]] = []
        for gi, (g, x, sens) in enumerate(zip(world.groups, world.states, self.sensors)):
            group: dict[str, Stack] = {}
            if sens:
                T = g.body.pose(x)
                idx = np.arange(g.offset, g.offset + g.count)
                for name, sensor in sens.items():
                    period = sensor.frame_period(self.dt)
                    if period == 1:
                        got = sensor.observe_stacked(T, world, idx, rng, states=x, body=g.body)
                    elif world.k % period == 0 or (gi, name) not in self.frames:  # a new frame
                        got = self.frames[(gi, name)] = sensor.observe_stacked(T, world, idx, rng, states=x, body=g.body)
                    else:  # between frames: the last one again, with its stamp (its images stay where they are)
                        got = self.frames[(gi, name)]
                    group[name] = got
            stacks.append(group)
        obs = Observations(world, stacks, self.oracle)
        return obs, obs.truths

    def views_at(self, world: World, group: int, T_world_body: np.ndarray, rng: np.random.Generator) -> list[dict[str, Any]]:
        """Readings the group's sensors would give at the poses ``T_world_body`` (goal images)."""
        out: list[dict[str, Any]] = [{} for _ in range(len(T_world_body))]
        idx = np.full(len(T_world_body), -1)
        for name, sensor in self.sensors[group].items():
            for j, (reading, _truth) in enumerate(sensor.observe(T_world_body, world, idx, rng)):
                out[j][name] = reading
        return out
