"""Two-view models of cameras in planar motion (ground robots), with a seeded RANSAC.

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

from .fundamental import sampson_distance

__all__ = [
    "ransac",
    "fit_planar_fundamental",
    "refine_planar_fundamental",
    "planar_fundamental",
    "planar_epipoles",
    "fit_planar_homography",
    "transfer_error",
    "planar_homography",
]


def ransac(fit: Callable[[np.ndarray, np.ndarray], np.ndarray],
           err: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
           x1: np.ndarray, x2: np.ndarray, n_min: int, threshold: float, rng: np.random.Generator,
           iters: int = 200, fit_many: Callable | None = None, err_many: Callable | None = None
           ) -> tuple[np.ndarray, np.ndarray]:
    """Seeded RANSAC: the model with most inliers (error < threshold), refitted on them.

    With ``fit_many`` (samples (B, n_min, 2) x2 -> models (B, ...) and a validity mask (B,)) and
    ``err_many`` (models, x1, x2 -> errors (B, N)) the hypotheses are fitted and scored in one
    batch: the same samples, the same first best model and the same draws from ``rng`` as the
    loop (the generator is rewound to where the loop would stop after an all-inlier sample), so
    the result is the loop's up to the rounding of the minimal fits."""
    n = len(x1)
    if n < n_min:
        raise ValueError(f"need at least {n_min} matches, got {n}")
    best = np.ones(n, bool)
    if n > n_min and fit_many is not None and err_many is not None:
        best = _ransac_batched(fit_many, err_many, x1, x2, n_min, threshold, rng, iters)
    elif n > n_min:
        best_count = -1
        for _ in range(iters):
            idx = rng.choice(n, n_min, replace=False)
            try:
                M = fit(x1[idx], x2[idx])
            except (ValueError, np.linalg.LinAlgError):
                continue
            inl = err(M, x1, x2) < threshold
            c = int(inl.sum())
            if c > best_count:
                best, best_count = inl, c
                if c == n:
                    break
        if best.sum() < n_min:
            best = np.ones(n, bool)
    return fit(x1[best], x2[best]), best


def _ransac_batched(fit_many: Callable, err_many: Callable, x1: np.ndarray, x2: np.ndarray, n_min: int,
                    threshold: float, rng: np.random.Generator, iters: int) -> np.ndarray:
    """The inlier mask of ``ransac``'s loop, with the hypotheses fitted and scored in one batch."""
    n = len(x1)
    state = rng.bit_generator.state
    idx = np.array([rng.choice(n, n_min, replace=False) for _ in range(iters)])
    models, valid = fit_many(x1[idx], x2[idx])
    inl = np.zeros((iters, n), bool)
    if valid.any():
        inl[valid] = err_many(models[valid], x1, x2) < threshold
    counts = np.where(valid, inl.sum(axis=1), -1)
    full = np.flatnonzero(counts == n)
    if full.size:  # the loop stops at the first all-inlier sample: draw exactly what it drew
        stop = int(full[0]) + 1
        rng.bit_generator.state = state
        for _ in range(stop):
            rng.choice(n, n_min, replace=False)
        counts = counts[:stop]
    i = int(np.argmax(counts))
    best = inl[i] if counts[i] >= 0 else np.ones(n, bool)
    return best if best.sum() >= n_min else np.ones(n, bool)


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
    """``fit_planar_fundamental`` of B samples at once: x1, x2 (B, m, 2) -> (F (B, 3, 3), valid (B,))."""
    x1, x2 = np.asarray(x1, float), np.asarray(x2, float)
    s = np.maximum(np.abs(np.concatenate([x1, x2], axis=1)).max(axis=(1, 2)), 1.0)[:, None]
    a1, a2 = x1 / s[:, :, None], x2 / s[:, :, None]
    A = np.stack([a2[..., 0] * a1[..., 1], a2[..., 1] * a1[..., 0], a2[..., 1], a1[..., 1]], axis=-1)
    _, S, Vt = np.linalg.svd(A, full_matrices=True)
    valid = (S.shape[1] >= 3) & (S[:, min(2, S.shape[1] - 1)] >= 1e-12 * np.maximum(S[:, 0], 1e-300))
    f = Vt[:, -1]
    F = np.zeros((len(x1), 3, 3))
    si = 1.0 / s[:, 0]
    F[:, 0, 1], F[:, 1, 0], F[:, 1, 2], F[:, 2, 1] = f[:, 0] * si * si, f[:, 1] * si * si, f[:, 2] * si, f[:, 3] * si
    F /= np.linalg.norm(F, axis=(1, 2))[:, None, None]
    return F, valid


def sampson_distance_many(F: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """``sampson_distance`` of B models (B, 3, 3) on the same N matches: (B, N)."""
    h1 = np.column_stack([x1, np.ones(len(x1))])
    h2 = np.column_stack([x2, np.ones(len(x2))])
    Fx1 = np.einsum("bij,nj->bni", F, h1)
    Ftx2 = np.einsum("bji,nj->bni", F, h2)
    r = np.einsum("nj,bnj->bn", h2, Fx1)
    den = Fx1[..., 0] ** 2 + Fx1[..., 1] ** 2 + Ftx2[..., 0] ** 2 + Ftx2[..., 1] ** 2
    return np.abs(r) / np.sqrt(np.maximum(den, 1e-300))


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
    F, inl = ransac(fit_planar_fundamental, sampson_distance, x1, x2, 3, threshold, rng,
                    fit_many=fit_planar_fundamental_many, err_many=sampson_distance_many)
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
    """``fit_planar_homography`` of B minimal samples (B, 3, 2) at once: (H (B, 3, 3), valid (B,))."""
    x1, x2 = np.asarray(x1, float), np.asarray(x2, float)
    if x1.shape[1] != 3:
        raise ValueError("fit_planar_homography_many fits minimal samples of 3 matches")
    s = np.maximum(np.abs(np.concatenate([x1, x2], axis=1)).max(axis=(1, 2)), 1.0)
    u1, v1 = x1[..., 0] / s[:, None], x1[..., 1] / s[:, None]
    u2, v2 = x2[..., 0] / s[:, None], x2[..., 1] / s[:, None]
    z, o = np.zeros_like(u1), np.ones_like(u1)
    A = np.concatenate([np.stack([u1, v1, o, -u2 * u1, -u2 * v1, -u2], axis=-1),
                        np.stack([z, z, z, v2 * u1, v2 * v1, v2], axis=-1)], axis=1)      # (B, 6, 6)
    b = np.concatenate([z, v1], axis=1)
    U, S, Vt = np.linalg.svd(A)
    valid = S[:, -1] > S[:, 0] * np.finfo(float).eps * 6          # lstsq's rank test: rank 6
    Sinv = np.where(valid[:, None], 1.0 / np.where(S > 0, S, 1.0), 0.0)
    sol = np.einsum("bji,bj,bkj,bk->bi", Vt, Sinv, U, b)
    H = np.zeros((len(x1), 3, 3))
    H[:, 0, 0], H[:, 0, 1], H[:, 0, 2] = sol[:, 0], sol[:, 1], sol[:, 2] * s
    H[:, 1, 1] = 1.0
    H[:, 2, 0], H[:, 2, 1], H[:, 2, 2] = sol[:, 3] / s, sol[:, 4] / s, sol[:, 5]
    return H, valid


def transfer_error_many(H: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """``transfer_error`` of B models (B, 3, 3) on the same N matches: (B, N)."""
    h = np.einsum("bij,nj->bni", H, np.column_stack([x1, np.ones(len(x1))]))
    w = np.where(np.abs(h[..., 2]) < 1e-12, 1e-12, h[..., 2])
    return np.linalg.norm(h[..., :2] / w[..., None] - x2[None], axis=2)


def transfer_error(H: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """|x2 - H x1| in pixels per match."""
    h = np.column_stack([x1, np.ones(len(x1))]) @ H.T
    w = np.where(np.abs(h[:, 2]) < 1e-12, 1e-12, h[:, 2])
    return np.linalg.norm(h[:, :2] / w[:, None] - x2, axis=1)


def planar_homography(x1: np.ndarray, x2: np.ndarray, rng: np.random.Generator,
                      threshold: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """Robust planar-motion H (x2 ~ H x1, h22 = 1) from centred-pixel matches: (H, inliers)."""
    return ransac(fit_planar_homography, transfer_error, np.asarray(x1, float), np.asarray(x2, float), 3, threshold, rng,
                  fit_many=fit_planar_homography_many, err_many=transfer_error_many)
