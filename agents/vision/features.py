"""Feature detection, description and matching on real pixels (OpenCV).

Source: 000_591438af36df7527.txt, slide "Features": Harris corner extractor, lines, SIFT, SURF.

* Harris: cv2.goodFeaturesToTrack(useHarrisDetector=True).
* Lines: cv2.createLineSegmentDetector (LSD). OpenCV 4.x returns lines as (N, 1, 4), OpenCV 5.x
  as (N, 4), and None when nothing is found: ``detect_line_segments`` always returns (N, 4).
* SIFT, ORB; AKAZE when the installed OpenCV has ``cv2.AKAZE_create`` (OpenCV 5 moved it to
  contrib). SURF is patented and not in OpenCV's free build: asking for it raises
  ``FeatureUnavailableError`` (a ValueError) naming SIFT and ORB as the alternatives.
* Matching: one matcher, :func:`match_descriptors`, for every descriptor array of the project
  (synthetic landmark descriptors as well as OpenCV's): nearest neighbours with an optional
  mutual (cross) check, Lowe's ratio test on one or both sides and an absolute distance gate.
  :func:`match_features` is its front for :class:`Features` ("crosscheck" or "ratio"). Each match
  carries its descriptor distance (L2 for SIFT and synthetic descriptors, Hamming for binary
  ones), the "link error" used by the data-association methods.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

__all__ = [
    "FeatureUnavailableError",
    "Features",
    "Matches",
    "available_methods",
    "to_gray",
    "harris_corners",
    "detect_line_segments",
    "detect_and_describe",
    "descriptor_distances",
    "match_descriptors",
    "match_features",
    "matched_points",
]


class FeatureUnavailableError(ValueError):
    """The requested detector is not in the installed OpenCV build."""


@dataclass(frozen=True)
class Features:
    """Keypoints (N, 2) pixel coordinates, descriptors (N, D), and the matching norm."""

    points: np.ndarray
    descriptors: np.ndarray
    norm: int
    sizes: np.ndarray
    responses: np.ndarray
    method: str

    def __len__(self) -> int:
        return int(self.points.shape[0])


@dataclass(frozen=True)
class Matches:
    """Index pairs into two feature sets and the descriptor distance of each match (N,)."""

    idx1: np.ndarray
    idx2: np.ndarray
    distance: np.ndarray

    def __len__(self) -> int:
        return int(self.idx1.shape[0])


def available_methods() -> list[str]:
    """Detector/descriptor names usable with ``detect_and_describe`` in this OpenCV."""
    out = ["sift", "orb"]
    if hasattr(cv2, "AKAZE_create"):
        out.append("akaze")
    return out


def to_gray(image: np.ndarray) -> np.ndarray:
    """uint8 grey image from a grey or BGR uint8 image."""
    img = np.asarray(image)
    if img.dtype != np.uint8:
        raise ValueError(f"image must be uint8, got {img.dtype}")
    if img.ndim == 2:
        return img
    if img.ndim == 3 and img.shape[2] == 3:
        return cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    raise ValueError(f"image must be (H, W) or (H, W, 3), got {img.shape}")


def harris_corners(
    image: np.ndarray,
    max_corners: int = 500,
    quality: float = 0.01,
    min_distance: float = 5.0,
    block_size: int = 3,
    k: float = 0.04,
) -> np.ndarray:
    """Harris corners (000 "Harris corner extractor") as (N, 2) float pixel coordinates."""
    g = to_gray(image)
    c = cv2.goodFeaturesToTrack(
        g, max_corners, quality, min_distance, blockSize=block_size, useHarrisDetector=True, k=k
    )
    if c is None:
        return np.zeros((0, 2))
    return c.reshape(-1, 2).astype(float)


def _lsd_output_to_array(lines: object) -> np.ndarray:
    """Normalise LSD output (None, (N, 1, 4) in OpenCV 4, (N, 4) in OpenCV 5) to (N, 4)."""
    if lines is None:
        return np.zeros((0, 4))
    a = np.asarray(lines, dtype=float)
    if a.size == 0:
        return np.zeros((0, 4))
    if a.shape[-1] != 4:
        raise ValueError(f"unexpected LSD output shape {a.shape}")
    return a.reshape(-1, 4)


@lru_cache(maxsize=4)
def _lsd() -> cv2.LineSegmentDetector:
    return cv2.createLineSegmentDetector()


def detect_line_segments(image: np.ndarray, min_length: float = 0.0) -> np.ndarray:
    """LSD line segments (000 "Lines") as (N, 4) rows (x1, y1, x2, y2), whatever the OpenCV
    major version; segments shorter than ``min_length`` pixels are dropped."""
    g = to_gray(image)
    lines = _lsd_output_to_array(_lsd().detect(g)[0])
    if min_length > 0 and lines.shape[0]:
        length = np.hypot(lines[:, 2] - lines[:, 0], lines[:, 3] - lines[:, 1])
        lines = lines[length >= min_length]
    return lines


@lru_cache(maxsize=16)
def _detector(method: str, max_features: int) -> tuple[cv2.Feature2D, int]:
    if method == "sift":
        return cv2.SIFT_create(nfeatures=max_features), cv2.NORM_L2
    if method == "orb":
        return cv2.ORB_create(nfeatures=max_features or 500), cv2.NORM_HAMMING
    if method == "akaze":
        if not hasattr(cv2, "AKAZE_create"):
            raise FeatureUnavailableError(
                f"AKAZE is not available in the installed OpenCV {cv2.__version__}"
                " (OpenCV 5 moved it to opencv-contrib); use 'sift' or 'orb'"
            )
        return cv2.AKAZE_create(), cv2.NORM_HAMMING
    if method == "surf":
        raise FeatureUnavailableError(
            "SURF is patented and not part of OpenCV's free build (it needs opencv-contrib built"
            " with OPENCV_ENABLE_NONFREE); use 'sift' or 'orb' instead"
        )
    raise ValueError(f"unknown feature method {method!r}; available: {available_methods()}")


def detect_and_describe(
    image: np.ndarray, method: str = "sift", max_features: int = 0, mask: np.ndarray | None = None
) -> Features:
    """Detect keypoints and compute descriptors with SIFT, ORB or AKAZE (``max_features`` 0 =
    the detector's default). Raises FeatureUnavailableError for SURF or a missing AKAZE."""
    det, norm = _detector(method.lower(), int(max_features))
    g = to_gray(image)
    kps, desc = det.detectAndCompute(g, mask)
    if desc is None or len(kps) == 0:
        dim = 32 if norm == cv2.NORM_HAMMING else 128
        dt = np.uint8 if norm == cv2.NORM_HAMMING else np.float32
        return Features(np.zeros((0, 2)), np.zeros((0, dim), dt), norm, np.zeros(0), np.zeros(0), method)
    pts = cv2.KeyPoint_convert(kps).astype(float)
    sizes = np.fromiter((k.size for k in kps), float, len(kps))
    resp = np.fromiter((k.response for k in kps), float, len(kps))
    return Features(pts, desc, norm, sizes, resp, method)


def descriptor_distances(d1: np.ndarray, d2: np.ndarray, method: str = "exact") -> np.ndarray:
    """Pairwise L2 distances (m1, m2), float64, between descriptor rows d1 (m1, D), d2 (m2, D).

    * ``"exact"``: scipy's ``cdist``, each distance summed on its own (no BLAS call, so steady
      under CPU contention); 0 exactly for identical rows.
    * ``"gram"``: sqrt(|a|^2 + |b|^2 - 2 a.b) with one matrix product (BLAS), clamped at 0;
      faster on large sets, absolute error about 1e-8 (identical rows give about 1e-8, not 0).
    """
    a = np.asarray(d1, dtype=np.float64)
    b = np.asarray(d2, dtype=np.float64)
    if a.ndim != 2 or b.ndim != 2 or a.shape[1] != b.shape[1]:
        raise ValueError(f"descriptors must be (m, D) with the same D, got {a.shape} and {b.shape}")
    if method == "exact":
        from scipy.spatial.distance import cdist

        return cdist(a, b)
    if method == "gram":
        sq = (a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2.0 * (a @ b.T)
        return np.sqrt(np.maximum(sq, 0.0))
    raise ValueError(f"method must be 'exact' or 'gram', got {method!r}")


@lru_cache(maxsize=8)
def _matcher(norm: int) -> cv2.BFMatcher:
    return cv2.BFMatcher(norm, crossCheck=False)


def _two_nearest(q: np.ndarray, t: np.ndarray, norm: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each row of q: (index of its nearest row of t, that distance, the second-nearest
    distance or inf), by OpenCV's brute force (the nearest is the first of equals, as argmin)."""
    knn = _matcher(norm).knnMatch(q, t, k=2)
    j = np.fromiter((p[0].trainIdx for p in knn), np.int64, len(knn))
    d1 = np.fromiter((p[0].distance for p in knn), np.float64, len(knn))
    d2 = np.fromiter((p[1].distance if len(p) > 1 else np.inf for p in knn), np.float64, len(knn))
    return j, d1, d2


def match_descriptors(
    d1: np.ndarray,
    d2: np.ndarray,
    *,
    metric: str | int = "exact",
    mutual: bool = True,
    ratio: float | None = None,
    ratio_floor: float = 0.0,
    ratio_both: bool = False,
    max_distance: float = np.inf,
) -> Matches:
    """Nearest-neighbour matches from descriptor rows ``d1`` (m1, D) (the queries) to ``d2``
    (m2, D): the one matcher of the project.

    Row i of d1 is matched to j = its nearest row of d2 (on equal distances the lowest index, as
    ``argmin``), and the pair (i, j) is kept when all the enabled tests pass:

    * ``mutual`` (cross-check): i is also the nearest row of d1 to d2[j] (lowest index on ties).
    * ``ratio`` (Lowe's test; None: off): best < ratio * second, with second the second-smallest
      distance of row i (an equal distance counts: two equally near rows fail). With
      ``ratio_floor`` > 0 the test is best < ratio * max(second, ratio_floor): an exact match
      (best = 0) then passes even when its descriptor is in d2 twice. A row with one candidate
      only has second = inf and passes.
    * ``ratio_both``: the ratio test also along the column, against the second-smallest distance
      from d2[j] to the rows of d1 (symmetric in the two sets).
    * ``max_distance``: best <= max_distance (for a strict gate best < g, pass
      ``np.nextafter(g, -np.inf)``: the same test on floats).

    ``metric``: ``"exact"`` or ``"gram"`` L2 on float64 (see :func:`descriptor_distances`), or an
    OpenCV norm (``cv2.NORM_L2``, ``cv2.NORM_HAMMING``...) computed by ``cv2.BFMatcher`` on the
    arrays as given (float32 or uint8), the numbers of OpenCV's own matcher.

    Returns :class:`Matches` sorted by idx1 (int64), with the distance of each match (float64).
    Empty sets give no matches, whatever their shapes. Swapping d1 and d2 with ``mutual=True``
    (and ``ratio_both`` or no ratio) swaps the pairs, up to ties.

    Example::

        >>> d = np.eye(3)
        >>> m = match_descriptors(d, d[[2, 0, 1]] + 0.01, ratio=0.8)
        >>> m.idx1.tolist(), m.idx2.tolist()
        ([0, 1, 2], [1, 2, 0])
    """
    if ratio is not None and not 0 < ratio <= 1:
        raise ValueError(f"ratio must be in (0, 1] or None, got {ratio!r}")
    if len(d1) == 0 or len(d2) == 0:
        return Matches(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
    need_cols = mutual or (ratio is not None and ratio_both)
    if isinstance(metric, str):
        D = descriptor_distances(d1, d2, metric)
        rows = np.arange(D.shape[0])
        j = np.argmin(D, axis=1)
        best = D[rows, j]
        second = np.partition(D, 1, axis=1)[:, 1] if D.shape[1] > 1 else np.full(D.shape[0], np.inf)
        if need_cols:
            i_back = np.argmin(D, axis=0)
            second_col = np.partition(D, 1, axis=0)[1, :] if D.shape[0] > 1 else np.full(D.shape[1], np.inf)
    else:
        a, b = np.asarray(d1), np.asarray(d2)
        if a.ndim != 2 or b.ndim != 2 or a.shape[1] != b.shape[1] or a.dtype != b.dtype:
            raise ValueError(f"descriptors must be (m, D) of one dtype, got {a.shape} {a.dtype} and {b.shape} {b.dtype}")
        j, best, second = _two_nearest(a, b, int(metric))
        rows = np.arange(len(a))
        if need_cols:
            i_back, _, second_col = _two_nearest(b, a, int(metric))
    keep = best <= max_distance
    if mutual:
        keep &= i_back[j] == rows
    if ratio is not None:
        for sec in (second, second_col[j]) if ratio_both else (second,):
            keep &= best < ratio * (np.maximum(sec, ratio_floor) if ratio_floor > 0 else sec)
    return Matches(rows[keep].astype(np.int64), j[keep].astype(np.int64), best[keep].astype(np.float64))


def match_features(f1: Features, f2: Features, strategy: str = "crosscheck", ratio: float = 0.8) -> Matches:
    """Brute-force matching of OpenCV features (:func:`match_descriptors` with the features'
    norm): strategy "crosscheck" (mutual nearest neighbours) or "ratio" (Lowe's test: best
    distance < ratio * second best; no match when f2 has fewer than two features). Sorted by
    increasing distance (stable: equal distances in the order of f1)."""
    if f1.norm != f2.norm:
        raise ValueError("feature sets use different descriptor norms (different methods)")
    empty = Matches(np.zeros(0, int), np.zeros(0, int), np.zeros(0))
    if len(f1) == 0 or len(f2) == 0:
        return empty
    if strategy == "crosscheck":
        m = match_descriptors(f1.descriptors, f2.descriptors, metric=f1.norm, mutual=True)
    elif strategy == "ratio":
        if not 0 < ratio <= 1:
            raise ValueError(f"ratio must be in (0, 1], got {ratio}")
        if len(f2) < 2:
            return empty
        m = match_descriptors(f1.descriptors, f2.descriptors, metric=f1.norm, mutual=False, ratio=ratio)
    else:
        raise ValueError(f"strategy must be 'crosscheck' or 'ratio', got {strategy!r}")
    if len(m) == 0:
        return empty
    order = np.argsort(m.distance, kind="stable")
    return Matches(m.idx1[order], m.idx2[order], m.distance[order])


def matched_points(f1: Features, f2: Features, m: Matches) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates (N, 2), (N, 2) of the matched keypoints."""
    return f1.points[m.idx1], f2.points[m.idx2]
