"""The small geometry shared by behaviours (agents/) and the world side (swarm/): angles,
rotations, the cross-product matrix, pixel normalisation, action clipping, and the constrained
number types of Params and config structs.

Conventions (DESIGN.md): angles in rad, counter-clockwise positive; ``rot_z(yaw)`` and
``rot2(theta)`` rotate counter-clockwise about +z (active: ``rot2(theta) @ v`` turns v by theta);
pixels (u, v) with K = [[ax, s, u0], [0, ay, v0], [0, 0, 1]]. Everything is vectorised over leading
batch axes where the docstring shows ``...``. Imports numpy and msgspec only, so ``swarm`` and
``agents`` can both use it without either importing the other.
"""

from __future__ import annotations

import math
from typing import Annotated

import msgspec
import numpy as np

__all__ = [
    "NonNeg", "Pos", "PosInt", "Prob",
    "wrap", "rot2", "rot_z", "skew", "normalize_pixels", "clip_action",
]

Pos = Annotated[float, msgspec.Meta(gt=0)]
"""A float > 0 (a gain, a limit, a duration)."""
NonNeg = Annotated[float, msgspec.Meta(ge=0)]
"""A float >= 0 (a noise level, a gain that may be off)."""
PosInt = Annotated[int, msgspec.Meta(gt=0)]
"""An int > 0 (a count, a period in steps)."""
Prob = Annotated[float, msgspec.Meta(ge=0, le=1)]
"""A probability or a fraction in [0, 1]."""

_TWO_PI = 2.0 * math.pi


def wrap(a: float | np.ndarray) -> float | np.ndarray:
    """Angle(s) wrapped to (-pi, pi]: ``pi - ((pi - a) mod 2 pi)``, the mod with the sign of the
    divisor (numpy's and Python's float rule alike, so a scalar, taken on the fast Python path,
    gives the same bits as the same value in an array). A scalar gives a float, an array an array
    of the same shape."""
    if isinstance(a, (float, int)):  # np.float64 is a float: same operation, same bits
        return float(math.pi - (math.pi - a) % _TWO_PI)
    out = np.pi - np.mod(np.pi - np.asarray(a, dtype=float), _TWO_PI)
    return float(out) if out.ndim == 0 else out


def wrap_atan2(a: float) -> float:
    """The angle of ``wrap`` as atan2(sin a, cos a): equal to within an ulp, not to the bit. Only
    the FoV homography laws use it; their recorded trajectories depend on its last bit (switching
    them to ``wrap`` changes the servo_fov hashes, nothing measurable)."""
    return float(np.arctan2(np.sin(a), np.cos(a)))


def rot2(theta: float) -> np.ndarray:
    """The 2x2 rotation by theta (counter-clockwise): [[c, -s], [s, c]]."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def rot_z(yaw: float | np.ndarray) -> np.ndarray:
    """Rotation about +z by yaw: (...,) -> (..., 3, 3)."""
    yaw = np.asarray(yaw, dtype=float)
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.zeros(yaw.shape + (3, 3))
    R[..., 0, 0], R[..., 0, 1] = c, -s
    R[..., 1, 0], R[..., 1, 1] = s, c
    R[..., 2, 2] = 1.0
    return R


def skew(w: np.ndarray) -> np.ndarray:
    """The cross-product matrix [w]_x, with skew(w) @ v == np.cross(w, v): (..., 3) -> (..., 3, 3)."""
    w = np.asarray(w, dtype=float)
    if w.shape[-1:] != (3,):
        raise ValueError(f"skew: expected (..., 3), got {w.shape}")
    z = np.zeros(w.shape[:-1])
    return np.stack(
        [
            np.stack([z, -w[..., 2], w[..., 1]], -1),
            np.stack([w[..., 2], z, -w[..., 0]], -1),
            np.stack([-w[..., 1], w[..., 0], z], -1),
        ],
        -2,
    )


def normalize_pixels(K: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Pixels (N, 2) -> normalised image coordinates (N, 2): (x, y) of K^-1 [u v 1]^T."""
    uv = np.asarray(uv, dtype=float).reshape(-1, 2)
    m = np.hstack([uv, np.ones((uv.shape[0], 1))]) @ np.linalg.inv(np.asarray(K, dtype=float)).T
    return m[:, :2] / m[:, 2:3]


def clip_action(v: float, w: float, v_max: float, w_max: float) -> np.ndarray:
    """A unicycle action (v, w) with |v| <= v_max and |w| <= w_max, as a float array (2,)."""
    return np.array([float(np.clip(v, -v_max, v_max)), float(np.clip(w, -w_max, w_max))])
