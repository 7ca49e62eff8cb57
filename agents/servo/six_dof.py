"""What the six-dof camera laws (IBVS, PBVS) share: points lifted to the target plane, the planar
pose, and the camera twist turned into the body's (004: the interaction matrix in the OpenCV
camera frame, section 2.3 for the plane)."""

from __future__ import annotations

from typing import Annotated

import msgspec
import numpy as np

from agents.geometry import Pos


class PlanarTargetParams(msgspec.Struct, forbid_unknown_fields=True):
    """The fields IBVS and PBVS share: the gain lambda, the goal view's plane (``goal_depth`` d*:
    distance from the goal camera to the target plane in m; ``goal_normal`` n* in the goal camera
    frame), the twist limits, the matcher's ratio and the camera."""

    lam: Pos = 0.5
    goal_depth: Pos = 1.0
    goal_normal: tuple[float, float, float] = (0.0, 0.0, 1.0)
    v_max: Pos = 0.5
    w_max: Pos = 0.5
    ratio: Annotated[float, msgspec.Meta(gt=0, le=1)] = 0.8
    camera: str = "camera"


def lift_to_plane(m: np.ndarray, n: np.ndarray, d: float) -> np.ndarray:
    """3D points (N, 3) of normalised rays m (N, 2) on the plane n^T X = d (004 section 2.3:
    n*^T m_bar* = d*, so X = d m / (n^T m), depth z = d / (n^T m))."""
    mh = np.column_stack([np.asarray(m, float), np.ones(len(m))])
    den = mh @ np.asarray(n, float).reshape(3)
    if np.any(den <= 1e-9):
        raise ValueError("lift_to_plane: a ray does not meet the plane in front of the camera (n^T m <= 0)")
    return d * mh / den[:, None]


def planar_pose(X_goal: np.ndarray, m_cur: np.ndarray) -> np.ndarray:
    """T_cur_goal (4, 4) from coplanar points X_goal (N, 3, goal camera frame) and their
    normalised coordinates in the current image (N >= 4), by the homography-based planar pose
    (cv2 SOLVEPNP_IPPE, then Levenberg-Marquardt refinement)."""
    import cv2

    if len(X_goal) < 4:
        raise ValueError(f"planar_pose: {len(X_goal)} points, at least 4 needed")
    obj = np.ascontiguousarray(X_goal, dtype=np.float64)
    img = np.ascontiguousarray(m_cur, dtype=np.float64)
    ok, rvec, tvec = cv2.solvePnP(obj, img, np.eye(3), None, flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        raise ValueError("planar_pose: no pose found")
    rvec, tvec = cv2.solvePnPRefineLM(obj, img, np.eye(3), None, rvec, tvec)
    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(rvec)[0]
    T[:3, 3] = tvec.ravel()
    return T


def camera_twist_to_body(twist_c: np.ndarray, T_body_camera: np.ndarray) -> np.ndarray:
    """The framework conversion for the 6-DOF laws: a camera twist (v_c, w_c), expressed in the
    OpenCV camera frame (the frame of 004's interaction matrix), -> the body twist (v_b, w_b) the
    ``free_camera`` body takes: w_b = R w_c, v_b = R v_c - w_b x p, with (R, p) = T_body_camera
    (the camera moves rigidly with the body). With ``mount: {look: body}`` it is the identity."""
    R, p = T_body_camera[:3, :3], T_body_camera[:3, 3]
    w_b = R @ np.asarray(twist_c[3:6], float)
    v_b = R @ np.asarray(twist_c[0:3], float) - np.cross(w_b, p)
    return np.concatenate([v_b, w_b])


def scale_twist(twist: np.ndarray, v_max: float, w_max: float) -> np.ndarray:
    """Scale the whole twist by one factor so |v| <= v_max and |w| <= w_max (keeps its direction,
    so the Lyapunov decrease of the unsaturated law is kept; the body would clip per axis)."""
    nv, nw = np.linalg.norm(twist[:3]), np.linalg.norm(twist[3:])
    s = min(1.0, v_max / nv if nv > 0 else 1.0, w_max / nw if nw > 0 else 1.0)
    return twist * s


def rotation_log(R: np.ndarray) -> np.ndarray:
    """theta u (3,) with R = exp([theta u]_x), theta in [0, pi]."""
    c = np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)
    th = float(np.arccos(c))
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if th < 1e-9:
        return 0.5 * w
    if np.pi - th < 1e-6:
        A = (R + np.eye(3)) / 2.0
        u = A[:, int(np.argmax(np.diag(A)))]
        return th * u / np.linalg.norm(u)
    return th * w / (2.0 * np.sin(th))

