"""Build every agent's observation from the world, group by group (batched per sensor)."""

from __future__ import annotations

from typing import Any

import numpy as np

from agents.observations import Observation
from swarm.sensing.images import Images, RenderJob
from swarm.sensing.sensors import Sensor
from swarm.world.state import World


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
        self.frames: dict[tuple[int, str], list[tuple[Any, dict[str, Any]]]] = {}  # the last frame of each slow camera
        for group in sensors:
            for sensor in group.values():
                sensor.images = self.images

    def jobs(self, n: int) -> list[list[RenderJob]]:
        """The render jobs of the last ``observe``, one list per agent (empty when not deferred)."""
        taken = self.images.take()
        return [taken.get(i, []) for i in range(n)]

    def observe(self, world: World, rng: np.random.Generator) -> tuple[list[Observation], list[dict[str, Any]]]:
        """Observations (what behaviours get) and truths (what the framework keeps), per agent."""
        n = world.n_agents
        readings: list[dict[str, Any]] = [{} for _ in range(n)]
        truths: list[dict[str, Any]] = [{} for _ in range(n)]
        for gi, (g, x, sens) in enumerate(zip(world.groups, world.states, self.sensors)):
            if not sens:
                continue
            T = g.body.pose(x)
            idx = np.arange(g.offset, g.offset + g.count)
            for name, sensor in sens.items():
                period = sensor.frame_period(self.dt)
                if period == 1:
                    got = sensor.observe(T, world, idx, rng, states=x, body=g.body)
                elif world.k % period == 0 or (gi, name) not in self.frames:  # a new frame
                    got = self.frames[(gi, name)] = sensor.observe(T, world, idx, rng, states=x, body=g.body)
                else:  # between frames: the last one again, with its stamp (its images stay where they are)
                    got = self.frames[(gi, name)]
                for i, (reading, truth) in zip(idx, got):
                    readings[i][name] = reading
                    truths[i][name] = truth
        obs = []
        for gi, g in enumerate(world.groups):
            for i in range(g.offset, g.offset + g.count):
                oracle = None
                if self.oracle[gi]:
                    oracle = {"state": world.state_of(i).copy(), "truth": truths[i]}
                obs.append(Observation(k=world.k, t=world.t, readings=readings[i], oracle=oracle))
        return obs, truths

    def views_at(self, world: World, group: int, T_world_body: np.ndarray, rng: np.random.Generator) -> list[dict[str, Any]]:
        """Readings the group's sensors would give at the poses ``T_world_body`` (goal images)."""
        g = world.groups[group]
        out: list[dict[str, Any]] = [{} for _ in range(len(T_world_body))]
        idx = np.full(len(T_world_body), -1)
        for name, sensor in self.sensors[group].items():
            for j, (reading, _truth) in enumerate(sensor.observe(T_world_body, world, idx, rng)):
                out[j][name] = reading
        return out
