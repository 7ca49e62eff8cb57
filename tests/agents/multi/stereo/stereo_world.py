"""Helpers for the stereo leader/follower tests: the scenario's own rig and lab, posed by hand."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from hypothesis import HealthCheck, settings

from agents.observations import StereoReading
from swarm.config import Scenario, load
from swarm.runtime.tick import build_world
from swarm.sensing.observe import Sensing
from swarm.sensing.sensors import make_sensor
from swarm.world.state import World

PROPERTY = settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
RIG_AHEAD, RIG_HEIGHT, TARGET_BEHIND = 0.15, 0.4, 0.1  # as in scenarios/stereo_follow_*.yaml


@lru_cache(maxsize=None)
def scenario(name: str = "stereo_follow_circle", *sets: str) -> Scenario:
    return load(name, list(sets))


def posed(leader: tuple[float, float, float], follower: tuple[float, float, float] = (0.0, 0.0, 0.0),
          name: str = "stereo_follow_circle") -> tuple[Scenario, World]:
    sc = load(name, [f"agents[0].init.poses=[[{leader[0]}, {leader[1]}, {leader[2]}]]",
                     f"agents[1].init.poses=[[{follower[0]}, {follower[1]}, {follower[2]}]]"])
    return sc, build_world(sc)


def stereo_at(leader: tuple[float, float, float], follower: tuple[float, float, float] = (0.0, 0.0, 0.0),
              seed: int = 0) -> StereoReading:
    """The follower's rendered stereo reading with both robots at the given poses."""
    sc, world = posed(leader, follower)
    sensing = Sensing([{n: make_sensor(n, p) for n, p in g.sensors.items()} for g in sc.agents], [False, False])
    obs, _ = sensing.observe(world, np.random.default_rng(seed))
    return obs[1]["stereo"]


def true_d_phi(leader: tuple[float, float, float], follower: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> tuple[float, float]:
    """Paper's (d, phi) of the true target centre from the rig mid-point, by plane geometry."""
    lx, ly, lth = leader
    fx, fy, fth = follower
    tx, ty = lx - TARGET_BEHIND * math.cos(lth), ly - TARGET_BEHIND * math.sin(lth)
    rx, ry = fx + RIG_AHEAD * math.cos(fth), fy + RIG_AHEAD * math.sin(fth)
    dx, dy = tx - rx, ty - ry
    fwd = dx * math.cos(fth) + dy * math.sin(fth)
    left = -dx * math.sin(fth) + dy * math.cos(fth)
    return math.hypot(fwd, left), math.atan2(-left, fwd)
