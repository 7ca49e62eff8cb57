"""Pure geometry of one drawn frame (numpy only, tested on its own): quaternions for viser,
camera frustums from the intrinsics and the mount (cut at the floor for a camera that looks
down), fading trails, communication edges split by link state.

Frames: world x east, y north, z up; camera frames are OpenCV's (x right, y down, z forward), as
in swarm/sensing/pinhole.py.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from swarm.viz.colours import BACKGROUND


def wxyz(R: np.ndarray) -> np.ndarray:
    """Quaternions (n, 4) scalar-first of rotation matrices (n, 3, 3)."""
    import viser.transforms as vtf

    return np.asarray(vtf.SO3.from_matrix(np.asarray(R, dtype=float)).wxyz)


def frustum_corners(K: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Rays (4, 3) through the image corners, in the camera frame (OpenCV), with z = 1."""
    w, h = size
    uv1 = np.array([[0.0, 0.0, 1.0], [w, 0.0, 1.0], [w, h, 1.0], [0.0, h, 1.0]])
    return uv1 @ np.linalg.inv(K).T


def frustum_segments(T_world_camera: np.ndarray, K: np.ndarray, size: tuple[int, int], depth: float,
                     floor_z: float = 0.0, max_reach: float = 100.0) -> np.ndarray:
    """Line segments (n * 8, 2, 3) of n camera frustums: apex to the four image corners, and the
    corners' rectangle. The rays stop at depth ``depth`` (camera z), or on the floor z = floor_z
    when all four corner rays of that camera reach it within ``max_reach`` metres (a camera that
    looks down then shows its footprint on the floor)."""
    T = np.asarray(T_world_camera, dtype=float).reshape(-1, 4, 4)
    rays = frustum_corners(K, size)                        # (4, 3) camera frame, z = 1
    R, c = T[:, :3, :3], T[:, :3, 3]
    dirs = np.einsum("nij,kj->nki", R, rays)               # (n, 4, 3) world
    s = np.full(dirs.shape[:2], depth)                     # scale along each ray (z = s)
    dz = dirs[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        s_floor = (floor_z - c[:, None, 2]) / dz
    reach = s_floor * np.linalg.norm(dirs, axis=-1)
    hits = np.all((dz < -1e-9) & (s_floor > 0) & (reach <= max_reach), axis=1)
    s[hits] = s_floor[hits]
    corners = c[:, None, :] + s[..., None] * dirs          # (n, 4, 3)
    apex = np.repeat(c[:, None, :], 4, axis=1)
    spokes = np.stack([apex, corners], axis=2)             # (n, 4, 2, 3)
    rim = np.stack([corners, np.roll(corners, -1, axis=1)], axis=2)
    return np.concatenate([spokes, rim], axis=1).reshape(-1, 2, 3)


class Trails:
    """Ring buffer of the last ``length`` positions of N agents."""

    def __init__(self, n: int, length: int) -> None:
        self.length = max(int(length), 0)
        self.buf = np.zeros((max(self.length, 1), n, 3))
        self.count = 0
        self.head = 0

    def clear(self) -> None:
        self.count = 0
        self.head = 0

    def push(self, positions: np.ndarray) -> None:
        if self.length == 0:
            return
        self.buf[self.head] = positions
        self.head = (self.head + 1) % self.length
        self.count = min(self.count + 1, self.length)

    def ordered(self) -> np.ndarray:
        """(count, N, 3), oldest first."""
        if self.count == 0:
            return self.buf[:0]
        idx = (self.head - self.count + np.arange(self.count)) % self.length
        return self.buf[idx]

    def fill(self, history: np.ndarray) -> None:
        """Replace the contents by ``history`` (m, N, 3), oldest first (the replay)."""
        self.clear()
        for p in history[-self.length:] if self.length else ():
            self.push(p)


def trail_segments(history: np.ndarray, colours: np.ndarray, background: Sequence[int] = BACKGROUND) -> tuple[np.ndarray, np.ndarray]:
    """Segments (S, 2, 3) and per-vertex colours (S, 2, 3) uint8 of fading trails.

    ``history`` (m, N, 3) oldest first, ``colours`` (N, 3). The newest segment has the agent's
    colour; older ones blend linearly into ``background``.
    """
    m, n = history.shape[:2]
    if m < 2:
        return np.zeros((0, 2, 3)), np.zeros((0, 2, 3), np.uint8)
    seg = np.stack([history[:-1], history[1:]], axis=2)    # (m-1, N, 2, 3)
    age = np.arange(m, dtype=float) / (m - 1)              # 0 oldest .. 1 newest
    fade = np.stack([age[:-1], age[1:]], axis=1)           # (m-1, 2)
    col = np.asarray(colours, float)[None, :, None, :]
    bg = np.asarray(background, float)
    c = bg + (col - bg) * fade[:, None, :, None]
    return seg.reshape(-1, 2, 3), np.clip(np.rint(c), 0, 255).astype(np.uint8).reshape(-1, 2, 3)


def edge_states(edges: np.ndarray, delivered: Any, dropped: Any) -> dict[str, np.ndarray]:
    """Undirected agent pairs (E, 2), i < j, by link state at one step.

    ``dropped``: a message was lost on the pair (either way); ``delivered``: messages went and
    none was lost; ``idle``: an edge of the graph that carried nothing. Dropped pairs that are not
    edges of the graph (a unicast to a robot out of range) are drawn as dropped too.
    """
    def keys(x: Any) -> np.ndarray:
        a = np.asarray(x, dtype=np.int64).reshape(-1, 2)
        a = a[a[:, 0] != a[:, 1]]
        return np.unique(np.minimum(a[:, 0], a[:, 1]) * (1 << 31) + np.maximum(a[:, 0], a[:, 1]))

    e, drop, dlv = keys(edges), keys(dropped), keys(delivered)
    out = {
        "dropped": drop,
        "delivered": np.setdiff1d(np.intersect1d(dlv, e, assume_unique=True), drop, assume_unique=True),
        "idle": np.setdiff1d(e, np.union1d(drop, dlv), assume_unique=True),
    }
    return {k: np.stack([v >> 31, v & ((1 << 31) - 1)], axis=1) for k, v in out.items()}


def thin(history: np.ndarray, points: int) -> np.ndarray:
    """At most ``points`` rows of ``history`` (oldest first), evenly spaced, always the newest."""
    m = len(history)
    if m <= points or points < 2:
        return history
    step = int(np.ceil((m - 1) / (points - 1)))
    return history[::-1][::step][::-1]


def pair_segments(positions: np.ndarray, pairs: np.ndarray, lift: float = 0.0) -> np.ndarray:
    p = np.asarray(positions, float) + np.array([0.0, 0.0, lift])
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    return np.stack([p[pairs[:, 0]], p[pairs[:, 1]]], axis=1)

