"""Plane-induced homography: from pose, normalised DLT, robust estimation, planar-motion form,
decomposition with the n^T m > 0 test and depths, and the parallel-floor similarity form.

Conventions. x2 ~ H x1 (image 1 -> image 2), (R, t) = T_c2_c1 (X2 = R X1 + t), plane
n^T X1 = d in camera 1 with d > 0 (n points from camera 1 towards the plane). Then
H = K2 (R + t n^T / d) K1^-1: 004_d58e16c6768b035c.txt section 2.3, "H = R + x n*^T / d*",
with * = our camera 1 and x = our t. The deck (000_591438af36df7527.txt, slides "H: Homography"
and "Nonholonomic Homography based") writes H = K (R - t n^T / d) K^-1: the same matrix with
the opposite sign on t n^T / d (see ``planar_motion_homography`` for its frame).
"""

from __future__ import annotations

import cv2
import numpy as np

from .camera_geometry import check_points, hartley_normalization, to_homogeneous

__all__ = [
    "homography_from_pose",
    "homography_dlt",
    "estimate_homography_robust",
    "transfer",
    "planar_motion_homography",
    "planar_motion_from_homography",
    "decompose_homography",
    "relative_depths",
    "similarity_homography",
    "similarity_parameters",
]


def homography_from_pose(
    K1: np.ndarray, K2: np.ndarray, T_c2_c1: np.ndarray, n: np.ndarray, d: float
) -> np.ndarray:
    """H = K2 (R + t n^T / d) K1^-1 (004 section 2.3); n unit normal in camera 1, n^T X1 = d."""
    if not d > 0:
        raise ValueError(f"plane distance d must be > 0, got {d}")
    n = np.asarray(n, dtype=float).reshape(3)
    R, t = T_c2_c1[:3, :3], T_c2_c1[:3, 3]
    return K2 @ (R + np.outer(t, n) / d) @ np.linalg.inv(K1)


def transfer(H: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Map (N, 2) points through H (x' ~ H x)."""
    x = check_points("x", x, 2)
    y = to_homogeneous(x) @ np.asarray(H, dtype=float).T
    return y[:, :2] / y[:, 2:3]


def _check_not_collinear(name: str, x: np.ndarray) -> None:
    c = x - x.mean(axis=0)
    s = np.linalg.svd(c, compute_uv=False)
    if s[0] < 1e-12 or s[1] < 1e-9 * s[0]:
        raise ValueError(f"{name}: points are collinear (or coincide): homography is undefined")


def homography_dlt(x1: np.ndarray, x2: np.ndarray, form: str = "svd") -> np.ndarray:
    """Normalised DLT for x2 ~ H x1 from N >= 4 matches; returns H with H[2, 2] = 1.

    form="svd": 2N x 9 system A h = 0, h = last right singular vector.
    form="h33": the 8-unknown form of 004 section 2.3: H_n = [[h1 h2 h3], [h4 h5 h6], [h7 h8 1]],
    M_j = [[x*, y*, 1, 0, 0, 0, -x* x, -y* x], [0, 0, 0, x*, y*, 1, -x* y, -y* y]],
    M h = m (least squares), with (x*, y*) in image 1 and (x, y) in image 2. It cannot represent
    h33 = 0 (a plane through camera 1's principal point at infinity), which the SVD form can.
    Both run on Hartley-normalised points. ValueError for < 4 points, NaN, collinear points.
    """
    x1 = check_points("x1", x1, 2, 4)
    x2 = check_points("x2", x2, 2, 4)
    if x1.shape != x2.shape:
        raise ValueError(f"x1 and x2 must have the same shape, got {x1.shape} and {x2.shape}")
    _check_not_collinear("x1", x1)
    _check_not_collinear("x2", x2)
    n1, T1 = hartley_normalization(x1)
    n2, T2 = hartley_normalization(x2)
    xs, ys = n1[:, 0], n1[:, 1]
    xd, yd = n2[:, 0], n2[:, 1]
    z, o = np.zeros_like(xs), np.ones_like(xs)
    if form == "svd":
        A = np.vstack(
            [
                np.column_stack([xs, ys, o, z, z, z, -xs * xd, -ys * xd, -xd]),
                np.column_stack([z, z, z, xs, ys, o, -xs * yd, -ys * yd, -yd]),
            ]
        )
        if A.shape[0] < 9:  # pad with a zero row: same null space, square SVD
            A = np.vstack([A, np.zeros((9 - A.shape[0], 9))])
        _, S, Vt = np.linalg.svd(A, full_matrices=False)
        if S[7] < 1e-10 * S[0]:
            raise ValueError("degenerate configuration for the homography (rank < 8): collinear points")
        Hn = Vt[-1].reshape(3, 3)
    elif form == "h33":
        M = np.vstack(
            [
                np.column_stack([xs, ys, o, z, z, z, -xs * xd, -ys * xd]),
                np.column_stack([z, z, z, xs, ys, o, -xs * yd, -ys * yd]),
            ]
        )
        m = np.concatenate([xd, yd])
        h, _, rank, _ = np.linalg.lstsq(M, m, rcond=None)
        if rank < 8:
            raise ValueError("degenerate configuration for the homography (rank < 8): collinear points")
        Hn = np.append(h, 1.0).reshape(3, 3)
    else:
        raise ValueError(f"form must be 'svd' or 'h33', got {form!r}")
    H = np.linalg.inv(T2) @ Hn @ T1
    if abs(H[2, 2]) < 1e-12:
        return H / np.linalg.norm(H)
    return H / H[2, 2]


def estimate_homography_robust(
    x1: np.ndarray, x2: np.ndarray, method: str = "ransac", threshold: float = 3.0,
    rng: np.random.Generator | None = None, confidence: float = 0.995, max_iters: int = 2000,
) -> tuple[np.ndarray, np.ndarray]:
    """Robust H (x2 ~ H x1) through OpenCV's USAC (cv2.findHomography with
    :func:`agents.vision.fundamental.usac_params`: 4-point samples, reprojection-error inliers
    below ``threshold`` pixels); method "ransac", "magsac" or "lmeds". Returns (H with
    H[2, 2] = 1, inlier mask (N,) bool).

    The samples are drawn from a generator seeded by one draw of ``rng`` (None: the same fixed
    seed every call); OpenCV's global RNG is not touched. ValueError for fewer than 4 matches,
    collinear points, or no model."""
    from .fundamental import usac_params

    x1 = check_points("x1", x1, 2, 4)
    x2 = check_points("x2", x2, 2, 4)
    if x1.shape != x2.shape:
        raise ValueError(f"x1 and x2 must have the same shape, got {x1.shape} and {x2.shape}")
    params = usac_params(method, threshold, confidence, max_iters, rng)
    _check_not_collinear("x1", x1)
    try:
        H, mask = cv2.findHomography(x1, x2, params)
    except cv2.error as e:
        raise ValueError(f"no homography found ({str(e).strip().splitlines()[-1]})") from None
    if H is None or mask is None or abs(H[2, 2]) < 1e-300:
        raise ValueError("no homography found (degenerate or too few inliers)")
    return H / H[2, 2], mask.ravel().astype(bool)


# --- planar motion (000) ------------------------------------------------------------------


def planar_motion_homography(
    x: float, z: float, phi: float, n: np.ndarray, d: float, alpha_x: float, alpha_y: float
) -> np.ndarray:
    """Homography of a robot moving on the floor, 000 "Nonholonomic Homography based" slide.

    h11 = cos(phi) + (x cos(phi) + z sin(phi)) nx/d,    h12 = ax/ay (x cos(phi) + z sin(phi)) ny/d,
    h13 = ax (sin(phi) + (x cos(phi) + z sin(phi)) nz/d), h21 = h23 = 0, h22 = 1,
    h31 = (-sin(phi) + (-x sin(phi) + z cos(phi)) nx/d)/ax, h32 = (-x sin(phi) + z cos(phi)) ny/(ay d),
    h33 = cos(phi) + (-x sin(phi) + z cos(phi)) nz/d.

    Derivation (the slide has no figure; we fixed the frames so that the formula is geometric,
    and test it against projected points): it is H = K (R - t n^T/d) K^-1 with K = diag(ax, ay, 1)
    (pixels relative to the principal point), R = R_y(phi) = [[c, 0, s], [0, 1, 0], [-s, 0, c]] and
    t = -R (x, 0, z)^T. Let the target camera (the goal image) have OpenCV axes; the current camera
    sits at (x, 0, z) in the target camera frame (x lateral right, z forward, both cameras at the
    same height) with heading phi counter-clockwise seen from above (xdot = -v sin phi,
    zdot = v cos phi). Then X_cur = R (X_tgt - (x, 0, z)), and for a plane n^T X_tgt = -d (n in the
    target camera frame, pointing from the plane towards the target camera, d > 0 its distance)
    X_cur = (R + R (x,0,z) n^T / d) X_tgt = (R - t n^T/d) X_tgt. So H maps target-image points to
    current-image points (centred pixels): p_cur ~ H p_tgt, and H = I at the goal.
    Use ``planar_pose_in_target_frame`` to get (x, z, phi) from framework poses.
    """
    nx, ny, nz = np.asarray(n, dtype=float).reshape(3)
    c, s = np.cos(phi), np.sin(phi)
    a = x * c + z * s
    b = -x * s + z * c
    return np.array(
        [
            [c + a * nx / d, alpha_x / alpha_y * a * ny / d, alpha_x * (s + a * nz / d)],
            [0.0, 1.0, 0.0],
            [(-s + b * nx / d) / alpha_x, b * ny / (alpha_y * d), c + b * nz / d],
        ]
    )


def planar_motion_from_homography(
    H: np.ndarray, n: np.ndarray, d: float, alpha_x: float, alpha_y: float
) -> tuple[float, float, float]:
    """Invert ``planar_motion_homography``: (x, z, phi) from H (scaled so that h22 = 1).

    With a = x cos + z sin, b = -x sin + z cos, the six non-trivial entries are linear in
    (cos phi, sin phi, a, b); we solve them by least squares, take phi = atan2(sin, cos) and
    (x, z) = R(phi) (a, b). Raises ValueError if the plane gives no information
    (rank < 4, e.g. n = 0) or H is not a planar-motion homography (h22 = 0).
    """
    H = np.asarray(H, dtype=float)
    if abs(H[1, 1]) < 1e-12:
        raise ValueError("h22 = 0: not a planar-motion homography")
    H = H / H[1, 1]
    nx, ny, nz = np.asarray(n, dtype=float).reshape(3)
    M11, M12, M13 = H[0, 0], H[0, 1] * alpha_y / alpha_x, H[0, 2] / alpha_x
    M31, M32, M33 = H[2, 0] * alpha_x, H[2, 1] * alpha_y, H[2, 2]
    A = np.array(
        [
            [1.0, 0.0, nx / d, 0.0],  # M11 = c + a nx/d
            [0.0, 0.0, ny / d, 0.0],  # M12 = a ny/d
            [0.0, 1.0, nz / d, 0.0],  # M13 = s + a nz/d
            [0.0, -1.0, 0.0, nx / d],  # M31 = -s + b nx/d
            [0.0, 0.0, 0.0, ny / d],  # M32 = b ny/d
            [1.0, 0.0, 0.0, nz / d],  # M33 = c + b nz/d
        ]
    )
    rhs = np.array([M11, M12, M13, M31, M32, M33])
    sol, _, rank, _ = np.linalg.lstsq(A, rhs, rcond=None)
    if rank < 4:
        raise ValueError("the plane normal gives too few constraints to recover (x, z, phi)")
    c, s, a, b = sol
    phi = float(np.arctan2(s, c))
    cp, sp = np.cos(phi), np.sin(phi)
    return float(cp * a - sp * b), float(sp * a + cp * b), phi


# --- decomposition (004) ------------------------------------------------------------------


def decompose_homography(
    H: np.ndarray, K: np.ndarray, m_ref: np.ndarray | None = None
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Decompose H (pixels, x2 ~ H x1) into [(R, t/d, n), ...] with cv2.decomposeHomographyMat.

    If ``m_ref`` (N, 2 normalised coordinates of plane points in image 1) is given, keep only the
    solutions with n^T m > 0 for all points (004 section 2.3: n*^T m_bar* = d* > 0, hence
    n*^T m_j > 0); this leaves two in general, which a third view or another sensor resolves (004).
    R and t/d are T_c2_c1, n is in camera 1 (our convention, the same as OpenCV's).
    """
    K = np.asarray(K, dtype=float)
    _, Rs, ts, ns = cv2.decomposeHomographyMat(np.asarray(H, dtype=float), K)
    sols = [(R, t.ravel(), nn.ravel()) for R, t, nn in zip(Rs, ts, ns)]
    if m_ref is not None:
        m = to_homogeneous(check_points("m_ref", m_ref, 2))
        sols = [s for s in sols if np.all(m @ s[2] > 0)]
    return sols


def relative_depths(m_ref: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Depths of plane points in camera 1 in units of d: lambda_j = z_j / d = 1 / (m_j^T n)
    (004 section 2.3), with m_j = (x, y, 1) normalised coordinates (N, 2)."""
    m = to_homogeneous(check_points("m_ref", m_ref, 2))
    den = m @ np.asarray(n, dtype=float).reshape(3)
    if np.any(den <= 0):
        raise ValueError("n^T m <= 0 for some point: wrong normal or point not on the plane")
    return 1.0 / den


# --- camera parallel to the floor (000, flying camera) -------------------------------------


def similarity_homography(x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """Constrained homography of a camera flying parallel to the floor (000, "Multi robot control
    with flying camera (H)": h31 = h32 = 0, H_nonrigid = [[s c, s s, h13], [-s s, s c, h23], [0,0,1]]),
    x2 ~ H x1, estimated in closed form by linear least squares from N >= 2 points:
    x' = a x + b y + h13, y' = -b x + a y + h23 with a = s cos(phi), b = s sin(phi).

    Points in normalised or centred pixel coordinates (with K of square pixels, the similarity
    holds in pixels too). ValueError for < 2 points, NaN, or coincident points.
    """
    x1 = check_points("x1", x1, 2, 2)
    x2 = check_points("x2", x2, 2, 2)
    if x1.shape != x2.shape:
        raise ValueError(f"x1 and x2 must have the same shape, got {x1.shape} and {x2.shape}")
    c1, c2 = x1.mean(axis=0), x2.mean(axis=0)
    p, q = x1 - c1, x2 - c2
    den = np.sum(p**2)
    if den < 1e-18:
        raise ValueError("x1: all points coincide: the similarity is undefined")
    # closed form of the centred least-squares problem
    a = np.sum(p[:, 0] * q[:, 0] + p[:, 1] * q[:, 1]) / den
    b = np.sum(p[:, 1] * q[:, 0] - p[:, 0] * q[:, 1]) / den
    A = np.array([[a, b], [-b, a]])
    tx, ty = c2 - A @ c1
    return np.array([[a, b, tx], [-b, a, ty], [0.0, 0.0, 1.0]])


def similarity_parameters(H: np.ndarray) -> tuple[float, float, float, float]:
    """(s, phi, h13, h23) of H = [[s c, s s, h13], [-s s, s c, h23], [0, 0, 1]] (000)."""
    H = np.asarray(H, dtype=float) / H[2, 2]
    a, b = 0.5 * (H[0, 0] + H[1, 1]), 0.5 * (H[0, 1] - H[1, 0])
    return float(np.hypot(a, b)), float(np.arctan2(b, a)), float(H[0, 2]), float(H[1, 2])
