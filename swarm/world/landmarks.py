"""Landmarks: 3D points with a hidden ground-truth id and a descriptor vector.

The descriptor is a random unit vector per landmark (float32); a sensor observes it with noise, so
matching between robots is a real, error-prone problem: with descriptor noise comparable to the
distance between descriptors, nearest-neighbour matching makes wrong associations.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Literal

import msgspec
import numpy as np


class LandmarkSet(msgspec.Struct, forbid_unknown_fields=True):
    """One block of landmarks in a scenario's ``world.landmarks`` list.

    kind ``box``: uniform in the box [low, high]. ``walls``: uniform on the four vertical walls of
    the rectangle [low.x, high.x] x [low.y, high.y], heights in [low.z, high.z]. ``plane``: uniform
    on the rectangle through ``origin`` spanned by ``u_axis`` and ``v_axis`` (lengths in ``size``).
    ``points``: the given ``points`` exactly.
    """

    kind: Literal["box", "walls", "plane", "points"] = "box"
    count: Annotated[int, msgspec.Meta(ge=0, le=1_000_000)] = 100
    low: tuple[float, float, float] = (-5.0, -5.0, 0.0)
    high: tuple[float, float, float] = (5.0, 5.0, 2.0)
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    u_axis: tuple[float, float, float] = (1.0, 0.0, 0.0)
    v_axis: tuple[float, float, float] = (0.0, 1.0, 0.0)
    size: tuple[float, float] = (1.0, 1.0)
    points: list[tuple[float, float, float]] = []


@dataclass(frozen=True, eq=False)
class Landmarks:
    """All landmarks of a world: points (M, 3), descriptors (M, D) float32, true ids (M,)."""

    points: np.ndarray
    desc: np.ndarray
    ids: np.ndarray

    def __len__(self) -> int:
        return len(self.points)


def _sample(block: LandmarkSet, rng: np.random.Generator) -> np.ndarray:
    lo, hi = np.asarray(block.low), np.asarray(block.high)
    n = block.count
    if block.kind == "points":
        return np.asarray(block.points, dtype=float).reshape(-1, 3)
    if block.kind == "box":
        return lo + (hi - lo) * rng.random((n, 3))
    if block.kind == "walls":
        w, h = hi[0] - lo[0], hi[1] - lo[1]
        s = rng.random(n) * 2 * (w + h)  # position along the perimeter
        z = lo[2] + (hi[2] - lo[2]) * rng.random(n)
        x = np.where(s < w, lo[0] + s, np.where(s < w + h, hi[0], np.where(s < 2 * w + h, hi[0] - (s - w - h), lo[0])))
        y = np.where(s < w, lo[1], np.where(s < w + h, lo[1] + (s - w), np.where(s < 2 * w + h, hi[1], hi[1] - (s - 2 * w - h))))
        return np.stack([x, y, z], -1)
    ab = rng.random((n, 2)) * np.asarray(block.size)
    u = np.asarray(block.u_axis, float)
    v = np.asarray(block.v_axis, float)
    return np.asarray(block.origin) + ab[:, :1] * u / np.linalg.norm(u) + ab[:, 1:] * v / np.linalg.norm(v)


def make_landmarks(blocks: list[LandmarkSet], descriptor_dim: int, rng: np.random.Generator) -> Landmarks:
    """Sample every block, then give each landmark an id 0..M-1 and a unit descriptor."""
    pts = [_sample(b, rng) for b in blocks]
    points = np.concatenate(pts, axis=0) if pts else np.zeros((0, 3))
    desc = rng.standard_normal((len(points), descriptor_dim))
    desc /= np.maximum(np.linalg.norm(desc, axis=1, keepdims=True), 1e-12)
    return Landmarks(points=points, desc=desc.astype(np.float32), ids=np.arange(len(points)))
