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
  :func:`match_features` is its front for :class:`Features` ("crosscheck" or "ratio"), and
  :func:`match_descriptors_many` matches one set against several at once (a robot and its
  neighbours). Each match carries its descriptor distance (L2 for SIFT and synthetic
  descriptors, Hamming for binary ones), the "link error" used by the data-association methods.
  Exact L2 runs at about the speed of ``cv2.BFMatcher.knnMatch`` (``swarm bench matcher``): one
  float32 matrix product proposes the candidates, float64 re-checks decide, so the matches and
  distances are those of the float64 brute force (scipy's cdist), ties included.
"""

from __future__ import annotations

import itertools
import math
import threading
from dataclasses import dataclass
from functools import lru_cache
from typing import Callable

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
    "match_descriptors_many",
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


# unit roundoff of float32, and the size of one matrix product below which BLAS stays on one
# thread (OpenBLAS: 2^19 multiply-adds): larger products are split into blocks of this size, so
# that no product starts BLAS's thread pool, which on a loaded small machine only takes turns
# with the agents (timed by `swarm bench --only matcher`)
_U32 = float(np.finfo(np.float32).eps) / 2
_BLOCK_MACS = 1 << 19
_SCRATCH = threading.local()


def _scratch(slot: str, shape: tuple[int, ...], dtype: type) -> np.ndarray:
    """A work array of ``shape`` reused from call to call (one per thread and slot, grown as
    needed; its contents are garbage). A fresh array of a few hundred kB per call costs more in
    page faults than the arithmetic done in it, as the allocator hands the memory back each time."""
    n = math.prod(shape)
    buf = getattr(_SCRATCH, slot, None)
    if buf is None or buf.size < n or buf.dtype != dtype:
        buf = np.empty(max(n, 4096), dtype)
        setattr(_SCRATCH, slot, buf)
    return buf[:n].reshape(shape)


def _product(A: np.ndarray, BT: np.ndarray, out: np.ndarray) -> np.ndarray:
    """A @ BT in float32 into ``out``, in row blocks of at most ``_BLOCK_MACS`` multiply-adds."""
    per = max(1, _BLOCK_MACS // max(1, BT.shape[0] * BT.shape[1]))
    for s in range(0, A.shape[0], per):
        np.matmul(A[s : s + per], BT, out=out[s : s + per])
    return out


def _squared(aT: np.ndarray, bT: np.ndarray, r: np.ndarray | None, c: np.ndarray) -> np.ndarray:
    """Squared L2 distances of the pairs (column r of aT, column c of bT), aT (D, m1) and bT
    (D, m2) float64 (r None: every column of aT, in order), each summed along D in order (a
    sequential sum per pair, as scipy's cdist: the same numbers, bit for bit)."""
    diff = aT - bT[:, c] if r is None else aT[:, r] - bT[:, c]
    diff *= diff
    return np.add.accumulate(diff, axis=0, out=diff)[-1].copy()


def _nearest(seg: np.ndarray, other: np.ndarray, e: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per segment id of ``seg`` (sorted, each id once or more): the ``other`` index of the
    smallest ``e`` (the lowest index among equal values), that value, and the second-smallest
    (inf for a segment of one)."""
    order = np.lexsort((other, e, seg))
    s, o, v = seg[order], other[order], e[order]
    start = np.flatnonzero(np.concatenate(([True], s[1:] != s[:-1])))
    nxt = np.minimum(start + 1, len(s) - 1)
    return o[start], v[start], np.where((start + 1 < len(s)) & (s[nxt] == s[start]), v[nxt], np.inf)


class _Nearest:
    """Exact nearest column of each row of float32 squared distances ``q`` (n, m) (or of the rows
    ``sub``, indices that may repeat), from the float32 candidates and exact re-checks.

    ``eps`` (n,) bounds |q - exact squares / unit|. Per row: j0 is the float32 argmin and lo2 the
    second smallest float32 value. When no other index lies within 2 eps of the minimum
    (lo2 > q_j0 + 2 eps), j0 is the exact nearest; other rows are scanned in full on exact
    distances (lowest index on equal distances). As order statistics move by at most the
    perturbation, the exact second smallest squared distance lies in unit * [lo2 - eps, lo2 + eps]
    (``lo``, ``hi``, with ``second``); :meth:`exact_second` scans for it where a decision needs it.
    ``squared(rows, cols)`` gives exact squared distances. Results: ``j``, ``low`` (a lower bound
    of the nearest squared distance / unit) and :meth:`best` (the exact nearest squared distances
    of given rows)."""

    def __init__(self, q: np.ndarray, eps: np.ndarray, unit: float, second: bool, sub: np.ndarray | None,
                 squared: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> None:
        n, m = q.shape
        rows = np.arange(n)
        self.q, self.lines, self.squared = q, (rows if sub is None else sub), squared
        j0 = q.argmin(1)
        lo = q[rows, j0]
        if m == 1:
            lo2 = np.full(n, np.inf)
        else:
            q[rows, j0] = np.inf
            lo2 = q[rows, q.argmin(1)].astype(np.float64)
            q[rows, j0] = lo
        if sub is not None:
            j0, lo, lo2, eps = j0[sub], lo[sub], lo2[sub], eps[sub]
        self.j, self.lo2, self.eps = j0.copy(), lo2, eps
        self.low = lo - eps
        self.exact = np.full(len(j0), np.nan)  # the exact nearest squares found so far
        self.lo = np.maximum(lo2 - eps, 0.0) * unit if second else None
        self.hi = (lo2 + eps) * unit if second else None
        k = np.flatnonzero(lo2 <= lo + 2 * eps)
        if len(k):
            self.j[k], self.exact[k], sec = self._scan(k)
            if second:
                self.lo[k], self.hi[k] = sec, sec

    def _scan(self, k: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(nearest, its exact square, the exact second square) of the rows k, from every index
        within 2 eps of their second smallest float32 value (which holds the nearest and the
        second nearest)."""
        window = self.q[self.lines[k]]
        rr, cc = np.nonzero((window <= (self.lo2[k] + 2 * self.eps[k])[:, None]) & (window < np.inf))
        return _nearest(rr, cc, self.squared(self.lines[k][rr], cc))

    def best(self, idx: np.ndarray) -> np.ndarray:
        """The exact nearest squared distances of the rows ``idx``."""
        out = self.exact[idx]
        todo = np.isnan(out)
        if todo.any():
            out[todo] = self.squared(self.lines[idx[todo]], self.j[idx[todo]])
        return out

    def exact_second(self, idx: np.ndarray) -> np.ndarray:
        """The exact second squared distance of the rows ``idx``."""
        return self._scan(idx)[2]


def _ratio_pass(best: np.ndarray, side: _Nearest, idx: np.ndarray, ratio: float, floor: float) -> np.ndarray:
    """Lowe's test best < ratio * max(second, floor) (floor 0: against second) for the rows
    ``idx`` of ``side`` (best: their distances); decided on the second's bounds where they decide
    it, on its exact value else."""
    def limit(sq: np.ndarray) -> np.ndarray:
        s = np.sqrt(sq)
        return ratio * (np.maximum(s, floor) if floor > 0 else s)

    ok = best < limit(side.lo[idx])
    unsure = np.flatnonzero(~ok & (best < limit(side.hi[idx])))
    if len(unsure):
        ok[unsure] = best[unsure] < limit(side.exact_second(idx[unsure]))
    return ok


def _exact_matches(d1: np.ndarray, d2s: list[np.ndarray], mutual: bool, ratio: float | None, ratio_floor: float,
                   ratio_both: bool, max_distance: float) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per descriptor set d2 of ``d2s``: (j, best, keep), for every row of d1 its exact L2
    nearest row j of d2, that distance where the pair is kept (float64, bit for bit the float64
    brute force's: sqrt(sum (a - b)^2) summed in order, as scipy's cdist; inf elsewhere), and
    whether the pair passes the tests of :func:`match_descriptors` (mutual, ratio, gate).

    Squared distances come from one float32 product of d1 with every d2 at once,
    [a, |a|^2, 1] . [-2 b, 1, |b|^2] (on the descriptors scaled by a power of two to |a|, |b|
    <= 1: exact), whose error is below eps = (2 D + 16) u32 (|a| + max |b|)^2 (u32 the unit
    roundoff: the rounding of the inputs to float32, the D + 2 term dot product and its sum;
    about twice the worst case). Indices within 2 eps of a row's float32 minimum are its
    candidates: for well separated descriptors the argmin alone, which is then the exact nearest.
    The distances that decide something are computed again in float64 (ambiguous windows, the
    nearest distance of the rows that can pass the gate and the mutual test, a second distance
    whose bounds do not settle a ratio test), so the result is that of the float64 brute force,
    ties included (:class:`_Nearest`)."""
    aT = np.array(np.asarray(d1).T, dtype=np.float64, order="C")  # (D, m1)
    sizes = [len(d) for d in d2s]
    starts = np.array([0, *itertools.accumulate(sizes)])
    bT = np.array((np.concatenate(d2s) if len(d2s) > 1 else np.asarray(d2s[0])).T, dtype=np.float64, order="C")  # (D, M)
    D, m1 = aT.shape
    na, nb = np.einsum("ij,ij->j", aT, aT), np.einsum("ij,ij->j", bT, bT)
    if not (np.isfinite(na).all() and np.isfinite(nb).all()):
        raise ValueError("descriptors must be finite (no NaN or inf, squares below 1e308)")
    big = max(float(na.max()), float(nb.max()))
    scale = 2.0 ** -int(np.frexp(np.sqrt(big))[1]) if big > 0 else 1.0
    A = np.empty((m1, D + 2), np.float32)
    A[:, :D], A[:, D], A[:, D + 1] = aT.T * scale, na * scale**2, 1.0
    k = (2 * D + 16) * _U32
    ra, rb = np.sqrt(na) * scale, np.sqrt(nb) * scale
    unit = 1.0 / scale**2
    second = ratio is not None
    B, w = len(d2s), max(sizes)
    # the squares of d1 against every d2 as one (B, m1, w) block, each d2 padded to w columns set
    # to +inf after the product: never anybody's nearest
    BT = np.empty((B, D + 2, w), np.float32)
    sq = _scratch("product", (B, m1, w), np.float32)
    for b, (s, e) in enumerate(zip(starts[:-1], starts[1:])):
        BT[b, :D, : e - s] = bT[:, s:e] * (-2.0 * scale)
        BT[b, D, : e - s], BT[b, D + 1, : e - s] = 1.0, nb[s:e] * scale**2
        BT[b, :, e - s :] = 0.0
        _product(A, BT[b], sq[b])
        sq[b, :, e - s :] = np.inf
    if B == 1:
        rows = np.arange(m1)
        near = _Nearest(sq[0], k * (ra + rb.max()) ** 2, unit, second, None, lambda r, c: _squared(aT, bT, r, c))
    else:
        block = np.repeat(np.arange(B), m1)
        rows = np.tile(np.arange(m1), B)
        rb_max = np.maximum.reduceat(rb, starts[:-1])
        near = _Nearest(sq.reshape(B * m1, w), k * (np.tile(ra, B) + rb_max[block]) ** 2, unit, second, None,
                        lambda r, c: _squared(aT, bT, rows[r], c + starts[block[r]]))
    # the rows that can pass: within the gate on their float32 bound, and mutual nearest neighbours
    keep = near.low <= (max_distance * scale) ** 2 if np.isfinite(max_distance) else np.ones(len(rows), bool)
    if mutual or (second and ratio_both):
        # the matched columns of every d2: the nearest row of d1 to each (and its second
        # distance), on the transposed squares (rows are faster to scan than columns)
        sqT = _scratch("transposed", (B, w, m1), np.float32)
        for b in range(B):
            cv2.transpose(sq[b], sqT[b])
        eps_c = k * (ra.max() + rb) ** 2
        if B == 1:
            back = _Nearest(sqT[0], eps_c, unit, second and ratio_both, near.j, lambda c, r: _squared(bT, aT, c, r))
        else:
            padded = np.concatenate([np.arange(n) + b * w for b, n in enumerate(sizes)])  # real column -> padded
            eps_p = np.zeros(B * w)
            eps_p[padded] = eps_c
            at = np.full(B * w, -1)
            at[padded] = np.arange(len(padded))
            back = _Nearest(sqT.reshape(B * w, m1), eps_p, unit, second and ratio_both, near.j + block * w,
                            lambda c, r: _squared(bT, aT, at[c], r))
        if mutual:
            keep &= back.j == rows
    idx = np.flatnonzero(keep)
    best = np.full(len(rows), np.inf)
    best[idx] = np.sqrt(near.best(idx))
    keep[idx] = best[idx] <= max_distance
    if second:
        idx = np.flatnonzero(keep)
        keep[idx] = _ratio_pass(best[idx], near, idx, ratio, ratio_floor)
        if ratio_both:
            idx = np.flatnonzero(keep)
            keep[idx] = _ratio_pass(best[idx], back, idx, ratio, ratio_floor)
    return [(near.j[b * m1 : (b + 1) * m1], best[b * m1 : (b + 1) * m1], keep[b * m1 : (b + 1) * m1]) for b in range(B)]


def _opencv_two_nearest(q: np.ndarray, t: np.ndarray, norm: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each row of q: (index of its nearest row of t, that distance, the second-nearest
    distance or inf), by OpenCV's brute force (cv2.batchDistance, the kernel of
    cv2.BFMatcher.knnMatch: the same numbers and the same order on ties, without DMatch objects)."""
    dtype = cv2.CV_32S if norm in (cv2.NORM_HAMMING, cv2.NORM_HAMMING2) or (norm == cv2.NORM_L1 and q.dtype == np.uint8) else cv2.CV_32F
    dist, idx = cv2.batchDistance(q, t, dtype, normType=norm, K=min(2, len(t)))
    second = dist[:, 1].astype(np.float64) if dist.shape[1] > 1 else np.full(len(q), np.inf)
    return idx[:, 0].astype(np.int64), dist[:, 0].astype(np.float64), second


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

    ``metric``: ``"exact"`` (default): L2 of the float64 brute force, sqrt(sum (a - b)^2) per
    pair (0 exactly for identical rows), found through one float32 matrix product and an exact
    re-check of the few candidates it leaves (see ``_exact_two_nearest``): the matches and
    distances of the float64 brute force, ties included, at about the cost of one
    ``cv2.BFMatcher.knnMatch``. Or an OpenCV
    norm (``cv2.NORM_L2``, ``cv2.NORM_HAMMING``...): OpenCV's brute force on the arrays as given
    (float32 or uint8), the numbers and tie order of ``cv2.BFMatcher.knnMatch``.

    Returns :class:`Matches` sorted by idx1 (int64), with the distance of each match (float64).
    Empty sets give no matches, whatever their shapes. Swapping d1 and d2 with ``mutual=True``
    (and ``ratio_both`` or no ratio) swaps the pairs, up to ties. Non-finite descriptors are a
    ValueError.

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
    if isinstance(metric, str):
        return match_descriptors_many(d1, [d2], metric=metric, mutual=mutual, ratio=ratio, ratio_floor=ratio_floor,
                                      ratio_both=ratio_both, max_distance=max_distance)[0]
    a, b = np.asarray(d1), np.asarray(d2)
    if a.ndim != 2 or b.ndim != 2 or a.shape[1] != b.shape[1] or a.dtype != b.dtype:
        raise ValueError(f"descriptors must be (m, D) of one dtype, got {a.shape} {a.dtype} and {b.shape} {b.dtype}")
    j, best, second = _opencv_two_nearest(a, b, int(metric))
    rows = np.arange(len(a))
    if mutual or (ratio is not None and ratio_both):
        back, _, second_back = _opencv_two_nearest(b, a, int(metric))
        i_back, second_col = back[j], second_back[j]
    keep = best <= max_distance
    if mutual:
        keep &= i_back == rows
    if ratio is not None:
        for sec in (second, second_col) if ratio_both else (second,):
            keep &= best < ratio * (np.maximum(sec, ratio_floor) if ratio_floor > 0 else sec)
    return Matches(rows[keep], j[keep].astype(np.int64), best[keep])


def match_descriptors_many(
    d1: np.ndarray,
    d2s: list[np.ndarray],
    *,
    metric: str = "exact",
    mutual: bool = True,
    ratio: float | None = None,
    ratio_floor: float = 0.0,
    ratio_both: bool = False,
    max_distance: float = np.inf,
) -> list[Matches]:
    """:func:`match_descriptors` of ``d1`` against each set of ``d2s`` (exact L2 only): the same
    matches, distances and order as one call per set, with one matrix product for all of them
    (a robot matching its features with every neighbour's)."""
    if metric != "exact":
        raise ValueError(f"metric must be 'exact' or an OpenCV norm, got {metric!r}")
    if ratio is not None and not 0 < ratio <= 1:
        raise ValueError(f"ratio must be in (0, 1] or None, got {ratio!r}")
    a = np.asarray(d1)
    bs = [np.asarray(d) for d in d2s]
    empty = Matches(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
    full = [b for b in bs if len(b)]
    if len(a) == 0 or not full:
        return [empty for _ in bs]
    for b in full:
        if a.ndim != 2 or b.ndim != 2 or a.shape[1] != b.shape[1]:
            raise ValueError(f"descriptors must be (m, D) with the same D, got {a.shape} and {b.shape}")
    found = iter(_exact_matches(a, full, mutual, ratio, ratio_floor, ratio_both, max_distance))
    rows = np.arange(len(a))
    out = []
    for b in bs:
        if not len(b):
            out.append(empty)
            continue
        j, best, keep = next(found)
        out.append(Matches(rows[keep], j[keep].astype(np.int64), best[keep]))
    return out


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
