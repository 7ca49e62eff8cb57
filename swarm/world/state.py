"""The world: static description (groups, landmarks, planes) plus the robots' state, stepped purely.

``world.step(actions, dt)`` returns a new :class:`World`; nothing is changed in place. Agents are
numbered group by group in scenario order (agent ``<group>_<i>``); ``actions`` is one array per
agent in that order.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from swarm.world.bodies import BodyModel
from swarm.world.landmarks import Landmarks


@dataclass(frozen=True, eq=False)
class Group:
    """A group of robots sharing one body model; agents offset .. offset+count-1."""

    name: str
    body: BodyModel
    count: int
    offset: int

    @property
    def slice(self) -> slice:
        return slice(self.offset, self.offset + self.count)

    def ids(self) -> list[str]:
        return [f"{self.name}_{i}" for i in range(self.count)]


@dataclass(frozen=True, eq=False)
class World:
    """Robots' states by group, the last applied actions, landmarks and the scene's planes."""

    groups: tuple[Group, ...]
    states: tuple[np.ndarray, ...]
    landmarks: Landmarks
    planes: tuple[dict[str, Any], ...] = ()
    t: float = 0.0
    k: int = 0
    last_actions: tuple[np.ndarray, ...] = field(default=())

    @property
    def n_agents(self) -> int:
        return sum(g.count for g in self.groups)

    @property
    def ids(self) -> list[str]:
        return [a for g in self.groups for a in g.ids()]

    def positions(self) -> np.ndarray:
        """(N, 3) positions of every agent, in agent order."""
        return np.concatenate([g.body.position(x) for g, x in zip(self.groups, self.states)], axis=0)

    def poses(self) -> np.ndarray:
        """(N, 4, 4) ``T_world_body`` of every agent."""
        return np.concatenate([g.body.pose(x) for g, x in zip(self.groups, self.states)], axis=0)

    def state_of(self, agent: int) -> np.ndarray:
        for g, x in zip(self.groups, self.states):
            if g.offset <= agent < g.offset + g.count:
                return x[agent - g.offset]
        raise IndexError(agent)

    def group_of(self, agent: int) -> Group:
        for g in self.groups:
            if g.offset <= agent < g.offset + g.count:
                return g
        raise IndexError(agent)

    def step(self, actions: list[np.ndarray], dt: float, substeps: int = 1,
             stacked: tuple[np.ndarray | None, ...] | None = None) -> "World":
        """Integrate every body with its action held over dt (in ``substeps`` equal steps).

        ``stacked``: per group, its agents' actions already as one (count, action_dim) float array
        (the rows of ``actions``, not stacked again), or None for a group to stack from ``actions``.
        """
        new_states, applied = [], []
        h = dt / substeps
        for gi, (g, x) in enumerate(zip(self.groups, self.states)):
            u = stacked[gi] if stacked is not None else None
            if u is None:
                u = np.stack([np.asarray(a, dtype=float) for a in actions[g.slice]])
            u = g.body.clip(u)
            for _ in range(substeps):
                x = g.body.step(x, u, h)
            new_states.append(x)
            applied.append(u)
        return replace(self, states=tuple(new_states), t=self.t + dt, k=self.k + 1, last_actions=tuple(applied))
