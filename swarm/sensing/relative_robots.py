"""Sensor ``relative_robots``: noisy relative positions of the robots within range.

Source: 000_591438af36df7527.txt, "Distributed Data Association" (map merging: "each robot
measures the relative position of its neighbors").

For robot i at pose T_world_i and robot j at position p_j, the measurement is the position of j
in i's body frame (x forward, y left, z up), planar part only::

    z_ij = [R_i^T (p_j - p_i)]_{xy} + n,   n ~ N(0, noise^2 I_2)

for every j with |p_j - p_i| <= max_range. Robot ids are part of the reading (robots identify
each other when they communicate); landmark ids never are. The truth keeps the exact values.
"""

from __future__ import annotations

import msgspec
import numpy as np

from agents.geometry import NonNeg, Pos
from agents.observations import RelativeRobotsReading
from agents.spec import RelativeRobotsSpec
from swarm.sensing.sensors import Sensor


class RelativeRobots(Sensor):
    """Noisy planar positions of the other robots in range, in the body frame."""

    kind = "relative_robots"

    class Params(msgspec.Struct, forbid_unknown_fields=True):
        kind: str = "relative_robots"
        noise: NonNeg = 0.05
        max_range: Pos = 1e9

    def record(self) -> RelativeRobotsSpec:
        return RelativeRobotsSpec(kind=self.kind, noise=self.p.noise, max_range=self.p.max_range)

    def observe(self, T_world_body, world, agents, rng, states=None, body=None):
        pos = world.positions()
        ids = world.ids
        out = []
        for n in range(len(T_world_body)):
            i = int(agents[n])
            R, t = T_world_body[n, :3, :3], T_world_body[n, :3, 3]
            d = np.linalg.norm(pos - t, axis=1)
            seen = np.flatnonzero((d <= self.p.max_range) & (np.arange(len(pos)) != i))
            rel = (pos[seen] - t) @ R            # rows: R^T (p_j - p_i)
            exact = rel[:, :2].copy()
            xy = exact + (rng.normal(0.0, self.p.noise, exact.shape) if self.p.noise > 0 else 0.0)
            out.append((RelativeRobotsReading(ids=[ids[j] for j in seen], xy=xy, noise=float(self.p.noise)),
                        {"xy": exact, "index": seen}))
        return out
