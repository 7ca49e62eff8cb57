"""The world: static description (groups, landmarks, planes) plus the robots' state, stepped purely.

``world.step(actions, dt)`` returns a new :class:`World`; nothing is changed in place. Agents are
numbered group by group in scenario order (agent ``<group>_<i>``); ``actions`` is one array per
agent in that order.

Validity: after every integration (sub)step each body model says which of its robots left its
valid region (``BodyModel.invalid``: below the ground ``z = ground``, a flipped quadrotor, a
non-finite state). Such a robot is halted (``BodyModel.halted``: at rest where it touched the
ground, else at its last valid state), its reason is kept in ``faults`` (agent index -> reason) and
the world holds it there from then on, whatever its action. Nothing passes through the ground.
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
    ground: float | None = 0.0  # height of the ground no body passes (None: no ground)
    faults: dict[int, str] = field(default_factory=dict)  # halted agents: index -> why (never mutated)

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
        """Integrate every body with its action held over dt (in ``substeps`` equal steps); a robot
        whose state leaves its valid region is halted (see the module docstring).

        ``stacked``: per group, its agents' actions already as one (count, action_dim) float array
        (the rows of ``actions``, not stacked again), or None for a group to stack from ``actions``.
        """
        new_states, applied = [], []
        faults = self.faults
        h = dt / substeps
        for gi, (g, x) in enumerate(zip(self.groups, self.states)):
            u = stacked[gi] if stacked is not None else None
            if u is None:
                u = np.stack([np.asarray(a, dtype=float) for a in actions[g.slice]])
            u = g.body.clip(u)
            held = [i - g.offset for i in faults if g.offset <= i < g.offset + g.count]
            for _ in range(substeps):
                x1 = g.body.step(x, u, h)
                if held:
                    x1[held] = x[held]
                why = g.body.invalid(x1, self.ground)
                if why is not None:
                    bad = [int(i) for i in np.flatnonzero(why != "") if i not in held]
                    if bad:
                        x1[bad] = g.body.halted(x[bad], x1[bad], self.ground)
                        faults = {**faults, **{g.offset + i: str(why[i]) for i in bad}}
                        held = sorted(held + bad)
                x = x1
            new_states.append(x)
            applied.append(u)
        return replace(self, states=tuple(new_states), t=self.t + dt, k=self.k + 1, last_actions=tuple(applied),
                       faults=faults)
