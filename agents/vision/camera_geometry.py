"""Pinhole camera helpers shared by the vision modules.

Conventions (DESIGN.md): camera frame is OpenCV (x right, y down, z forward); poses are 4x4
``T_a_b`` (frame b expressed in a); points are (N, 2) / (N, 3) rows; pixels (u, v) with
K = [[ax, s, u0], [0, ay, v0], [0, 0, 1]].

For two views we use ``T_c2_c1`` (camera 1 expressed in camera 2), i.e. X2 = R X1 + t.

Examples
--------
>>> K = intrinsics(500.0, 500.0, 320.0, 240.0)
>>> T = look_at(np.array([0.0, -3.0, 1.0]), np.array([0.0, 0.0, 0.0]))
>>> uv, depth = project_points(K, T, np.array([[0.0, 0.0, 0.0]]))
"""

from __future__ import annotations

import numpy as np

from agents import geometry
from agents.geometry import skew, wrap

__all__ = [
    "intrinsics",
    "skew",
    "to_homogeneous",
    "from_homogeneous",
    "make_pose",
    "invert_pose",
    "relative_pose",
    "look_at",
    "projection_matrix",
    "project_points",
    "normalize_pixels",
    "check_points",
    "check_finite",
    "hartley_normalization",
    "planar_pose_in_target_frame",
]


def check_finite(name: str, a: np.ndarray) -> None:
    """Raise ValueError if ``a`` holds NaN or infinity."""
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains NaN or infinite values")


def check_points(name: str, pts: np.ndarray, dim: int, min_count: int = 1) -> np.ndarray:
    """Return ``pts`` as float (N, dim); raise ValueError naming the problem otherwise."""
    a = np.asarray(pts, dtype=float)
    if a.ndim != 2 or a.shape[1] != dim:
        raise ValueError(f"{name} must have shape (N, {dim}), got {a.shape}")
    if a.shape[0] < min_count:
        raise ValueError(f"{name}: too few points ({a.shape[0]} given, at least {min_count} needed)")
    check_finite(name, a)
    return a


def null_vector(A: np.ndarray, rank: int, tol: float, problem: str) -> np.ndarray:
    """Unit vector spanning the null space of the design matrix A (n, m), which must have rank
    ``rank`` = m - 1; otherwise a ValueError naming ``problem`` and the rank found. Fewer rows
    than columns are padded with zero rows (same null space, square SVD)."""
    m = A.shape[1]
    if A.shape[0] < m:
        A = np.vstack([A, np.zeros((m - A.shape[0], m))])
    _, S, Vt = np.linalg.svd(A, full_matrices=False)
    if S[rank - 1] < tol * S[0]:
        found = int(np.sum(S > tol * S[0]))
        raise ValueError(f"degenerate configuration for {problem} (rank {found} < {rank})")
    return Vt[-1]


def intrinsics(ax: float, ay: float, u0: float, v0: float, skew_coef: float = 0.0) -> np.ndarray:
    """Camera matrix K = [[ax, s, u0], [0, ay, v0], [0, 0, 1]]."""
    return np.array([[ax, skew_coef, u0], [0.0, ay, v0], [0.0, 0.0, 1.0]])


def to_homogeneous(pts: np.ndarray) -> np.ndarray:
    """(N, d) -> (N, d+1) with a trailing column of ones."""
    pts = np.asarray(pts, dtype=float)
    return np.hstack([pts, np.ones((pts.shape[0], 1))])


def from_homogeneous(pts: np.ndarray) -> np.ndarray:
    """(N, d+1) -> (N, d), dividing by the last coordinate."""
    pts = np.asarray(pts, dtype=float)
    return pts[:, :-1] / pts[:, -1:]


def make_pose(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """4x4 homogeneous transform from rotation R (3x3) and translation t (3,)."""
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = np.asarray(t, dtype=float).reshape(3)
    return T


def invert_pose(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid 4x4 transform."""
    R, t = T[:3, :3], T[:3, 3]
    return make_pose(R.T, -R.T @ t)


def relative_pose(T_world_c1: np.ndarray, T_world_c2: np.ndarray) -> np.ndarray:
    """T_c2_c1: camera 1 expressed in camera 2 (X2 = R X1 + t)."""
    return invert_pose(T_world_c2) @ T_world_c1


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray | None = None) -> np.ndarray:
    """T_world_camera of an OpenCV camera at ``eye`` looking at ``target``.

    ``up`` is the world direction that appears up in the image (default +z, world z up);
    the camera y axis (down in the image) points opposite to it.
    """
    eye = np.asarray(eye, dtype=float)
    target = np.asarray(target, dtype=float)
    up = np.array([0.0, 0.0, 1.0]) if up is None else np.asarray(up, dtype=float)
    z = target - eye
    nz = np.linalg.norm(z)
    if nz < 1e-12:
        raise ValueError("look_at: eye and target coincide")
    z /= nz
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:
        # looking along the up vector: pick any perpendicular
        x = np.cross(z, np.array([0.0, 1.0, 0.0]))
        if np.linalg.norm(x) < 1e-9:
            x = np.cross(z, np.array([1.0, 0.0, 0.0]))
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return make_pose(np.column_stack([x, y, z]), eye)


def projection_matrix(K: np.ndarray, T_world_camera: np.ndarray) -> np.ndarray:
    """3x4 P = K [R | t] with [R | t] = inv(T_world_camera)[:3] (world -> camera)."""
    T_cw = invert_pose(T_world_camera)
    return K @ T_cw[:3, :]


def project_points(
    K: np.ndarray, T_world_camera: np.ndarray, pts_world: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Project world points (N, 3); returns pixels (N, 2) and depths z_camera (N,)."""
    X = check_points("pts_world", pts_world, 3)
    T_cw = invert_pose(T_world_camera)
    Xc = X @ T_cw[:3, :3].T + T_cw[:3, 3]
    z = Xc[:, 2]
    uvw = Xc @ np.asarray(K, dtype=float).T
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = uvw[:, :2] / uvw[:, 2:3]
    return uv, z


def normalize_pixels(K: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Pixels (N, 2) -> normalised image coordinates (N, 2), i.e. K^-1 [u v 1]^T (agents.geometry),
    with the points checked (shape, finite)."""
    return geometry.normalize_pixels(K, check_points("uv", uv, 2))


def hartley_normalization(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hartley's isotropic normalisation of (N, 2) points.

    Returns (normalised points (N, 2), T 3x3) with centroid 0 and mean distance sqrt(2):
    x_n = T x. Raises ValueError if all points coincide.
    """
    pts = np.asarray(pts, dtype=float)
    c = pts.mean(axis=0)
    d = np.sqrt(((pts - c) ** 2).sum(axis=1)).mean()
    if d < 1e-12:
        raise ValueError("all points coincide: cannot normalise")
    s = np.sqrt(2.0) / d
    T = np.array([[s, 0.0, -s * c[0]], [0.0, s, -s * c[1]], [0.0, 0.0, 1.0]])
    return (pts - c) * s, T


def planar_pose_in_target_frame(
    pose_xytheta: np.ndarray, target_xytheta: np.ndarray
) -> tuple[float, float, float]:
    """Convert framework poses (x, y, theta) into the deck's planar frame of the target.

    The deck (000_591438af36df7527.txt, H-based and TT-based slides) writes the robot pose as
    (x, z, phi) in the target robot's frame with x lateral (to the right of the target heading),
    z forward (along the target heading) and phi counter-clockwise seen from above, so that the
    unicycle reads xdot = -v sin(phi), zdot = v cos(phi). The TT slides call the same forward
    coordinate y. Returns (x_lateral_right, z_forward, phi).
    """
    x, y, th = np.asarray(pose_xytheta, dtype=float).reshape(3)
    xt, yt, tht = np.asarray(target_xytheta, dtype=float).reshape(3)
    dx, dy = x - xt, y - yt
    fwd = np.cos(tht) * dx + np.sin(tht) * dy
    left = -np.sin(tht) * dx + np.cos(tht) * dy
    return float(-left), float(fwd), float(wrap(th - tht))
