"""Correspondences of the servo laws, by descriptor or by image only (never by true ids), and what
is measured on them.

* ``match_descriptors``: mutual nearest neighbours with Lowe's ratio test on CameraReading.desc /
  BearingReading.desc (agents.vision.features.match_descriptors, the project's one matcher).
* ``match_readings``: the matched pixels of two camera readings.
* ``ImageMatcher`` / ``correspond``: SIFT keypoints of rendered images matched to a reference
  (agents.vision.features), or the descriptors when there is no matcher.
* ``target_homography``: H with p_cur ~ H p_goal in centred pixels, scaled so that h22 = 1 (the
  planar-motion form [[h11, h12, h13], [0, 1, 0], [h31, h32, h33]]).
* ``image_error``: the mean pixel distance of matched points, epsilon of the "Long term
  navigation" slide (000_591438af36df7527.txt).
"""

from __future__ import annotations

import numpy as np

from agents.observations import CameraReading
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


class ImageMatcher:
    """SIFT keypoints of rendered images (agents.vision.features), matched to a reference image
    with Lowe's ratio test; the reference's features are computed once."""

    def __init__(self, reference: np.ndarray, method: str = "sift", ratio: float = 0.75) -> None:
        self.method, self.ratio = method, ratio
        self.ref = features.detect_and_describe(reference, method)

    def match(self, image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(points in the reference, points in ``image``), pixels (N, 2) each."""
        cur = features.detect_and_describe(image, self.method)
        m = features.match_features(self.ref, cur, "ratio", self.ratio)
        return features.matched_points(self.ref, cur, m)


def correspond(ref, cur, ratio: float = 0.8, matcher: ImageMatcher | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Pixel matches (x_ref, x_cur) between two CameraReadings: by SIFT on their rendered images
    when ``matcher`` (built on ``ref.image``) is given, else by descriptor on ``desc``."""
    if matcher is not None:
        if cur.image is None:
            raise ValueError("features: image needs the camera's `render: true`")
        return matcher.match(cur.image)
    i, j = match_descriptors(ref.desc, cur.desc, ratio)
    return np.asarray(ref.uv, float)[i], np.asarray(cur.uv, float)[j]


def target_homography(p_goal: np.ndarray, p_cur: np.ndarray, robust: bool = False,
                      threshold: float = 2.0, rng: np.random.Generator | None = None) -> np.ndarray:
    """H (3, 3) with p_cur ~ H p_goal (centred pixels), scaled so that h22 = 1.

    Least-squares normalised DLT (agents/vision/homography.py) on all matches, or RANSAC first
    (its samples drawn from ``rng``; None: a fixed seed) and the DLT on its inliers when
    ``robust``. ValueError with fewer than 4 matches.
    """
    if len(p_goal) < 4:
        raise ValueError(f"target_homography: {len(p_goal)} matches, at least 4 needed")
    if robust and len(p_goal) >= 6:
        _, inl = estimate_homography_robust(p_goal, p_cur, "ransac", threshold, rng=rng)
        if inl.sum() >= 4:
            p_goal, p_cur = p_goal[inl], p_cur[inl]
    H = homography_dlt(p_goal, p_cur)
    if abs(H[1, 1]) < 1e-12:
        raise ValueError("target_homography: h22 = 0, not a planar-motion homography")
    return H / H[1, 1]


def image_error(p_key: np.ndarray, p_cur: np.ndarray) -> float:
    """epsilon = (1/r) sum_j ||p_j - p_key,j|| (000, "Long term navigation", switching condition)."""
    if len(p_key) == 0:
        return float("inf")
    return float(np.mean(np.linalg.norm(np.asarray(p_cur) - np.asarray(p_key), axis=1)))
