"""Shared helpers of the epipole-consensus tests: synthetic cameras and short scenario runs."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, settings

from swarm import config
from swarm.metrics.core import circular_spread
from swarm.runtime.tick import Simulation
from swarm.sensing.pinhole import intrinsics, mount_transform, project
from swarm.world.so3 import make_T, rot_z

PROPERTY = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
K_CAM = intrinsics(200.0, 200.0, 480.0, 240.0)
SIZE = (960, 480)
T_BODY_CAMERA = mount_transform("forward", (0.0, 0.0, 0.3))


def camera_pose(pose: np.ndarray) -> np.ndarray:
    """T_world_camera of a forward camera on a ground robot at framework pose (x, y, theta)."""
    p = np.asarray(pose, float)
    return make_T(rot_z(np.array([p[2]])), np.array([[p[0], p[1], 0.0]]))[0] @ T_BODY_CAMERA


def shared_view(pose_i, pose_j, rng: np.random.Generator, n: int = 3000, K: np.ndarray = K_CAM,
                noise: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Pixels (N, 2), (N, 2) of random points seen in front of both cameras and inside both images."""
    P = rng.uniform([-9, -9, 0.0], [9, 9, 2.5], (n, 3))
    Ti, Tj = camera_pose(pose_i), camera_pose(pose_j)
    ui, zi = project(Ti[None], K, P)
    uj, zj = project(Tj[None], K, P)
    w, h = SIZE
    ok = (zi[0] > 0.1) & (zj[0] > 0.1)
    for u in (ui[0], uj[0]):
        ok &= (u[:, 0] >= 0) & (u[:, 0] < w) & (u[:, 1] >= 0) & (u[:, 1] < h)
    xi, xj = ui[0, ok], uj[0, ok]
    if noise > 0:
        xi = xi + rng.normal(0, noise, xi.shape)
        xj = xj + rng.normal(0, noise, xj.shape)
    return xi, xj


def run(overrides: list[str], steps: int, scenario: str = "epipole_consensus", executor=None):
    """Run a scenario for ``steps`` ticks; returns (step results, simulation)."""
    sc = config.load(scenario, [f"sim.steps={steps}", *overrides])
    sim = Simulation(sc, executor=executor)
    sim.reset()
    results = []
    try:
        for _ in range(steps):
            results.append(sim.step())
    finally:
        sim.close()
    return results, sim


def spread_deg(result) -> float:
    return float(np.degrees(circular_spread(result.world.states[0][:, 2])))


# small, fast variant of the scenario used by most tests
SMALL = ["agents[0].count=5", "world.landmarks[0].count=250", "world.landmarks[1].count=150",
         "agents[0].init.random.low=[-1.5, -1.5, -3.14159]", "agents[0].init.random.high=[1.5, 1.5, 3.14159]"]
