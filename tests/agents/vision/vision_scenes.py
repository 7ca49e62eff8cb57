"""Rendered scenes shared by the image-based vision tests (cached: rendering is the slow part)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from agents.vision.camera_geometry import intrinsics, look_at
from swarm.sensing.render import box_solid, circle_target, floor_plane, render, wall_plane

K_IMG = intrinsics(500.0, 500.0, 319.5, 239.5)
SIZE = (640, 480)


def scene():
    return [floor_plane(seed=1), wall_plane((-5, 4), (5, 4), 3.0, seed=2)] + box_solid((1.0, 1.5, 0.4), (0.8, 0.8, 0.8), seed=3)


def wall_only():
    return [wall_plane((-5, 4), (5, 4), 3.0, seed=2)]


@lru_cache(maxsize=None)
def pair(kind: str = "scene", noise: float = 0.0):
    """Two views (T1, T2, img1, img2) of the scene."""
    T1 = look_at(np.array([0.0, -2.5, 1.4]), np.array([0.2, 4.0, 1.2]))
    T2 = look_at(np.array([0.6, -2.2, 1.5]), np.array([0.0, 4.0, 1.1]))
    sc = scene() if kind == "scene" else wall_only()
    im1 = render(K_IMG, SIZE, T1, sc, noise_sigma=noise, seed=1)
    im2 = render(K_IMG, SIZE, T2, sc, noise_sigma=noise, seed=2)
    return T1, T2, im1, im2


def target_scene(radius=0.15):
    return [floor_plane(seed=4), wall_plane((-5, 5), (5, 5), 3.0, seed=5),
            circle_target((0.3, 2.0, 0.5), (0.0, -1.0), radius)]
