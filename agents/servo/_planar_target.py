"""Helpers shared by the servo_b laws (FoV homography, visual memory, IBVS, PBVS).

* ``match_readings``: correspondences between two camera readings by descriptor only (mutual
  nearest neighbours with Lowe's ratio test), never by true ids.
* ``centred_pixels``: the deck's image frame for planar-motion homographies: pixels relative to
  the principal point, OpenCV axes (u right, v down), K = diag(ax, ay, 1) after centring
  (000_591438af36df7527.txt, "Nonholonomic Homography based" slide; agents/vision/homography.py,
  ``planar_motion_homography``, derives that frame).
* ``planar_homography``: H with p_cur ~ H p_goal in centred pixels, scaled so that h22 = 1 (the
  planar-motion form [[h11, h12, h13], [0, 1, 0], [h31, h32, h33]]).
* ``image_error``: the mean pixel distance of matched points, epsilon of the "Long term
  navigation" slide.
"""

from __future__ import annotations

import numpy as np

from agents.observations import CameraReading
from agents.servo._ground import centred_pixels  # noqa: F401 - one frame conversion for every servo law
from agents.vision import features
from agents.vision.homography import estimate_homography_robust, homography_dlt


def match_descriptors(d1: np.ndarray, d2: np.ndarray, ratio: float = 0.8) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i1, i2), sorted by i1, of mutual nearest neighbours (exact L2) passing Lowe's
    ratio test best < ratio * max(second, 1e-12), so an exact match passes even when duplicated
    (:func:`agents.vision.features.match_descriptors`)."""
    m = features.match_descriptors(d1, d2, metric="exact", mutual=True, ratio=ratio, ratio_floor=1e-12)
    return m.idx1, m.idx2


def match_readings(a: CameraReading, b: CameraReading, ratio: float = 0.8) -> tuple[np.ndarray, np.ndarray]:
    """Matched pixel coordinates (N, 2), (N, 2) of two camera readings, by descriptor."""
    i1, i2 = match_descriptors(a.desc, b.desc, ratio)
    return np.asarray(a.uv, float)[i1], np.asarray(b.uv, float)[i2]


def planar_homography(p_goal: np.ndarray, p_cur: np.ndarray, robust: bool = False,
                      threshold: float = 2.0, rng: np.random.Generator | None = None) -> np.ndarray:
    """H (3, 3) with p_cur ~ H p_goal (centred pixels), scaled so that h22 = 1.

    Least-squares normalised DLT (agents/vision/homography.py) on all matches, or RANSAC first
    (its samples drawn from ``rng``; None: a fixed seed) and the DLT on its inliers when
    ``robust``. ValueError with fewer than 4 matches.
    """
    if len(p_goal) < 4:
        raise ValueError(f"planar_homography: {len(p_goal)} matches, at least 4 needed")
    if robust and len(p_goal) >= 6:
        _, inl = estimate_homography_robust(p_goal, p_cur, "ransac", threshold, rng=rng)
        if inl.sum() >= 4:
            p_goal, p_cur = p_goal[inl], p_cur[inl]
    H = homography_dlt(p_goal, p_cur)
    if abs(H[1, 1]) < 1e-12:
        raise ValueError("planar_homography: h22 = 0, not a planar-motion homography")
    return H / H[1, 1]


def image_error(p_key: np.ndarray, p_cur: np.ndarray) -> float:
    """epsilon = (1/r) sum_j ||p_j - p_key,j|| (000, "Long term navigation", switching condition)."""
    if len(p_key) == 0:
        return float("inf")
    return float(np.mean(np.linalg.norm(np.asarray(p_cur) - np.asarray(p_key), axis=1)))


# --- 6-DOF camera (IBVS / PBVS) ------------------------------------------------------------


def normalised(uv: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Pixels (N, 2) -> normalised image coordinates (x, y) = K^-1 (u, v, 1) (OpenCV axes)."""
    uv = np.asarray(uv, float)
    m = np.column_stack([uv, np.ones(len(uv))]) @ np.linalg.inv(np.asarray(K, float)).T
    return m[:, :2] / m[:, 2:3]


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

