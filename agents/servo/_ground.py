"""Helpers shared by the ground-robot laws epipolar, homography_law, epipole_homography and
trifocal_law (000_591438af36df7527.txt, slides "Nonholonomic Epipolar Visual Servoing - FM based"
to "Visual control - TT based").

Frames. The deck writes every law in the target's planar frame: x lateral (to the right of the
target heading), z forward (the TT slides call it y), phi counter-clockwise seen from above, so
the unicycle reads xdot = -v sin(phi), zdot = v cos(phi). The framework's camera frame is
OpenCV's (u right, v down), which is the deck's image frame after subtracting the principal
point. The conversions, each in one named function with a test (tests/servo):

* ``deck_pose``: framework pose (x, y, theta) -> deck (x_lateral_right, z_forward, phi).
* ``centred_pixels``: CameraReading pixels -> centred pixels (the deck's image coordinates).
* ``deck_bearings``: BearingReading angles (counter-clockwise from the heading) -> the deck's
  1D-camera bearing vectors r = (lateral right, forward).

Correspondences are found by descriptor only (``match_descriptors``: mutual nearest neighbours
with Lowe's ratio test on CameraReading.desc / BearingReading.desc), or, for rendered images,
by SIFT keypoints matched with agents.vision.features (``ImageMatcher``). Never by true ids.

Two-view models in their planar-motion forms, with a seeded RANSAC (the final model refitted on
the inliers):

* ``planar_fundamental``: for cameras at one height rotating about their vertical axis,
  E = [t]x R with t = (tx, 0, tz), R = R_y has only the entries (1,2), (2,1), (2,3), (3,2) non-zero,
  and so has F in centred pixels (F = K^-T E K^-1 with K = diag(ax, ay, 1)). Linear in 4 unknowns
  from N >= 3 matches x2^T F x1 = 0; epipoles in closed form (``planar_epipoles``): F e1 = 0 gives
  e1 = (-f23/f21, 0), F^T e2 = 0 gives e2 = (-f32/f12, 0). The vision layer's F estimators are the
  general 8-point and OpenCV's; this constrained form is better conditioned for ground robots and
  works with 3 points (noted in the report as a candidate for agents/vision). The linear fit on
  the RANSAC inliers is then refined by minimising their Sampson distances
  (``refine_planar_fundamental``): the algebraic error biases the epipoles towards the image
  centre with noisy pixels.
* ``planar_homography``: H = [[h11, h12, h13], [0, 1, 0], [h31, h32, h33]] with x2 ~ H x1,
  linear in 6 unknowns from N >= 3 matches: u2 (h31 u1 + h32 v1 + h33) = h11 u1 + h12 v1 + h13,
  v2 (h31 u1 + h32 v1 + h33) = v1. The scale is the slide's (h22 = 1).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from agents.vision.camera_geometry import planar_pose_in_target_frame
from agents.vision.trifocal1d import bearing_vectors_from_angles

# mode codes written to Decision.info["mode"] by every law here (read by swarm/metrics/servo.py
# and swarm/viz/figures/servo_laws.py)
MODES = {"start": 0, "decoupling": 1, "bounded": 2, "depth": 3, "orientation": 4,
         "track_T1": 5, "track_T2": 6, "hold": 7, "blend": 8, "homography": 9, "lost": 10}
MODE_NAMES = {v: k for k, v in MODES.items()}


# ---------------------------------------------------------------------------------------------
# frame conversions


def require_sensor(spec, sensor: str, param: str = "camera") -> None:
    """A one-line error when the agent has no sensor of that name (named by ``params.<param>``)."""
    if sensor not in spec.sensors:
        raise ValueError(f"{spec.id}: params.{param}: no sensor {sensor!r}; the agent has {sorted(spec.sensors)}")


def goal_view(spec, sensor: str, law: str, param: str = "camera", index: int = 0):
    """The reading of ``sensor`` in the agent's goal view ``index`` (the first by default), with
    one-line errors when the scenario gives no such sensor (named by the law's
    ``params.<param>``) or no goal."""
    require_sensor(spec, sensor, param)
    if not spec.goal_views:
        raise ValueError(f"{spec.id}: {law} needs a goal image (scenario `goal: {{pose: [x, y, theta]}}`)")
    return spec.goal_views[index][sensor]


def deck_pose(pose_xytheta: np.ndarray, target_xytheta: np.ndarray) -> tuple[float, float, float]:
    """Framework pose -> the deck's (x_lateral_right, z_forward, phi) in the target's frame."""
    return planar_pose_in_target_frame(pose_xytheta, target_xytheta)


def centred_pixels(uv: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Pixels (N, 2) relative to the principal point (u right, v down): the deck's image frame.

    With zero skew the deck's K becomes diag(ax, ay, 1); a skewed K is rejected (the planar-motion
    forms assume square axes)."""
    K = np.asarray(K, dtype=float)
    if abs(K[0, 1]) > 1e-9:
        raise ValueError("camera skew must be 0 for the planar-motion servo laws (ground robots, FoV homography)")
    uv = np.asarray(uv, dtype=float).reshape(-1, 2)
    return uv - K[:2, 2]


def deck_bearings(bearings: np.ndarray) -> np.ndarray:
    """BearingReading angles (rad, counter-clockwise from the heading) -> unit (lateral right,
    forward) vectors, the 1D camera's coordinates in the deck's TT slides."""
    return bearing_vectors_from_angles(np.asarray(bearings, dtype=float))


# ---------------------------------------------------------------------------------------------
# correspondences


def match_descriptors(d1: np.ndarray, d2: np.ndarray, ratio: float = 0.8) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i1, i2): mutual nearest neighbours (L2) that pass Lowe's ratio test
    (agents.vision.features.match_descriptors, the project's one matcher)."""
    from agents.vision.features import match_descriptors as match

    m = match(d1, d2, metric="gram", mutual=True, ratio=ratio, ratio_floor=1e-12)
    return m.idx1, m.idx2


class ImageMatcher:
    """SIFT keypoints of rendered images (agents.vision.features), matched to a reference image
    with Lowe's ratio test; the reference's features are computed once."""

    def __init__(self, reference: np.ndarray, method: str = "sift", ratio: float = 0.75) -> None:
        from agents.vision.features import detect_and_describe

        self.method, self.ratio = method, ratio
        self.ref = detect_and_describe(reference, method)

    def match(self, image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(points in the reference, points in ``image``), pixels (N, 2) each."""
        from agents.vision.features import detect_and_describe, match_features, matched_points

        cur = detect_and_describe(image, self.method)
        m = match_features(self.ref, cur, "ratio", self.ratio)
        return matched_points(self.ref, cur, m)


def correspond(ref, cur, ratio: float = 0.8, matcher: ImageMatcher | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Pixel matches (x_ref, x_cur) between two CameraReadings: by SIFT on their rendered images
    when ``matcher`` (built on ``ref.image``) is given, else by descriptor on ``desc``."""
    if matcher is not None:
        if cur.image is None:
            raise ValueError("features: image needs the camera's `render: true`")
        return matcher.match(cur.image)
    i, j = match_descriptors(ref.desc, cur.desc, ratio)
    return np.asarray(ref.uv, float)[i], np.asarray(cur.uv, float)[j]


# ---------------------------------------------------------------------------------------------
# planar-motion two-view models


def ransac(fit: Callable[[np.ndarray, np.ndarray], np.ndarray],
           err: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
           x1: np.ndarray, x2: np.ndarray, n_min: int, threshold: float, rng: np.random.Generator,
           iters: int = 200) -> tuple[np.ndarray, np.ndarray]:
    """Seeded RANSAC: the model with most inliers (error < threshold), refitted on them."""
    n = len(x1)
    if n < n_min:
        raise ValueError(f"need at least {n_min} matches, got {n}")
    best = np.ones(n, bool)
    if n > n_min:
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


def sampson(F: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """Sampson distance (pixels) of each match to F."""
    h1 = np.column_stack([x1, np.ones(len(x1))])
    h2 = np.column_stack([x2, np.ones(len(x2))])
    Fx1 = h1 @ F.T
    Ftx2 = h2 @ F
    num = np.einsum("ij,ij->i", h2, Fx1)
    den = Fx1[:, 0] ** 2 + Fx1[:, 1] ** 2 + Ftx2[:, 0] ** 2 + Ftx2[:, 1] ** 2
    return np.abs(num) / np.sqrt(np.maximum(den, 1e-300))


def refine_planar_fundamental(F: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """The planar-motion F that minimises the sum of squared Sampson distances (``sampson``) of the
    matches, started from ``F`` (Levenberg-Marquardt on the 4 entries f12, f21, f23, f32 in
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
    F, inl = ransac(fit_planar_fundamental, sampson, x1, x2, 3, threshold, rng)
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


def transfer_error(H: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """|x2 - H x1| in pixels per match."""
    h = np.column_stack([x1, np.ones(len(x1))]) @ H.T
    w = np.where(np.abs(h[:, 2]) < 1e-12, 1e-12, h[:, 2])
    return np.linalg.norm(h[:, :2] / w[:, None] - x2, axis=1)


def planar_homography(x1: np.ndarray, x2: np.ndarray, rng: np.random.Generator,
                      threshold: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """Robust planar-motion H (x2 ~ H x1, h22 = 1) from centred-pixel matches: (H, inliers)."""
    return ransac(fit_planar_homography, transfer_error, np.asarray(x1, float), np.asarray(x2, float), 3, threshold, rng)


# ---------------------------------------------------------------------------------------------
# trajectories and switching functions


def cosine_decay(x0: float, t: float, tau: float) -> tuple[float, float]:
    """x0/2 (1 + cos(pi t / tau)) for t <= tau, 0 after (the deck's desired epipole and tensor
    trajectories), and its time derivative."""
    if t >= tau:
        return 0.0, 0.0
    w = np.pi / tau
    return 0.5 * x0 * (1.0 + np.cos(w * t)), -0.5 * x0 * w * np.sin(w * t)


def sat(s: float, eps: float) -> float:
    """sign(s) with a boundary layer of half-width eps (eps = 0: the pure sign)."""
    if eps <= 0:
        return float(np.sign(s))
    return float(np.clip(s / eps, -1.0, 1.0))


def clip_action(v: float, w: float, v_max: float, w_max: float) -> np.ndarray:
    return np.array([float(np.clip(v, -v_max, v_max)), float(np.clip(w, -w_max, w_max))])


class ModeLog:
    """Remembers a law's current mode and turns each change into an event string."""

    def __init__(self, mode: str = "start") -> None:
        self.mode = mode
        self.switches: list[tuple[float, str, str]] = []

    def set(self, mode: str, t: float) -> list[str]:
        if mode == self.mode:
            return []
        old, self.mode = self.mode, mode
        self.switches.append((t, old, mode))
        return [f"servo switch {old} -> {mode} at t={t:.3f}"]

    @property
    def code(self) -> int:
        return MODES[self.mode]

