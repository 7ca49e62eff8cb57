"""Synthetic geometry for the servo tests: framework cameras at framework poses."""

from __future__ import annotations

import numpy as np

from swarm.sensing.pinhole import intrinsics, mount_transform, project

K = intrinsics(500.0, 500.0, 320.0, 240.0)
ALPHA = 500.0
CAM_HEIGHT = 0.5


def T_world_camera(pose) -> np.ndarray:
    """Forward-looking camera at CAM_HEIGHT on a ground robot at (x, y, theta)."""
    x, y, th = pose
    T = np.eye(4)
    c, s = np.cos(th), np.sin(th)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T[:3, 3] = [x, y, 0.0]
    return T @ mount_transform("forward", (0.0, 0.0, CAM_HEIGHT))


def pixels(pose, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(uv (M, 2), depth (M,)) of world points in the camera at ``pose``."""
    uv, z = project(T_world_camera(pose)[None], K, points)
    return uv[0], z[0]


def box_points(n: int = 40, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(5, 9, n), rng.uniform(-3, 3, n), rng.uniform(0, 2, n)])


def wall_points(n: int = 30, seed: int = 0, x: float = 5.0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([np.full(n, x), rng.uniform(-3, 3, n), rng.uniform(0.1, 2.1, n)])


def unicycle_move(pose, v: float, w: float, h: float) -> np.ndarray:
    x, y, th = pose
    return np.array([x + h * v * np.cos(th), y + h * v * np.sin(th), th + h * w])
