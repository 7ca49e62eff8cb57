"""Synthetic cameras with known poses for the vision tests (ground truth)."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from agents.vision.camera_geometry import intrinsics, look_at, project_points, relative_pose

K_DEFAULT = intrinsics(520.0, 500.0, 320.0, 240.0)
IMAGE_SIZE = (640, 480)


def random_scene_points(rng: np.random.Generator, n: int, centre=(0.0, 0.0, 0.0), spread=1.5) -> np.ndarray:
    """n points in a cube around ``centre`` (world, metres)."""
    return np.asarray(centre) + rng.uniform(-spread, spread, size=(n, 3))


def random_camera(rng: np.random.Generator, target=(0.0, 0.0, 0.0), dist=(4.0, 7.0)) -> np.ndarray:
    """T_world_camera of a camera on a sphere shell around ``target`` looking roughly at it."""
    d = rng.uniform(*dist)
    az = rng.uniform(-np.pi, np.pi)
    el = rng.uniform(-0.6, 0.6)
    eye = np.asarray(target) + d * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    jitter = rng.normal(0, 0.3, 3)
    return look_at(eye, np.asarray(target) + jitter)


def two_views(seed: int, n: int = 60, noise: float = 0.0, min_baseline: float = 1.0):
    """(K, T_w_c1, T_w_c2, X (n,3) world, uv1, uv2) with all points in front of both cameras."""
    rng = np.random.default_rng(seed)
    while True:
        T1 = random_camera(rng)
        T2 = random_camera(rng)
        if np.linalg.norm(T1[:3, 3] - T2[:3, 3]) < min_baseline:
            continue
        X = random_scene_points(rng, n)
        uv1, z1 = project_points(K_DEFAULT, T1, X)
        uv2, z2 = project_points(K_DEFAULT, T2, X)
        if np.all(z1 > 0.5) and np.all(z2 > 0.5):
            break
    uv1 = uv1 + rng.normal(0, noise, uv1.shape) if noise else uv1
    uv2 = uv2 + rng.normal(0, noise, uv2.shape) if noise else uv2
    return K_DEFAULT, T1, T2, X, uv1, uv2


def three_views(seed: int, n: int = 40, noise: float = 0.0):
    rng = np.random.default_rng(seed)
    while True:
        Ts = [random_camera(rng) for _ in range(3)]
        X = random_scene_points(rng, n)
        ok = True
        uvs = []
        for T in Ts:
            uv, z = project_points(K_DEFAULT, T, X)
            ok &= bool(np.all(z > 0.5))
            uvs.append(uv + (rng.normal(0, noise, uv.shape) if noise else 0.0))
        c = np.array([T[:3, 3] for T in Ts])
        if ok and min(np.linalg.norm(c[0] - c[1]), np.linalg.norm(c[1] - c[2]), np.linalg.norm(c[0] - c[2])) > 1.0:
            return K_DEFAULT, Ts, X, uvs


def proportional_error(A: np.ndarray, B: np.ndarray) -> float:
    """min over sign of || A/|A| -+ B/|B| || (equality up to scale)."""
    a = np.asarray(A).ravel() / np.linalg.norm(A)
    b = np.asarray(B).ravel() / np.linalg.norm(B)
    return float(min(np.linalg.norm(a - b), np.linalg.norm(a + b)))


PROPERTY = settings(max_examples=30, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])

seeds = st.integers(min_value=0, max_value=2**31 - 1)

__all__ = ["K_DEFAULT", "IMAGE_SIZE", "two_views", "three_views", "proportional_error", "seeds", "relative_pose", "PROPERTY"]
