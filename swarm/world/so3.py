"""Small SO(3) helpers, vectorised over a leading batch axis (skew, rot_z and wrap are those of
agents.geometry, the one home of the geometry agents and swarm share)."""

from __future__ import annotations

import numpy as np

from agents.geometry import rot_z, skew, wrap

__all__ = ["expm_so3", "make_T", "orthonormalise", "rot_z", "rpy_to_R", "skew", "wrap"]


def expm_so3(w: np.ndarray) -> np.ndarray:
    """Rodrigues' formula: exp(sk(w)) for w (..., 3)."""
    w = np.asarray(w, dtype=float)
    th = np.linalg.norm(w, axis=-1)[..., None, None]
    s = skew(w)
    small = th < 1e-8
    th_safe = np.where(small, 1.0, th)
    a = np.where(small, 1.0 - th**2 / 6.0, np.sin(th_safe) / th_safe)
    b = np.where(small, 0.5 - th**2 / 24.0, (1.0 - np.cos(th_safe)) / th_safe**2)
    eye = np.broadcast_to(np.eye(3), s.shape)
    return eye + a * s + b * (s @ s)


def orthonormalise(R: np.ndarray) -> np.ndarray:
    """Nearest rotation (polar decomposition through the SVD), batch-wise."""
    u, _, vt = np.linalg.svd(R)
    d = np.sign(np.linalg.det(u @ vt))
    u[..., :, -1] *= d[..., None]
    return u @ vt


def rpy_to_R(rpy: np.ndarray) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) for rpy (..., 3)."""
    rpy = np.asarray(rpy, dtype=float)
    r, p, y = rpy[..., 0], rpy[..., 1], rpy[..., 2]
    cr, sr, cp, sp = np.cos(r), np.sin(r), np.cos(p), np.sin(p)
    z, o = np.zeros_like(r), np.ones_like(r)
    rx = np.stack([np.stack([o, z, z], -1), np.stack([z, cr, -sr], -1), np.stack([z, sr, cr], -1)], -2)
    ry = np.stack([np.stack([cp, z, sp], -1), np.stack([z, o, z], -1), np.stack([-sp, z, cp], -1)], -2)
    return rot_z(y) @ ry @ rx


def make_T(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Homogeneous transforms from R (..., 3, 3) and t (..., 3)."""
    R = np.asarray(R, dtype=float)
    T = np.zeros(R.shape[:-2] + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = t
    T[..., 3, 3] = 1.0
    return T
