"""Epipole-based attitude consensus: robots align their headings from the epipoles of the images
they exchange with their one-hop neighbours (no robot is told any heading or position).

Source: 000_591438af36df7527.txt, "Multi robot control based on epipoles" (Montijano, Thunberg,
Hu, Sagues); the equations, frames and the derivations are in
:mod:`agents.multi.epipole_geometry`. Per step, robot i:

1. takes its features: the pinhole's landmark pixels and descriptors (``features: landmarks``) or
   SIFT/ORB keypoints of the rendered image (``features: image``, needs ``render: true``);
2. broadcasts them (:class:`EpipoleConsensusFeatures`, stamped with the image's step k);
3. for every neighbour j whose features arrived, matches descriptors (mutual nearest
   neighbours, never true ids), estimates F_ij robustly (agents.vision.fundamental: the
   normalised 8-point in float64 on every match when it leaves them all within
   ``ransac_threshold``, else USAC RANSAC and the 8-point on its inliers; symmetric in i and j), takes
   the epipoles e_ij, e_ji from the null spaces of F_ij and F_ij^T, and computes
   d_ij = arctan(e_ij / beta) - arctan(e_ji / beta);
4. turns by w_i = K sum_j w_ij (slides' frame, theta clockwise seen from above), applied as the
   framework's yaw rate -w_i, while driving forward at ``v``.

``ambiguity: oriented`` (default) takes w_ij = theta_ij estimated from the *oriented* epipoles
(eq. (B) of epipole_geometry: d_ij + pi when both cameras are in front of each other), which
resolves the slides' theta_ij = pi => e_ij = e_ji ambiguity, so any initial headings off the
measure-zero antipodal set converge; ``ambiguity: slides`` uses the slides' geodesic of d_ij, which
converges when neighbours start within pi/2 and otherwise may lock pairs antiparallel.

``beta``: null = calibrated, beta = alpha from the camera's K (exact relative orientation: the
law is the standard consensus w_i = K sum wrap(theta_j - theta_i)); a number = uncalibrated (the
robot assumes focal beta and the principal point at the image centre; it never reads K).

``pairing: synchronous`` (default) pairs the neighbour's features of step k with the robot's own
features of the same step k, so i and j solve the same two-view problem and w_ij = -w_ji holds
exactly without noise (the price: the law acts on geometry one step old). ``pairing: latest`` pairs
them with the robot's current image, the information pattern of ``heading_consensus`` (own heading
now, the neighbour's from the last message).

Decision.info: ``w_i`` (the slides' w_i, before the body's limit), ``links`` (neighbours used),
``neighbours`` (messages received), and per-neighbour slots (``info_slots`` long, NaN padded,
sorted by neighbour index): ``pair_nbr`` (agent index), ``pair_d`` (d_ij), ``pair_w`` (w_ij),
``pair_e_ij``, ``pair_e_ji`` (pixels), ``pair_s`` (depth-sign product), ``pair_inliers``,
``pair_k`` and ``pair_k_own`` (steps of the neighbour's and the own image used).

Other parameters: ``history`` own images kept for the synchronous pairing (at least
``comms.latency + 1``); ``min_inliers`` / ``min_inlier_ratio`` decide when two views share
enough to use the link (a forward camera shares nothing with a neighbour looking away, so the
usable-link graph is the comm graph minus such pairs); ``ransac_threshold`` in pixels.
"""

from __future__ import annotations

from typing import Annotated, Literal

import cv2
import msgspec
import numpy as np

from agents.base import AgentSpec, Behaviour, Decision
from agents.multi.epipole_geometry import assumed_intrinsics, mutual_nearest, relative_heading, slides_to_framework_rate
from agents.observations import CameraReading, Observation
from agents.vision.features import Features, detect_and_describe, match_features
from agents.vision.fundamental import eight_point, estimate_fundamental_robust, sampson_distance
from comms.messages import Message


PAIR_KEYS = ("pair_nbr", "pair_d", "pair_w", "pair_e_ij", "pair_e_ji", "pair_s", "pair_inliers", "pair_k", "pair_k_own")


class EpipoleConsensusFeatures(Message):
    """One robot's image features: pixels ``uv`` (N, 2), descriptors ``desc`` (N, D) (float32 for
    landmark descriptors and SIFT, uint8 for ORB), taken at step ``k`` by agent ``index`` with an
    image of ``size`` (width, height); ``K`` only when the robots are calibrated."""

    k: int
    index: int
    uv: np.ndarray
    desc: np.ndarray
    size: tuple[int, int]
    K: np.ndarray | None = None


class EpipoleConsensus(Behaviour):
    """Align headings from the epipoles of images exchanged with one-hop neighbours."""

    name = "epipole_consensus"

    class Params(msgspec.Struct, forbid_unknown_fields=True):
        K: Annotated[float, msgspec.Meta(gt=0)] = 0.3
        v: float = 0.0
        w_max: Annotated[float, msgspec.Meta(gt=0)] = 2.0
        beta: Annotated[float, msgspec.Meta(gt=0)] | None = None
        ambiguity: Literal["oriented", "slides"] = "oriented"
        pairing: Literal["synchronous", "latest"] = "synchronous"
        camera: str = "camera"
        features: Literal["landmarks", "image"] = "landmarks"
        detector: Literal["sift", "orb"] = "sift"
        max_features: Annotated[int, msgspec.Meta(ge=0)] = 800
        landmark_desc_distance: Annotated[float, msgspec.Meta(gt=0)] = 0.6
        min_inliers: Annotated[int, msgspec.Meta(ge=8)] = 12
        min_inlier_ratio: Annotated[float, msgspec.Meta(ge=0, le=1)] = 0.3
        ransac_threshold: Annotated[float, msgspec.Meta(gt=0)] = 1.0
        ransac_iters: Annotated[int, msgspec.Meta(gt=0)] = 500
        history: Annotated[int, msgspec.Meta(gt=0)] = 4
        info_slots: Annotated[int, msgspec.Meta(gt=0)] = 12

    def reset(self, spec: AgentSpec, rng: np.random.Generator) -> None:
        super().reset(spec, rng)
        p = self.params
        cam = spec.sensors.get(p.camera)
        if cam is None or cam.get("kind") != "pinhole":
            raise ValueError(f"{spec.id}: params.camera: epipole_consensus needs a pinhole sensor named {p.camera!r}")
        if p.features == "image" and not cam.get("render", False):
            raise ValueError(f"{spec.id}: params.features: 'image' needs sensors.{p.camera}.render: true")
        self.history: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self.norm = cv2.NORM_HAMMING if (p.features == "image" and p.detector == "orb") else cv2.NORM_L2

    # -- features -------------------------------------------------------------------------
    def _features(self, cam: CameraReading) -> tuple[np.ndarray, np.ndarray]:
        p = self.params
        if p.features == "landmarks":
            return np.asarray(cam.uv, float), np.asarray(cam.desc, np.float32)
        if cam.image is None:
            raise ValueError(f"{self.spec.id}: the camera reading has no image (sensors.{p.camera}.render)")
        f = detect_and_describe(cam.image, p.detector, p.max_features)
        return f.points, f.descriptors

    def _match(self, own: tuple[np.ndarray, np.ndarray], nbr: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Mutual nearest neighbours by descriptor (symmetric in the two robots): exact L2 (k-d
        tree) for float descriptors (landmarks, SIFT; landmark matches farther than
        ``landmark_desc_distance`` are dropped), OpenCV's cross-checked Hamming matcher for ORB."""
        if self.norm == cv2.NORM_HAMMING:
            def feats(uv, desc):
                n = len(uv)
                return Features(uv, desc, self.norm, np.zeros(n), np.zeros(n), self.params.detector)

            m = match_features(feats(*own), feats(*nbr), "crosscheck")
            return own[0][m.idx1], nbr[0][m.idx2]
        limit = self.params.landmark_desc_distance if self.params.features == "landmarks" else np.inf
        i1, i2 = mutual_nearest(own[1], nbr[1], limit)
        return own[0][i1], nbr[0][i2]

    # -- the law --------------------------------------------------------------------------
    def _fundamental(self, x1: np.ndarray, x2: np.ndarray, seed: int) -> tuple[np.ndarray | None, np.ndarray]:
        """(F with x2^T F x1 = 0, or None, inlier mask): the normalised 8-point on the inliers of
        a robust fit. When the 8-point on every match already leaves each within
        ``ransac_threshold`` (Sampson distance), every match is an inlier and that is the fit
        (RANSAC would find the same consensus set and the same refit); otherwise USAC RANSAC
        (agents.vision.fundamental, seeded by ``seed``) and the 8-point on its inliers, in
        float64 (OpenCV's RANSAC works in float32)."""
        p = self.params
        none = np.zeros(len(x1), bool)
        try:
            F = eight_point(x1, x2)
        except ValueError:
            return None, none  # degenerate matches: so is any subset of them
        inl = sampson_distance(F, x1, x2) < p.ransac_threshold
        if inl.all():
            return F, inl
        try:
            _, inl = estimate_fundamental_robust(x1, x2, "ransac", p.ransac_threshold, 0.999, p.ransac_iters,
                                                 np.random.default_rng(seed))
        except ValueError:
            return None, none
        if inl.sum() < max(p.min_inliers, 8):
            return None, inl
        try:
            return eight_point(x1[inl], x2[inl]), inl
        except ValueError:
            return None, inl

    def _pair(self, cam: CameraReading, own: tuple[np.ndarray, np.ndarray], msg: EpipoleConsensusFeatures):
        """The pair estimate (or None when the views do not share enough) and the inlier count.

        Both robots of a pair solve the *same* problem: the robot with the lower index is image 1
        for the matching, the fit (RANSAC seeded by the pair and the step) and the 8-point refit;
        the other robot transposes F. So without noise the two get the same F and the same inliers.
        """
        p = self.params
        nbr = (np.asarray(msg.uv, float), np.asarray(msg.desc))
        i, j = self.spec.index, msg.index
        first, second = (own, nbr) if i < j else (nbr, own)
        x1, x2 = self._match(first, second)
        if len(x1) < p.min_inliers:
            return None, len(x1)
        F, inl = self._fundamental(x1, x2, (msg.k * 1_000_003 + min(i, j) * 1009 + max(i, j)) % (2**31))
        n_in = int(inl.sum())
        if F is None or n_in < p.min_inliers or n_in < p.min_inlier_ratio * len(x1):
            return None, n_in
        x_own, x_nbr = (x1[inl], x2[inl]) if i < j else (x2[inl], x1[inl])
        F_own = F if i < j else F.T                     # x_nbr^T F_own x_own = 0
        if p.beta is None:
            if msg.K is None:
                raise ValueError(f"{self.spec.id}: calibrated (beta: null) but robot {msg.sender} sent no K")
            K_own, K_nbr = np.asarray(cam.K, float), np.asarray(msg.K, float)
        else:
            K_own, K_nbr = assumed_intrinsics(p.beta, tuple(cam.size)), assumed_intrinsics(p.beta, tuple(msg.size))
        return relative_heading(F_own, x_own, x_nbr, K_own, K_nbr), n_in

    def step(self, obs: Observation, inbox: list[Message]) -> Decision:
        p = self.params
        cam: CameraReading = obs[p.camera]
        feats = self._features(cam)
        self.history[obs.k] = feats
        for k in [k for k in self.history if k <= obs.k - p.history]:
            del self.history[k]

        latest: dict[str, EpipoleConsensusFeatures] = {}
        for m in inbox:
            if isinstance(m, EpipoleConsensusFeatures) and (m.sender not in latest or m.k >= latest[m.sender].k):
                latest[m.sender] = m
        rows = []
        for m in sorted(latest.values(), key=lambda m: m.index):
            own = self.history.get(m.k) if p.pairing == "synchronous" else feats
            if own is None:
                continue
            est, n_in = self._pair(cam, own, m)
            if est is None:
                continue
            w_ij = est.w_oriented if p.ambiguity == "oriented" else est.w_slides
            k_own = m.k if p.pairing == "synchronous" else obs.k
            rows.append((m.index, est.d, w_ij, est.e_ij, est.e_ji, est.s, n_in, m.k, k_own))
        w_i = p.K * sum(r[2] for r in rows)
        turn = float(np.clip(slides_to_framework_rate(w_i), -p.w_max, p.w_max))

        slots = np.full((len(PAIR_KEYS), p.info_slots), np.nan)
        for c, r in enumerate(rows[: p.info_slots]):
            slots[:, c] = r
        info = {"w_i": float(w_i), "links": len(rows), "neighbours": len(latest)}
        info.update({n: slots[c] for c, n in enumerate(PAIR_KEYS)})
        out = EpipoleConsensusFeatures(k=obs.k, index=self.spec.index, uv=feats[0], desc=feats[1], size=tuple(cam.size),
                                       K=np.asarray(cam.K, float) if p.beta is None else None)
        return Decision(action=np.array([p.v, turn]), outbox=[out], info=info)
