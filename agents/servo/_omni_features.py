"""Point features of rendered panoramas for the 1D trifocal tensor law (``features: image``).

Source: 000_591438af36df7527.txt, slides "Visual control - TT based": the 1D TT is computed from
synthetic omnidirectional images (1024x768 px there), only the bearing of each feature is used,
and "TT: Trifocal tensor": sum_ijk T_ijk r1_i r2_j r3_k = 0 for each triplet of corresponding
bearings r1 (initial view C1), r2 (current C2), r3 (target C3); features: "SIFT" (slide
"Features").

Pipeline, all from the images a robot has (its goal panorama and its own readings), never from
ground truth:

1. ``detect``: SIFT (agents.vision.features.detect_and_describe) on the panorama padded by
   wrapping it around in azimuth, so that features across the seam (straight behind) are found;
   a keypoint is kept once, at its column in [-0.5, W - 0.5).
2. ``three_view_matches``: Lowe-ratio matches target -> initial and target -> current, kept when
   the initial -> current match of the same feature agrees (a three-view consistent cycle).
3. ``columns_to_bearings``: columns -> bearing angles beta (counter-clockwise from the heading,
   BearingReading's convention) -> the deck's bearing vectors r = (lateral right, forward)
   (agents.servo.frames.deck_bearings). The panorama is the renderer's cylindrical projection
   (swarm.sensing.render, "omnidirectional camera"): u = (pi - beta) W / (2 pi) - 0.5 mod W, with
   pixel centres at integer u, so beta = pi - 2 pi (u + 0.5) / W wrapped to (-pi, pi]. The column
   grows clockwise (to the right as seen from inside); the heading is the centre column.
   Only the column is used: the 1D camera needs the centre of projection and the vertical
   alignment, not the elevation (the deck: "reduce the camera calibration parameters required").
4. ``ransac_trifocal``: a seeded RANSAC over minimal 7-triplet linear estimates
   (agents.vision.trifocal1d), scored by the angular transfer error into the current view: the
   tensor contracted with r1 and r3 gives the line m_j = sum_ik T_ijk r1_i r3_k that r2 must be
   orthogonal to, and |r2 . m| / |m| is the sine of the angle between r2 and its prediction
   (radians for small errors).
"""

from __future__ import annotations

import cv2
import numpy as np

from agents.servo.frames import deck_bearings
from agents.vision.trifocal1d import estimate_trifocal1d_linear

__all__ = ["columns_to_bearings", "bearings_to_columns", "detect", "three_view_matches", "transfer_errors",
           "ransac_trifocal", "OmniTriplets"]


def columns_to_bearings(u: np.ndarray, width: int) -> np.ndarray:
    """Bearing angles (rad, counter-clockwise from the heading, in (-pi, pi]) of panorama columns
    ``u`` (pixel centres at integers) of an image ``width`` px wide (see the module docstring)."""
    u = np.asarray(u, dtype=float)
    b = np.pi - 2.0 * np.pi * (u + 0.5) / int(width)
    b = np.mod(b + np.pi, 2.0 * np.pi) - np.pi           # [-pi, pi)
    return np.where(b <= -np.pi, b + 2.0 * np.pi, b)     # (-pi, pi]


def bearings_to_columns(beta: np.ndarray, width: int) -> np.ndarray:
    """Inverse of ``columns_to_bearings``: columns in [-0.5, width - 0.5)."""
    w = int(width)
    return np.mod((np.pi - np.asarray(beta, dtype=float)) * w / (2.0 * np.pi), w) - 0.5


def detect(image: np.ndarray, method: str = "sift", pad: int = 24):
    """Features (agents.vision.features.Features) of a panorama, keypoints found across the
    azimuth seam too (the image is wrapped around by ``pad`` columns for detection)."""
    from agents.vision.features import Features, detect_and_describe

    img = np.asarray(image)
    if img.dtype != np.uint8 or img.ndim not in (2, 3):
        raise ValueError(f"panorama must be a uint8 image, got {img.dtype} {img.shape}")
    w = img.shape[1]
    padded = cv2.copyMakeBorder(img, 0, 0, pad, pad, cv2.BORDER_WRAP)
    f = detect_and_describe(padded, method)
    u = f.points[:, 0] - pad
    keep = (u >= -0.5) & (u < w - 0.5)
    pts = np.column_stack([u, f.points[:, 1]])[keep]
    return Features(pts, f.descriptors[keep], f.norm, f.sizes[keep], f.responses[keep], f.method)


def _ratio_map(fa, fb, ratio: float) -> np.ndarray:
    """For each feature of ``fa`` the index of its ratio-test match in ``fb`` (-1: none)."""
    from agents.vision.features import match_features

    out = np.full(len(fa), -1, int)
    m = match_features(fa, fb, "ratio", ratio)
    out[m.idx1] = m.idx2
    return out


def three_view_matches(f1, f2, f3, ratio: float = 0.8, cycle: bool = True,
                       map31: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Index triplets (i1, i2, i3) into features of the initial, current and target views:
    target -> initial and target -> current ratio-test matches, kept (``cycle``) only when the
    current feature's own ratio-test match in the initial view is the same feature. ``map31``
    (the target -> initial map, fixed during a run) may be passed in to save its computation."""
    m31 = _ratio_map(f3, f1, ratio) if map31 is None else map31
    m32 = _ratio_map(f3, f2, ratio)
    i3 = np.flatnonzero((m31 >= 0) & (m32 >= 0))
    i1, i2 = m31[i3], m32[i3]
    if cycle and len(i3):
        m21 = _ratio_map(f2, f1, ratio)
        ok = m21[i2] == i1
        i1, i2, i3 = i1[ok], i2[ok], i3[ok]
    return i1, i2, i3


def transfer_errors(T: np.ndarray, r1: np.ndarray, r2: np.ndarray, r3: np.ndarray, view: int = 2) -> np.ndarray:
    """Angular transfer error (rad, as a sine) of each triplet in ``view`` (1, 2 or 3): the tensor
    contracted with the other two bearings is the line m that the bearing must be orthogonal to,
    error = |r . m| / |m|. ``T`` (..., 2, 2, 2) may hold several tensors, giving (..., N).

    View 2 (the current one, predicted from the initial and target bearings) is the default: it
    stays well defined at C2 = C1 and at C2 = C3, where the transfer into view 3 (resp. view 1)
    degenerates (the contracted line vanishes and its direction is noise)."""
    T = np.asarray(T, dtype=float)
    r1, r2, r3 = (np.asarray(r, dtype=float) for r in (r1, r2, r3))
    if view == 1:
        m, r = np.einsum("...ijk,nj,nk->...ni", T, r2, r3), r1
    elif view == 2:
        m, r = np.einsum("...ijk,ni,nk->...nj", T, r1, r3), r2
    elif view == 3:
        m, r = np.einsum("...ijk,ni,nj->...nk", T, r1, r2), r3
    else:
        raise ValueError(f"view must be 1, 2 or 3, got {view}")
    return np.abs(np.sum(m * r, axis=-1)) / np.maximum(np.linalg.norm(m, axis=-1), 1e-12)


def ransac_trifocal(r1: np.ndarray, r2: np.ndarray, r3: np.ndarray, rng: np.random.Generator,
                    threshold: float, iters: int = 200) -> tuple[np.ndarray, np.ndarray]:
    """Seeded RANSAC of the 1D TT from bearing vector triplets (N, 2) each: minimal 7-triplet
    linear estimates scored by ``transfer_errors`` < ``threshold`` (rad), the best refitted on
    its inliers twice. Returns (T of unit norm, inlier mask); ValueError below 7 triplets."""
    n = len(r1)
    if n < 7:
        raise ValueError(f"the 1D trifocal tensor needs >= 7 bearing triplets, got {n}")
    r1, r2, r3 = (np.asarray(r, dtype=float) / np.linalg.norm(r, axis=1, keepdims=True) for r in (r1, r2, r3))
    A = np.einsum("ni,nj,nk->nijk", r1, r2, r3).reshape(n, 8)
    best = np.ones(n, bool)
    if n > 7:
        idx = np.argsort(rng.random((iters, n)), axis=1)[:, :7]
        _, _, Vt = np.linalg.svd(A[idx], full_matrices=True)          # (iters, 8, 8)
        Ts = Vt[:, -1].reshape(iters, 2, 2, 2)
        counts = (transfer_errors(Ts, r1, r2, r3) < threshold).sum(axis=1)
        Tb = Ts[int(np.argmax(counts))]
        best = transfer_errors(Tb, r1, r2, r3) < threshold
    if best.sum() < 7:
        best = np.ones(n, bool)
    T = estimate_trifocal1d_linear(r1[best], r2[best], r3[best])
    for _ in range(2):
        inl = transfer_errors(T, r1, r2, r3) < threshold
        if inl.sum() < 7:
            break
        best = inl
        T = estimate_trifocal1d_linear(r1[best], r2[best], r3[best])
    return T, best


class OmniTriplets:
    """Bearing triplets (initial, current, target) from panoramas: the target's and the initial
    view's features and their match map are computed once, the current view's at every call."""

    def __init__(self, target_image: np.ndarray, method: str = "sift", ratio: float = 0.8) -> None:
        if target_image is None:
            raise ValueError("features: image needs the bearing sensor's `render: true` (the goal panorama is missing)")
        self.method, self.ratio = method, ratio
        self.width = int(np.asarray(target_image).shape[1])
        self.f3 = detect(target_image, method)
        self.f1 = None
        self.map31 = None

    def set_initial(self, image: np.ndarray) -> None:
        if image is None:
            raise ValueError("features: image needs the bearing sensor's `render: true` (no panorama in the reading)")
        self.f1 = detect(image, self.method)
        self.map31 = _ratio_map(self.f3, self.f1, self.ratio)

    def triplets(self, image: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Deck bearing vectors (r1, r2, r3), (N, 2) each, of the three-view matches."""
        if self.f1 is None:
            raise ValueError("OmniTriplets.set_initial must be called with the initial panorama first")
        f2 = detect(image, self.method)
        if np.asarray(image).shape[1] != self.width:
            raise ValueError("the current panorama's width differs from the goal's")
        i1, i2, i3 = three_view_matches(self.f1, f2, self.f3, self.ratio, map31=self.map31)
        return tuple(deck_bearings(columns_to_bearings(f.points[i, 0], self.width))
                     for f, i in ((self.f1, i1), (f2, i2), (self.f3, i3)))
