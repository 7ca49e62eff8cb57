"""Fundamental matrix: own normalised 8-point, robust estimation (OpenCV's USAC, seeded from a
numpy Generator), epipoles.

Source: 000_591438af36df7527.txt, slide "FM: Fundamental Matriz": x'^T F x = 0, the row
(x'x, x'y, x', y'x, y'y, y', x, y, 1) . f = 0 per match, f = smallest right singular vector of A
(8 points, up to scale), and F = K2^-T [t]_x R K1^-1.

Convention: x1 in image 1, x2 in image 2, x2^T F x1 = 0; (R, t) = T_c2_c1 (X2 = R X1 + t).
Epipoles (000, "Multi robot control based on epipoles": null spaces of F and F^T):
e1 (image 1, the image of camera 2's centre) with F e1 = 0, e2 (image 2) with F^T e2 = 0.
"""

from __future__ import annotations

import cv2
import numpy as np

from .camera_geometry import check_points, hartley_normalization, null_vector, skew, to_homogeneous

__all__ = [
    "fundamental_from_pose",
    "eight_point",
    "eight_point_many",
    "segments",
    "usac_params",
    "estimate_fundamental_robust",
    "epipoles",
    "epipolar_residuals",
    "sampson_distance",
    "sampson_distance_many",
    "enforce_rank2",
]


def fundamental_from_pose(K1: np.ndarray, K2: np.ndarray, T_c2_c1: np.ndarray) -> np.ndarray:
    """F = K2^-T [t]_x R K1^-1 (000, FM slide), normalised to unit Frobenius norm.

    Raises ValueError for coincident camera centres (t = 0: F is undefined).
    """
    R, t = T_c2_c1[:3, :3], T_c2_c1[:3, 3]
    if np.linalg.norm(t) < 1e-12:
        raise ValueError("coincident camera centres: the fundamental matrix is undefined")
    F = np.linalg.inv(K2).T @ skew(t) @ R @ np.linalg.inv(K1)
    return F / np.linalg.norm(F)


def enforce_rank2(F: np.ndarray) -> np.ndarray:
    """Closest rank-2 matrix in Frobenius norm (zero the smallest singular value)."""
    U, S, Vt = np.linalg.svd(F)
    S[2] = 0.0
    return U @ np.diag(S) @ Vt


def _check_pair(x1: np.ndarray, x2: np.ndarray, n_min: int) -> tuple[np.ndarray, np.ndarray]:
    x1 = check_points("x1", x1, 2, n_min)
    x2 = check_points("x2", x2, 2, n_min)
    if x1.shape != x2.shape:
        raise ValueError(f"x1 and x2 must have the same shape, got {x1.shape} and {x2.shape}")
    return x1, x2


def eight_point(x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """Normalised 8-point algorithm (Hartley normalisation, rank-2 enforcement).

    Rows of A as on 000's FM slide; returns F (unit Frobenius norm, rank 2) with
    x2^T F x1 = 0. Raises ValueError for fewer than 8 matches, NaN, or a degenerate
    configuration (design matrix rank < 8: collinear points, planar scene with pure rotation,
    coincident cameras).
    """
    x1, x2 = _check_pair(x1, x2, 8)
    n1, T1 = hartley_normalization(x1)
    n2, T2 = hartley_normalization(x2)
    xa, ya = n1[:, 0], n1[:, 1]
    xb, yb = n2[:, 0], n2[:, 1]
    A = np.column_stack([xb * xa, xb * ya, xb, yb * xa, yb * ya, yb, xa, ya, np.ones_like(xa)])
    f = null_vector(A, 8, 1e-10, "the 8-point algorithm: collinear points, or coincident camera centres /"
                    " points related by a homography; design matrix")
    F = enforce_rank2(f.reshape(3, 3))
    F = T2.T @ F @ T1
    return F / np.linalg.norm(F)


def segments(xs: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Point sets (N_b, 2) stacked: (points (sum N_b, 2) float64, starts (B,), segment id of each
    row); every set must be non-empty."""
    n = np.array([len(x) for x in xs], np.int64)
    starts = np.concatenate(([0], np.cumsum(n)[:-1]))
    return np.concatenate([np.asarray(x, float).reshape(-1, 2) for x in xs]), starts, np.repeat(np.arange(len(xs)), n)


def eight_point_many(x1s: list[np.ndarray], x2s: list[np.ndarray], tol: float = 1e-12) -> tuple[np.ndarray, np.ndarray]:
    """The normalised 8-point algorithm of :func:`eight_point` for B pairs of match sets at once
    (x2^T F x1 = 0): (F (B, 3, 3) unit Frobenius norm and rank 2, valid (B,) bool).

    Same algorithm (per pair Hartley normalisation, the rows of 000's FM slide, rank-2
    enforcement), solved through the 9 x 9 normal matrices A^T A of the pairs in one batched
    symmetric eigen-decomposition (as OpenCV's FM_8POINT) instead of one SVD of A per pair: F
    agrees with :func:`eight_point` to about 1e-16 (sigma_1 / sigma_8)^2 relative. A pair is
    invalid (F = 0) with fewer than 8 matches, coincident points, or a design matrix of rank < 8
    (second smallest eigenvalue below ``tol`` times the largest, i.e. sigma_8 / sigma_1 below
    sqrt(tol): collinear points, coincident cameras, points related by a homography). Each pair's
    result depends on its own matches only."""
    B = len(x1s)
    F = np.zeros((B, 3, 3))
    ok = np.array([len(a) >= 8 and len(a) == len(b) for a, b in zip(x1s, x2s)], bool)
    if not ok.any():
        return F, ok
    use = np.flatnonzero(ok)
    n = np.array([len(x1s[b]) for b in use])
    starts = np.concatenate(([0], np.cumsum(n)[:-1]))
    seg = np.repeat(np.arange(len(use)), n)
    X = np.concatenate([np.hstack([np.asarray(x1s[b], float), np.asarray(x2s[b], float)]) for b in use])  # (N, 4)
    # Hartley normalisation of both images' points, per pair: centroid 0, mean distance sqrt(2)
    c = np.add.reduceat(X, starts, axis=0) / n[:, None]                                       # (P, 4)
    Xc = X - c[seg]
    sq = Xc * Xc
    d = np.add.reduceat(np.sqrt(np.stack([sq[:, 0] + sq[:, 1], sq[:, 2] + sq[:, 3]], 1)), starts, axis=0) / n[:, None]
    good = (d > 1e-12).all(axis=1)
    s = np.sqrt(2.0) / np.where(d > 1e-12, d, 1.0)                                             # (P, 2)
    h1 = np.concatenate([Xc[:, :2] * s[seg, :1], np.ones((len(X), 1))], axis=1)
    h2 = np.concatenate([Xc[:, 2:] * s[seg, 1:], np.ones((len(X), 1))], axis=1)
    A = (h2[:, :, None] * h1[:, None, :]).reshape(-1, 9)   # rows (xb xa, xb ya, xb, yb xa, ..., xa, ya, 1)
    ends = np.append(starts[1:], len(A))
    M = np.stack([A[a:b].T @ A[a:b] for a, b in zip(starts, ends)])
    w, V = np.linalg.eigh(M)
    good &= w[:, 1] >= tol * w[:, 8]
    U, S, Vt = np.linalg.svd(V[:, :, 0].reshape(-1, 3, 3))
    S[:, 2] = 0.0
    # back to pixels: F = T2^T Fn T1 with T = [[s, 0, -s cx], [0, s, -s cy], [0, 0, 1]]
    T = np.zeros((2, len(use), 3, 3))
    T[:, :, 0, 0] = T[:, :, 1, 1] = s.T
    T[:, :, 0, 2], T[:, :, 1, 2], T[:, :, 2, 2] = -(s * c[:, [0, 2]]).T, -(s * c[:, [1, 3]]).T, 1.0
    Fu = np.transpose(T[1], (0, 2, 1)) @ (U * S[:, None, :]) @ Vt @ T[0]
    Fu /= np.linalg.norm(Fu, axis=(1, 2), keepdims=True)
    F[use[good]] = Fu[good]
    ok[use] = good
    return F, ok


def sampson_distance_many(F: np.ndarray, x1: np.ndarray, x2: np.ndarray, seg: np.ndarray) -> np.ndarray:
    """:func:`sampson_distance` of stacked matches x1, x2 (N, 2), row n against F[seg[n]]."""
    h1, h2 = to_homogeneous(x1), to_homogeneous(x2)
    Fs = F[seg]
    Fx1 = np.einsum("nij,nj->ni", Fs, h1)
    Ftx2 = np.einsum("nji,nj->ni", Fs, h2)
    r = np.einsum("ij,ij->i", h2, Fx1)
    den = Fx1[:, 0] ** 2 + Fx1[:, 1] ** 2 + Ftx2[:, 0] ** 2 + Ftx2[:, 1] ** 2
    return np.abs(r) / np.sqrt(np.maximum(den, 1e-300))


def usac_params(method: str, threshold: float, confidence: float, max_iters: int,
                rng: np.random.Generator | None) -> cv2.UsacParams:
    """OpenCV's USAC settings for ``method`` ("ransac": uniform samples, inlier count, least
    squares on the consensus set; "magsac": MAGSAC++ score, sigma-consensus local optimisation and
    polishing; "lmeds": least median of squares), single-threaded, drawing its samples from a
    generator seeded by one number drawn from ``rng`` (None: a fixed seed, 0). No global state:
    OpenCV's own RNG (cv2.setRNGSeed, cv2.theRNG) is neither read nor changed."""
    score = {"ransac": cv2.SCORE_METHOD_RANSAC, "magsac": cv2.SCORE_METHOD_MAGSAC, "lmeds": cv2.SCORE_METHOD_LMEDS}
    if method not in score:
        raise ValueError(f"unknown method {method!r}; use one of {sorted(score)}")
    p = cv2.UsacParams()
    p.sampler = cv2.SAMPLING_UNIFORM
    p.score = score[method]
    p.loMethod = cv2.LOCAL_OPTIM_SIGMA if method == "magsac" else cv2.LOCAL_OPTIM_NULL
    p.final_polisher = cv2.MAGSAC if method == "magsac" else cv2.LSQ_POLISHER
    p.threshold, p.confidence, p.maxIterations = float(threshold), float(confidence), int(max_iters)
    p.isParallel = False
    p.randomGeneratorState = 0 if rng is None else int(rng.integers(0, 2**31))
    return p


def estimate_fundamental_robust(
    x1: np.ndarray,
    x2: np.ndarray,
    method: str = "ransac",
    threshold: float = 1.0,
    confidence: float = 0.999,
    max_iters: int = 2000,
    rng: np.random.Generator | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Robust F through OpenCV's USAC (cv2.findFundamentalMat with :func:`usac_params`: 7-point
    samples, Sampson-error inliers below ``threshold`` pixels); method "ransac", "magsac" or
    "lmeds". Returns (F unit norm, inlier mask (N,) bool).

    The samples are drawn from a generator seeded by one draw of ``rng`` (None: the same fixed
    seed every call), so the result is a function of the inputs and ``rng``'s state; OpenCV's
    global RNG is not touched. The hypotheses are generated and scored in OpenCV's C++ loop.
    Raises ValueError if fewer than 8 matches or OpenCV finds no model.
    """
    x1, x2 = _check_pair(x1, x2, 8)
    params = usac_params(method, threshold, confidence, max_iters, rng)
    try:
        F, mask = cv2.findFundamentalMat(x1, x2, params)
    except cv2.error as e:
        raise ValueError(f"no fundamental matrix found ({str(e).strip().splitlines()[-1]})") from None
    if F is None or F.shape != (3, 3) or mask is None:
        raise ValueError("no fundamental matrix found (degenerate or too few inliers)")
    return F / np.linalg.norm(F), mask.ravel().astype(bool)


def epipoles(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Epipoles (e1, e2) as homogeneous unit 3-vectors: F e1 = 0, F^T e2 = 0.

    e1 lies in image 1 (image of camera 2's centre), e2 in image 2. Divide by the last
    coordinate for pixels when it is not ~0 (epipole at infinity otherwise).
    """
    _, _, Vt = np.linalg.svd(F)
    e1 = Vt[-1]
    _, _, Vt2 = np.linalg.svd(F.T)
    e2 = Vt2[-1]
    return e1 / np.linalg.norm(e1), e2 / np.linalg.norm(e2)


def epipolar_residuals(F: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """Algebraic residuals x2^T F x1 per match (N,)."""
    h1, h2 = to_homogeneous(x1), to_homogeneous(x2)
    return np.einsum("ij,jk,ik->i", h2, F, h1)


def sampson_distance(F: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """First-order geometric (Sampson) error per match in pixels (N,)."""
    h1, h2 = to_homogeneous(x1), to_homogeneous(x2)
    Fx1 = h1 @ F.T
    Ftx2 = h2 @ F
    r = np.einsum("ij,ij->i", h2, Fx1)
    den = Fx1[:, 0] ** 2 + Fx1[:, 1] ** 2 + Ftx2[:, 0] ** 2 + Ftx2[:, 1] ** 2
    return np.abs(r) / np.sqrt(np.maximum(den, 1e-300))
