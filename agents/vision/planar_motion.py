"""Two-view models of cameras in planar motion (ground robots), with a seeded RANSAC vectorised
over hypotheses (``ransac``: minimal samples drawn, fitted in closed form and scored in batches;
the randomness is the ``rng`` passed in).

Source: 000_591438af36df7527.txt, slides "Nonholonomic Epipolar Visual Servoing - FM based" and
"Nonholonomic Homography based": cameras at one height, rotating about their vertical axis.
Points are centred pixels (pixel minus principal point, OpenCV axes: u right, v down).

* ``planar_fundamental``: E = [t]x R with t = (tx, 0, tz), R = R_y has only the entries (1,2),
  (2,1), (2,3), (3,2) non-zero, and so has F in centred pixels (F = K^-T E K^-1 with
  K = diag(ax, ay, 1)). Linear in 4 unknowns from N >= 3 matches x2^T F x1 = 0; epipoles in
  closed form (``planar_epipoles``): F e1 = 0 gives e1 = (-f23/f21, 0), F^T e2 = 0 gives
  e2 = (-f32/f12, 0). Better conditioned for ground robots than the general 8-point
  (agents.vision.fundamental), and 3 points suffice. The linear fit on the RANSAC inliers is then
  refined by minimising their Sampson distances (``refine_planar_fundamental``): the algebraic
  error biases the epipoles towards the image centre with noisy pixels.
* ``planar_homography``: H = [[h11, h12, h13], [0, 1, 0], [h31, h32, h33]] with x2 ~ H x1,
  linear in 6 unknowns from N >= 3 matches: u2 (h31 u1 + h32 v1 + h33) = h11 u1 + h12 v1 + h13,
  v2 (h31 u1 + h32 v1 + h33) = v1. The scale is the slide's (h22 = 1); the model from a pose is
  agents.vision.homography.planar_motion_homography.

Convention: x2^T F x1 = 0, x2 ~ H x1 (agents.vision).
"""

from __future__ import annotations

from typing import Callable

import numpy as np


__all__ = [
    "draw_samples",
    "ransac",
    "fit_planar_fundamental",
    "fit_planar_fundamental_many",
    "planar_sampson_many",
    "refine_planar_fundamental",
    "planar_fundamental",
    "planar_epipoles",
    "fit_planar_homography",
    "fit_planar_homography_many",
    "transfer_error",
    "transfer_error_many",
    "planar_homography",
]


def draw_samples(rng: np.random.Generator, n: int, k: int, count: int) -> np.ndarray:
    """``count`` uniform samples of ``k`` distinct indices out of ``n``, (count, k), sorted per
    row, drawn in one batch: the t-th index uniform over the n - t unused ones (shifted past the
    indices already drawn, in increasing order)."""
    S = np.empty((count, 0), np.int64)
    for t in range(k):  # k is the model's minimal sample size (3): a loop over columns
        r = rng.integers(0, n - t, count)
        for c in range(t):
            r += r >= S[:, c]
        S = np.sort(np.column_stack([S, r]), axis=1)
    return S


def ransac(fit_many: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]],
           err_many: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
           fit: Callable[[np.ndarray, np.ndarray], np.ndarray],
           x1: np.ndarray, x2: np.ndarray, n_min: int, threshold: float, rng: np.random.Generator,
           iters: int = 200, chunk: int = 50) -> tuple[np.ndarray, np.ndarray]:
    """Seeded RANSAC, vectorised over hypotheses: ``iters`` minimal samples drawn at once
    (:func:`draw_samples`), fitted in batches by ``fit_many`` ((H, n_min, 2) samples -> (H, 3, 3)
    models, (H,) valid) and scored by ``err_many`` (models, x1, x2 -> (H, N) errors); the first
    model with most inliers (error < threshold) is refitted on them by ``fit``. Batches of
    ``chunk`` stop early once a model takes every match, which gives the same model as scoring
    all. Fewer than n_min inliers: every match is used."""
    n = len(x1)
    if n < n_min:
        raise ValueError(f"need at least {n_min} matches, got {n}")
    best = np.ones(n, bool)
    if n > n_min:
        S = draw_samples(rng, n, n_min, iters)
        best_count = -1
        for s in range(0, iters, chunk):
            idx = S[s : s + chunk]
            M, ok = fit_many(x1[idx], x2[idx])
            inl = err_many(M, x1, x2) < threshold
            counts = np.where(ok, inl.sum(axis=1), -1)
            h = int(np.argmax(counts))
            if counts[h] > best_count:
                best, best_count = inl[h], int(counts[h])
            if best_count == n:
                break
        if best.sum() < n_min:
            best = np.ones(n, bool)
    return fit(x1[best], x2[best]), best


def _scale(*xs: np.ndarray) -> float:
    return max(np.abs(np.concatenate(xs)).max(), 1.0)


def fit_planar_fundamental(x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """Least-squares planar-motion F (unit norm) with x2^T F x1 = 0, centred pixels, N >= 3."""
    x1, x2 = np.asarray(x1, float), np.asarray(x2, float)
    s = max(np.abs(np.concatenate([x1, x2])).max(), 1.0)
    a1, a2 = x1 / s, x2 / s  # isotropic scaling for conditioning
    # x2^T F x1 = f12 u2 v1 + f21 v2 u1 + f23 v2 + f32 v1   (image points (u, v, 1))
    A = np.column_stack([a2[:, 0] * a1[:, 1], a2[:, 1] * a1[:, 0], a2[:, 1], a1[:, 1]])
    _, S, Vt = np.linalg.svd(A, full_matrices=True)
    if len(S) < 3 or S[2] < 1e-12 * max(S[0], 1e-300):
        raise ValueError("degenerate matches for the planar fundamental matrix")
    f12, f21, f23, f32 = Vt[-1]
    Fn = np.array([[0.0, f12, 0.0], [f21, 0.0, f23], [0.0, f32, 0.0]])
    Ti = np.diag([1.0 / s, 1.0 / s, 1.0])
    F = Ti @ Fn @ Ti
    return F / np.linalg.norm(F)


def fit_planar_fundamental_many(x1: np.ndarray, x2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Planar-motion F (H, 3, 3) through 3-point samples x1, x2 (H, 3, 2), centred pixels, and
    a validity mask (H,): the exact null vector of each 3 x 4 system of ``fit_planar_fundamental``
    (the generalised cross product of its rows, on unit rows), invalid when the rows are
    (nearly) dependent."""
    s = _scale(x1.reshape(-1, 2), x2.reshape(-1, 2))
    a1, a2 = x1 / s, x2 / s
    A = np.stack([a2[..., 0] * a1[..., 1], a2[..., 1] * a1[..., 0], a2[..., 1], a1[..., 1]], axis=-1)  # (H, 3, 4)
    A = A / np.maximum(np.linalg.norm(A, axis=-1, keepdims=True), 1e-300)
    cols = [[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]]
    f = np.stack([(-1) ** c * np.linalg.det(A[:, :, cols[c]]) for c in range(4)], axis=-1)  # (H, 4)
    norm = np.linalg.norm(f, axis=-1)
    ok = norm > 1e-10
    f = f / np.where(ok, norm, 1.0)[:, None]
    F = np.zeros((len(f), 3, 3))
    F[:, 0, 1], F[:, 1, 0], F[:, 1, 2], F[:, 2, 1] = f[:, 0] / s**2, f[:, 1] / s**2, f[:, 2] / s, f[:, 3] / s
    return F / np.linalg.norm(F, axis=(1, 2), keepdims=True).clip(1e-300), ok


def planar_sampson_many(F: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """Sampson distances (H, N) of matches x1, x2 (N, 2) to planar-motion F (H, 3, 3) (only
    f12, f21, f23, f32 non-zero): the ``sampson_distance`` of each model."""
    f12, f21, f23, f32 = (F[:, r, c][:, None] for r, c in ((0, 1), (1, 0), (1, 2), (2, 1)))
    u1, v1, u2, v2 = x1[:, 0], x1[:, 1], x2[:, 0], x2[:, 1]
    num = f12 * (u2 * v1) + f21 * (v2 * u1) + f23 * v2 + f32 * v1
    den = (f12 * v1) ** 2 + (f21 * u1 + f23) ** 2 + (f21 * v2) ** 2 + (f12 * u2 + f32) ** 2
    return np.abs(num) / np.sqrt(np.maximum(den, 1e-300))


def refine_planar_fundamental(F: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """The planar-motion F that minimises the sum of squared Sampson distances (``sampson``) of the
    matches (``sampson_distance``), started from ``F`` (Levenberg-Marquardt on the 4 entries f12, f21, f23, f32 in
    isotropically scaled pixels; the free scale is fixed by a unit-norm residual).

    Why: the linear fit minimises the algebraic error x2^T F x1, whose weight grows with the
    distance of each point from the epipole, so with noisy pixels its epipoles are biased towards
    the image centre. Measured with 0.5 px noise on 60 points (the scenario's box of landmarks, 100
    draws): from (-4, 1.5, -0.2) the bias of e_32 goes from -11.3 px (std 8.4) to -1.2 px (std 4.9);
    at 1 m from the target from -6.3 px to -1.3 px. Noise-free matches stay exact. A failed or
    non-finite refinement keeps ``F``."""
    from scipy.optimize import least_squares

    x1, x2 = np.asarray(x1, float), np.asarray(x2, float)
    if len(x1) < 4:
        return F
    s = max(np.abs(np.concatenate([x1, x2])).max(), 1.0)
    a1, a2 = x1 / s, x2 / s
    # F in scaled pixels: Fn = T F T with T = diag(s, s, 1)
    Fn = np.diag([s, s, 1.0]) @ F @ np.diag([s, s, 1.0])
    f0 = np.array([Fn[0, 1], Fn[1, 0], Fn[1, 2], Fn[2, 1]])
    f0 = f0 / np.linalg.norm(f0)
    o = np.ones(len(a1))

    def res(f: np.ndarray) -> np.ndarray:
        f12, f21, f23, f32 = f
        num = f12 * a2[:, 0] * a1[:, 1] + f21 * a2[:, 1] * a1[:, 0] + f23 * a2[:, 1] + f32 * a1[:, 1]
        # F x1 = (f12 v1, f21 u1 + f23, f32 v1); F^T x2 = (f21 v2, f12 u2 + f32, f23 v2)
        den = (f12 * a1[:, 1]) ** 2 + (f21 * a1[:, 0] + f23 * o) ** 2 + (f21 * a2[:, 1]) ** 2 + (f12 * a2[:, 0] + f32 * o) ** 2
        return np.concatenate([num / np.sqrt(np.maximum(den, 1e-300)), [np.dot(f, f) - 1.0]])

    try:
        r = least_squares(res, f0, method="lm", xtol=1e-12, ftol=1e-12, max_nfev=200)
    except (ValueError, np.linalg.LinAlgError):
        return F
    if not np.all(np.isfinite(r.x)) or r.cost > 0.5 * np.sum(res(f0) ** 2) + 1e-30:
        return F
    f12, f21, f23, f32 = r.x
    Ti = np.diag([1.0 / s, 1.0 / s, 1.0])
    Fr = Ti @ np.array([[0.0, f12, 0.0], [f21, 0.0, f23], [0.0, f32, 0.0]]) @ Ti
    return Fr / np.linalg.norm(Fr)


def planar_fundamental(x1: np.ndarray, x2: np.ndarray, rng: np.random.Generator,
                       threshold: float = 1.5, refine: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Robust planar-motion F from centred-pixel matches: (F, inlier mask). RANSAC on 3-point
    samples, the linear fit on the inliers, then (``refine``) the Sampson-distance refit on them
    (``refine_planar_fundamental``)."""
    x1, x2 = np.asarray(x1, float), np.asarray(x2, float)
    F, inl = ransac(fit_planar_fundamental_many, planar_sampson_many, fit_planar_fundamental, x1, x2, 3, threshold, rng)
    if refine:
        F = refine_planar_fundamental(F, x1[inl], x2[inl])
    return F, inl


def planar_epipoles(F: np.ndarray) -> tuple[float, float]:
    """x-coordinates (centred pixels) of the epipoles of a planar-motion F: (e1 in image 1, e2 in
    image 2); e1 is the image of camera 2's centre. Infinite (|e| -> inf) when the denominator is 0."""
    f12, f21, f23, f32 = F[0, 1], F[1, 0], F[1, 2], F[2, 1]
    e1 = -f23 / f21 if abs(f21) > 1e-300 else np.inf * -np.sign(f23)
    e2 = -f32 / f12 if abs(f12) > 1e-300 else np.inf * -np.sign(f32)
    return float(e1), float(e2)


def fit_planar_homography(x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """Least-squares planar-motion H (h21 = h23 = 0, h22 = 1), x2 ~ H x1, centred pixels, N >= 3."""
    x1, x2 = np.asarray(x1, float), np.asarray(x2, float)
    s = max(np.abs(np.concatenate([x1, x2])).max(), 1.0)
    u1, v1 = x1[:, 0] / s, x1[:, 1] / s
    u2, v2 = x2[:, 0] / s, x2[:, 1] / s
    z, o = np.zeros_like(u1), np.ones_like(u1)
    # unknowns (h11, h12, h13, h31, h32, h33) of the scaled problem
    A = np.concatenate([np.column_stack([u1, v1, o, -u2 * u1, -u2 * v1, -u2]),
                        np.column_stack([z, z, z, v2 * u1, v2 * v1, v2])])
    b = np.concatenate([z, v1])
    sol, _, rank, _ = np.linalg.lstsq(A, b, rcond=None)
    if rank < 6:
        raise ValueError("degenerate matches for the planar homography")
    h11, h12, h13, h31, h32, h33 = sol
    Hn = np.array([[h11, h12, h13], [0.0, 1.0, 0.0], [h31, h32, h33]])
    S = np.diag([s, s, 1.0])
    return S @ Hn @ np.linalg.inv(S)


def fit_planar_homography_many(x1: np.ndarray, x2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Planar-motion H (H, 3, 3) (h22 = 1) through 3-point samples x1, x2 (H, 3, 2), centred
    pixels: the exact solution of each 6 x 6 system of ``fit_planar_homography``, and a validity
    mask (H,) (invalid: singular system)."""
    s = _scale(x1.reshape(-1, 2), x2.reshape(-1, 2))
    u1, v1, u2, v2 = x1[..., 0] / s, x1[..., 1] / s, x2[..., 0] / s, x2[..., 1] / s
    z, o = np.zeros_like(u1), np.ones_like(u1)
    A = np.concatenate([np.stack([u1, v1, o, -u2 * u1, -u2 * v1, -u2], -1),
                        np.stack([z, z, z, v2 * u1, v2 * v1, v2], -1)], axis=1)  # (H, 6, 6)
    b = np.concatenate([z, v1], axis=1)
    det = np.abs(np.linalg.det(A))
    ok = det > 1e-12 * np.prod(np.linalg.norm(A, axis=-1), axis=-1)
    A[~ok] = np.eye(6)
    h = np.linalg.solve(A, b[..., None])[..., 0]
    H = np.zeros((len(h), 3, 3))
    H[:, 0, 0], H[:, 0, 1], H[:, 0, 2] = h[:, 0], h[:, 1], h[:, 2] * s
    H[:, 1, 1] = 1.0
    H[:, 2, 0], H[:, 2, 1], H[:, 2, 2] = h[:, 3] / s, h[:, 4] / s, h[:, 5]
    return H, ok & np.all(np.isfinite(h), axis=1)


def transfer_error_many(H: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """|x2 - H x1| in pixels (H, N) for models H (H, 3, 3): the ``transfer_error`` of each."""
    h = np.einsum("hij,nj->hni", H[:, :, :2], x1) + H[:, None, :, 2]
    w = np.where(np.abs(h[..., 2]) < 1e-12, 1e-12, h[..., 2])
    return np.hypot(h[..., 0] / w - x2[:, 0], h[..., 1] / w - x2[:, 1])


def transfer_error(H: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """|x2 - H x1| in pixels per match."""
    h = np.column_stack([x1, np.ones(len(x1))]) @ H.T
    w = np.where(np.abs(h[:, 2]) < 1e-12, 1e-12, h[:, 2])
    return np.linalg.norm(h[:, :2] / w[:, None] - x2, axis=1)


def planar_homography(x1: np.ndarray, x2: np.ndarray, rng: np.random.Generator,
                      threshold: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """Robust planar-motion H (x2 ~ H x1, h22 = 1) from centred-pixel matches: (H, inliers)."""
    return ransac(fit_planar_homography_many, transfer_error_many, fit_planar_homography, np.asarray(x1, float),
                  np.asarray(x2, float), 3, threshold, rng)
