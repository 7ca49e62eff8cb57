"""The 1D trifocal tensor (TT) of the trifocal servo law (agents.servo.trifocal_law), tracked view
to view: bearing triplets, the linear estimate kept continuous, its normalisation, the rejection of
inconsistent estimates, and the heading read from the tensor in the orientation step.

Source: 000_591438af36df7527.txt, slides "Visual control - TT based": the tensor of the initial
view C1, the current C2 and the target C3 (the tensor table), "Five corresponding points" with
sum_ijk T_ijk u_i v_j w_k = 0 per triplet, "Values of the trifocal tensor in particular
locations" (C2 = C1, C2 = C3), and the slide's normalisation "T_N = T121". Frame and bearings as
agents.servo.trifocal_law (``frames.deck_bearings``: r = (lateral right, forward)).

Pipeline per tick (``TensorTracker.update``):

1. ``TripletSource``: bearing triplets (initial, current, target). ``features: desc``: the bearing
   readings matched by descriptor through the target (``triplets``). ``features: image``: SIFT
   keypoints of the rendered panoramas, matched target -> initial, target -> current with an
   initial -> current cycle check, columns converted to bearings, then a seeded RANSAC on the
   transfer error into the current view (``ransac_px`` columns); the inliers are the triplets
   (agents.servo._omni_features). A tick without a panorama (``render_every`` > 1) has none: the
   tracker holds its tensor.
2. ``estimate_with_prior``: the linear estimate (agents.vision.trifocal1d, N >= 7 triplets), one
   step of shifted inverse iteration from the previous tensor.
3. ``normalise_tensor``: scale and sign. ``T121`` divides by T121 (the slide's); it fails where
   T121 = ty1 cos(phi2) + tx2 sin(phi1) crosses 0, i.e. where the robot turns ~90 deg away from the
   target heading, which the constant-bearing paths of xi^d do for lateral offsets above ~ half
   the depth. ``norm`` divides by the Frobenius norm with the sign kept by continuity (T121 > 0 at
   the first estimate, T121 = -y1 > 0 for a start behind the target).
4. ``consistency``: an estimate whose direction differs from the previous one (|cos| <
   ``min_consistency`` between the two 8-vectors) is rejected and the previous tensor kept, at
   most ``max_rejected`` times in a row: the previous tensor is then stale, and a tensor kept for
   ever would freeze the robot's view of itself.

Why 2 and 4, and ``orientation_tracked``: near the goal position the current and target centres
coincide and, as at the start, the linear estimate loses rank. At C2 = C3 the table gives
T_ijk = a_i B_jk, a = (ty1, -tx1), B = [[s2, -c2], [c2, s2]], and every a' (x) B satisfies the
triplets (a 2D null space). With noise the plain estimate (the smallest singular vector) wanders in
it: the a part drifts, T122/T112 crosses 0/0 (the robot turns by pi) and the sign of xi1's
response to v can flip (the robot drives away). ``HeadingTracker`` reads phi2 from the factor B
only, which the data do fix there.

Every ValueError here (too few triplets, a degenerate design matrix, T121 ~ 0, no panorama yet)
means "no tensor this tick"; the law decides what that means for the robot.
"""

from __future__ import annotations

import numpy as np

from agents.servo.frames import deck_bearings
from agents.servo.matching import match_descriptors
from agents.servo._omni_features import OmniTriplets, ransac_trifocal
from agents.vision.trifocal1d import estimate_trifocal1d_linear

Triplets = tuple[np.ndarray, np.ndarray, np.ndarray]


def normalise_tensor(T: np.ndarray, how: str = "T121", previous: np.ndarray | None = None,
                     min_T121: float = 1e-6) -> np.ndarray:
    """Fix the scale and sign of a linear estimate: ``T121`` divides by T121 (the slide's);
    ``norm`` divides by the Frobenius norm with the sign that keeps T121 > 0 at the first estimate
    and continuity (positive inner product with ``previous``) after."""
    T = np.asarray(T, dtype=float).reshape(2, 2, 2)
    if how == "T121":
        if abs(T[0, 1, 0]) < min_T121 * np.linalg.norm(T):
            raise ValueError("T121 ~ 0: the tensor cannot be normalised by T121 (robot turned ~90 deg from the target heading)")
        return T / T[0, 1, 0]
    Tn = T / np.linalg.norm(T)
    sgn = np.sign(np.sum(Tn * previous)) if previous is not None else np.sign(Tn[0, 1, 0])
    return Tn * (sgn if sgn != 0 else 1.0)


def estimate_with_prior(r1: np.ndarray, r2: np.ndarray, r3: np.ndarray, previous: np.ndarray | None,
                        prior: float) -> np.ndarray:
    """Linear TT estimate kept continuous where the triplets leave it undetermined.

    With S = A^T A / N (A the linear design matrix of the bearing triplets, unit bearings,
    agents.vision.trifocal1d) and e8 its smallest eigenvalue (the residual level: 0 without noise,
    ~ sigma^2 with bearing noise sigma), returns (S + prior e8 I)^-1 t_prev normalised: one step
    of shifted inverse iteration from the previous tensor. Directions the data fix (eigenvalues
    >> e8) come from the data; in the near-null space (e.g. current and target centres
    coinciding, where the plain estimate picks an arbitrary vector of a 2D null space) the
    previous tensor's components are kept. ``previous`` None or ``prior`` 0: the plain estimate
    (the smallest eigenvector). Scale and sign as the plain one's (fixed by ``normalise_tensor``).
    """
    T0 = estimate_trifocal1d_linear(r1, r2, r3)
    if previous is None or prior <= 0:
        return T0
    r = [np.asarray(x, float) / np.linalg.norm(x, axis=1, keepdims=True) for x in (r1, r2, r3)]
    A = np.einsum("ni,nj,nk->nijk", *r).reshape(len(r[0]), 8)
    S = A.T @ A / len(A)
    e8 = max(float(np.linalg.eigvalsh(S)[0]), 0.0)
    if e8 <= 1e-15 * np.trace(S):
        return T0  # noise-free: the plain estimate is exact
    t = np.linalg.solve(S + prior * e8 * np.eye(8), np.asarray(previous, float).reshape(8))
    return (t / np.linalg.norm(t)).reshape(2, 2, 2)


def consistency(T: np.ndarray, previous: np.ndarray) -> float:
    """|cos| of the angle between two tensors (1: the same up to scale)."""
    return float(abs(np.sum(T * previous)) / (np.linalg.norm(T) * np.linalg.norm(previous)))


def orientation_error(T: np.ndarray) -> float:
    """phi2 at the position goal from T122 = ty1 s2, T112 = -ty1 c2 (ty1 > 0 with our sign):
    atan2(T122, -T112). The slide's w = k_w T122/T112 = -k_w tan(phi2) near phi2 = 0; the angle
    instead of the tangent converges to phi2 = 0 from |phi2| > 90 deg too (the tangent's law would
    settle at phi2 = pi there)."""
    return float(np.arctan2(T[0, 1, 1], -T[0, 0, 1]))


def orientation_tracked(T: np.ndarray, reference: float) -> float:
    """phi2 at the position goal, free of the part of T the data leave undetermined there.

    At C2 = C3 (t2 = 0) the table gives T_ijk = a_i B_jk with a = (ty1, -tx1) and B = [[s2, -c2],
    [c2, s2]] (j, k as rows, columns): the 2 x 4 unfolding T_i,(jk) has rank 1 and so has every
    tensor a' (x) B, whatever a', that the triplets satisfy there (the 2D null space of the linear
    estimate). The leading right singular vector gives B up to sign, hence phi2 = atan2(B11 + B22,
    B21 - B12) up to pi, which is resolved by taking the value nearest ``reference`` (the previous
    estimate advanced by the commanded w dt). ``orientation_error`` instead divides T122 by T112 =
    -a1 c2 and breaks when the undetermined a drifts through a1 = 0 (the robot then turns by pi)."""
    _, _, Vt = np.linalg.svd(np.asarray(T, dtype=float).reshape(2, 4))
    B = Vt[0].reshape(2, 2)
    c = float(np.arctan2(B[0, 0] + B[1, 1], B[1, 0] - B[0, 1]))
    c = reference + np.mod(c - reference + np.pi / 2, np.pi) - np.pi / 2
    return float(np.arctan2(np.sin(c), np.cos(c)))


def triplets(r1, r2, r3) -> Triplets:
    """Bearing triplets (initial, current, target) matched by descriptor (through the target)."""
    a3, a1 = match_descriptors(r3.desc, r1.desc)
    b3, b2 = match_descriptors(r3.desc, r2.desc)
    common, ia, ib = np.intersect1d(a3, b3, return_indices=True)
    return (deck_bearings(r1.bearings[a1[ia]]), deck_bearings(r2.bearings[b2[ib]]), deck_bearings(r3.bearings[common]))


class TripletSource:
    """Bearing triplets (initial, current, target) from the robot's own readings and its goal
    reading: descriptor matches of the BearingReadings, or (``panoramas``) SIFT three-view matches
    of the rendered panoramas, the inliers of a seeded RANSAC on the transfer error.

    ``matches`` is this tick's (triplets, inliers) of the RANSAC, None when there was none."""

    def __init__(self, goal, panoramas: bool = False, ratio: float = 0.8, ransac_px: float = 2.0,
                 ransac_iters: int = 200, rng: np.random.Generator | None = None) -> None:
        self.goal = goal
        self.omni = OmniTriplets(goal.image, ratio=ratio) if panoramas else None
        self.ransac_px, self.ransac_iters, self.rng = ransac_px, ransac_iters, rng
        self.initial = None
        self.matches: tuple[float, float] | None = None

    def set_initial(self, reading) -> None:
        """The initial view C1 (the first reading)."""
        self.initial = reading
        if self.omni is not None:
            self.omni.set_initial(reading.image)

    def __call__(self, current) -> Triplets | None:
        """The triplets of the current reading; None when it carries no panorama. ValueError
        when RANSAC has fewer than 7 triplets."""
        self.matches = None
        if self.omni is None:
            return triplets(self.initial, current, self.goal)
        if current.image is None:
            return None
        r1, r2, r3 = self.omni.triplets(current.image)
        threshold = self.ransac_px * 2.0 * np.pi / self.omni.width
        _, inl = ransac_trifocal(r1, r2, r3, self.rng, threshold, self.ransac_iters)
        self.matches = (float(len(r1)), float(inl.sum()))
        return r1[inl], r2[inl], r3[inl]


class TensorTracker:
    """The normalised tensor of (initial, current, target), tracked from tick to tick.

    State: the last accepted tensor ``T`` (the prior of the next estimate and the reference of the
    sign and the consistency test), the number of rejected estimates ``rejected`` and the length of
    the current run of rejections."""

    def __init__(self, source: TripletSource, normalise: str = "norm", prior: float = 0.0,
                 min_consistency: float = 0.0, max_rejected: int = 10) -> None:
        self.source = source
        self.normalise, self.prior = normalise, prior
        self.min_consistency, self.max_rejected = min_consistency, max_rejected
        self.T: np.ndarray | None = None
        self.rejected = 0
        self._rejected_run = 0

    def update(self, current) -> np.ndarray:
        """The tensor at the current reading (2, 2, 2), normalised (module docstring, steps 1-4).

        Without a panorama this tick the last tensor is held (normalised and tested as an
        estimate). ValueError when there is no tensor: too few or degenerate triplets, T121 ~ 0
        (``normalise: T121``), or no panorama before the first tensor."""
        trip = self.source(current)
        if trip is None:
            if self.T is None:
                raise ValueError("no panorama yet")
            T_raw = self.T
        else:
            T_raw = estimate_with_prior(*trip, self.T, self.prior)
        T = normalise_tensor(T_raw, self.normalise, self.T)
        if self.T is not None and consistency(T, self.T) < self.min_consistency:
            if self._rejected_run < self.max_rejected:
                T = self.T  # an outlier estimate: keep the previous tensor
                self.rejected += 1
                self._rejected_run += 1
            else:
                self._rejected_run = 0  # the previous tensor is stale: start again from the data
        else:
            self._rejected_run = 0
        self.T = T
        return T


class HeadingTracker:
    """phi2 (the heading error at the position goal) in the orientation step, continuous in time:
    ``orientation_tracked`` with the reference the previous value advanced by the heading change
    commanded since (started from ``orientation_error``)."""

    def __init__(self) -> None:
        self.phi2: float | None = None

    def update(self, T: np.ndarray, turned: float) -> float:
        """phi2 from tensor ``T``; ``turned`` (rad) the commanded w dt of the last tick."""
        ref = orientation_error(T) if self.phi2 is None else self.phi2 + turned
        self.phi2 = orientation_tracked(T, ref)
        return self.phi2
