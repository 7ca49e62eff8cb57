"""Meshes of the 3D view, in the body frame (x forward, y left, z up): vertices (V, 3) and
faces (F, 3) for viser's mesh nodes. Pure numpy."""

from __future__ import annotations

from typing import Sequence

import numpy as np


def prism(polygon: np.ndarray, z0: float, z1: float) -> tuple[np.ndarray, np.ndarray]:
    """A vertical prism over a convex polygon (P, 2) (counter-clockwise), from z0 to z1."""
    p = np.asarray(polygon, dtype=float)
    n = len(p)
    v = np.concatenate([np.column_stack([p, np.full(n, z0)]), np.column_stack([p, np.full(n, z1)])])
    faces = []
    for i in range(1, n - 1):
        faces.append((0, i + 1, i))            # bottom, facing down
        faces.append((n, n + i, n + i + 1))    # top, facing up
    for i in range(n):
        j = (i + 1) % n
        faces.append((i, j, n + j))
        faces.append((i, n + j, n + i))
    return v, np.asarray(faces, dtype=np.int64)


def box_mesh(center: Sequence[float], size: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    c, s = np.asarray(center, float), np.asarray(size, float) / 2
    poly = np.array([[-s[0], -s[1]], [s[0], -s[1]], [s[0], s[1]], [-s[0], s[1]]]) + c[:2]
    return prism(poly, c[2] - s[2], c[2] + s[2])


def merge(*meshes: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    vs, fs, off = [], [], 0
    for v, f in meshes:
        vs.append(v)
        fs.append(f + off)
        off += len(v)
    return np.concatenate(vs), np.concatenate(fs)


def disc(n: int, radius: float) -> np.ndarray:
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return radius * np.column_stack([np.cos(a), np.sin(a)])


def body_mesh(kind: str, planar: bool, size: float) -> tuple[np.ndarray, np.ndarray]:
    """A small mesh for a body kind: an arrowhead for ground robots (nose along +x), an X with
    four rotors for a quadrotor, a flat box for the flying camera, a small box otherwise."""
    if planar:
        s = size
        arrow = np.array([[0.6 * s, 0.0], [-0.4 * s, 0.35 * s], [-0.25 * s, 0.0], [-0.4 * s, -0.35 * s]])
        # the arrow is not convex: two convex halves
        left, right = arrow[[0, 1, 2]], arrow[[0, 2, 3]]
        return merge(prism(left, 0.0, 0.25 * s), prism(right, 0.0, 0.25 * s))
    if kind == "quadrotor":
        a = 1.5 * size
        arms = [box_mesh((0, 0, 0), (2 * a * 0.72, 0.06 * a, 0.05 * a))]
        arms = [(v @ np.array([[np.cos(t), np.sin(t), 0], [-np.sin(t), np.cos(t), 0], [0, 0, 1]]), f)
                for t in (np.pi / 4, -np.pi / 4) for v, f in arms]
        rotors = [prism(disc(12, 0.25 * a) + 0.72 * a * np.array([np.cos(t), np.sin(t)]), 0.02 * a, 0.05 * a)
                  for t in np.pi / 4 + np.arange(4) * np.pi / 2]
        nose = box_mesh((0.3 * a, 0, 0), (0.25 * a, 0.12 * a, 0.08 * a))
        return merge(*arms, *rotors, nose)
    if kind == "flying_camera":
        return merge(box_mesh((0, 0, 0), (size, size, 0.25 * size)), box_mesh((0.45 * size, 0, 0), (0.2 * size, 0.2 * size, 0.2 * size)))
    return box_mesh((0, 0, 0), (0.5 * size, 0.5 * size, 0.5 * size))


def target_mesh(radius: float, height: float, offset: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A carried stereo target in its carrier's body frame (world.planes ``carried_target``): a
    disc of ``radius`` facing backwards (-x) at (offset, 0, height), on a white board 3 radii wide.
    Returns vertices, faces and the per-face flag "disc" (True) / "board" (False)."""
    board_w = 3 * radius
    x = offset
    board = np.array([[x + 0.002, -board_w / 2, height - board_w / 2], [x + 0.002, board_w / 2, height - board_w / 2],
                      [x + 0.002, board_w / 2, height + board_w / 2], [x + 0.002, -board_w / 2, height + board_w / 2]])
    bf = np.array([[0, 1, 2], [0, 2, 3]])
    d = disc(24, radius)
    dv = np.column_stack([np.full(24, x - 0.002), d[:, 0], height + d[:, 1]])
    dv = np.concatenate([[[x - 0.002, 0.0, height]], dv])
    df = np.array([[0, 1 + i, 1 + (i + 1) % 24] for i in range(24)])
    return np.concatenate([board, dv]), np.concatenate([bf, df + 4]), np.r_[np.zeros(2, bool), np.ones(24, bool)]

