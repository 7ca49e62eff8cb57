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

``correspondences: descriptors`` (default) matches the two robots' descriptors (mutual nearest
neighbours); ``correspondences: labels`` takes them from the global labels of a distributed
association layer stepped before this one on the same robot (``labels_from``, e.g.
``behaviour: [data_association, epipole_consensus]``): the robot tags its current features with
the final labels of the features the association labelled (its own features, matched to its own
current ones by descriptor within ``relabel_distance``: a local operation), sends (uv, labels)
and pairs a neighbour's features by equal label. A final label is the same on every robot that
holds the feature; until the association has final labels, the robot has none and waits.

``model: general`` (default) fits the general F (8-point, RANSAC when a match is out);
``model: planar`` the planar-motion F of cameras at one height turning about the vertical
(agents.vision.planar_motion, the servo laws' model: 4 unknowns instead of 8, so far fewer
matches make a well-conditioned estimate, which is what noisy features between nearby robots
need).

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
from agents.geometry import Pos, PosInt, Prob
from agents.multi.epipole_geometry import assumed_intrinsics, mutual_nearest, relative_headings, slides_to_framework_rate
from agents.observations import CameraReading, Observation
from agents.spec import CameraSpec, Needs, SensorNeed
from agents.vision.features import Features, detect_and_describe, match_descriptors_many, match_features
from agents.vision.fundamental import eight_point_many, estimate_fundamental_robust, sampson_distance_many, segments
from agents.vision.planar_motion import planar_fundamental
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
    labels: np.ndarray | None = None  # (N,) global labels of the features (-1: none), labels mode


class EpipoleConsensus(Behaviour):
    """Align headings from the epipoles of images exchanged with one-hop neighbours."""

    name = "epipole_consensus"
    messages = (EpipoleConsensusFeatures,)

    class Params(msgspec.Struct, forbid_unknown_fields=True):
        K: Pos = 0.3
        v: float = 0.0
        w_max: Pos = 2.0
        beta: Pos | None = None
        ambiguity: Literal["oriented", "slides"] = "oriented"
        model: Literal["general", "planar"] = "general"
        pairing: Literal["synchronous", "latest"] = "synchronous"
        camera: str = "camera"
        features: Literal["landmarks", "image"] = "landmarks"
        detector: Literal["sift", "orb"] = "sift"
        max_features: Annotated[int, msgspec.Meta(ge=0)] = 800
        landmark_desc_distance: Pos = 0.6
        min_inliers: Annotated[int, msgspec.Meta(ge=8)] = 12
        min_inlier_ratio: Prob = 0.3
        ransac_threshold: Pos = 1.0
        ransac_iters: PosInt = 500
        history: PosInt = 4
        info_slots: PosInt = 12
        correspondences: Literal["descriptors", "labels"] = "descriptors"
        labels_from: str = "data_association"
        relabel_distance: Pos = 1.5

    @classmethod
    def needs(cls, p: Params) -> Needs:
        return Needs(sensors={p.camera: SensorNeed(CameraSpec, param="camera", render=p.features == "image")},
                     body=("unicycle",), after=(p.labels_from,) if p.correspondences == "labels" else ())

    def reset(self, spec: AgentSpec, rng: np.random.Generator) -> None:
        super().reset(spec, rng)
        p = self.params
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

    def _labelled(self, obs: Observation, feats: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
        """Global labels (-1: none) of the current features, from the association layer's products:
        the labelled features are the robot's own, matched to the current ones by descriptor."""
        up = obs.upstream.get(self.params.labels_from)
        labels = np.full(len(feats[0]), -1, dtype=np.int64)
        if not up or not len(feats[0]) or not np.any(np.asarray(up["labels"]) >= 0):
            return labels
        final = np.asarray(up["labels"], np.int64) >= 0   # a final label is the same on every robot
        ref_desc, ref_labels = np.asarray(up["desc"], np.float32)[final], np.asarray(up["labels"], np.int64)[final]
        i_cur, i_ref = mutual_nearest(np.asarray(feats[1], np.float32), ref_desc, self.params.relabel_distance)
        labels[i_cur] = ref_labels[i_ref]
        return labels

    def _matches(self, own: tuple[np.ndarray, np.ndarray], nbrs: list[EpipoleConsensusFeatures]) -> list[tuple[np.ndarray, np.ndarray]]:
        """Pixel matches (x1, x2) with each neighbour, in the pair's canonical order (x1 in the
        image of the robot with the lower index, sorted by its feature index): mutual nearest
        neighbours by descriptor, symmetric in the two robots. Exact L2 for float descriptors
        (landmarks, SIFT; landmark matches farther than ``landmark_desc_distance`` are dropped),
        against every neighbour in one batch (agents.vision.features.match_descriptors_many);
        OpenCV's cross-checked Hamming matcher for ORB, pair by pair."""
        i = self.spec.index
        out = []
        if self.params.correspondences == "labels":  # equal final labels, in label order: the same pairs on both robots
            for m in nbrs:
                t1, t2 = np.flatnonzero(own[2] >= 0), np.flatnonzero(np.asarray(m.labels) >= 0)
                _, i1, i2 = np.intersect1d(own[2][t1], np.asarray(m.labels)[t2], assume_unique=True, return_indices=True)
                x_own, x_nbr = own[0][t1[i1]], np.asarray(m.uv, float)[t2[i2]]
                out.append((x_own, x_nbr) if i < m.index else (x_nbr, x_own))
            return out
        if self.norm == cv2.NORM_HAMMING:
            def feats(uv, desc):
                n = len(uv)
                return Features(uv, desc, self.norm, np.zeros(n), np.zeros(n), self.params.detector)

            for m in nbrs:
                nbr = (np.asarray(m.uv, float), np.asarray(m.desc))
                first, second = (own, nbr) if i < m.index else (nbr, own)
                mm = match_features(feats(*first), feats(*second), "crosscheck")
                out.append((first[0][mm.idx1], second[0][mm.idx2]))
            return out
        limit = self.params.landmark_desc_distance if self.params.features == "landmarks" else np.inf
        found = match_descriptors_many(own[1], [np.asarray(m.desc) for m in nbrs], mutual=True, max_distance=limit)
        for m, mm in zip(nbrs, found):
            x_own, x_nbr = own[0][mm.idx1], np.asarray(m.uv, float)[mm.idx2]
            if i < m.index:
                out.append((x_own, x_nbr))
            else:  # mutual nearest neighbours are the same pairs either way; order them by the neighbour's index
                order = np.argsort(mm.idx2, kind="stable")
                out.append((x_nbr[order], x_own[order]))
        return out

    # -- the law --------------------------------------------------------------------------
    def _fundamentals(self, pairs: list[tuple[np.ndarray, np.ndarray]], seeds: list[int]) -> tuple[np.ndarray, list[np.ndarray]]:
        """F (B, 3, 3) with x2^T F x1 = 0 (zero where none) and the inlier mask of each pair: the
        normalised 8-point on the inliers of a robust fit, for every pair in one batch
        (agents.vision.fundamental.eight_point_many). When the 8-point on every match already
        leaves each within ``ransac_threshold`` (Sampson distance), every match is an inlier and
        that is the fit (RANSAC would find the same consensus set and the same refit); otherwise
        USAC RANSAC (agents.vision.fundamental, seeded by the pair's ``seed``) and the 8-point on
        its inliers."""
        p = self.params
        F, ok = eight_point_many([a for a, _ in pairs], [b for _, b in pairs])
        X1, starts, seg = segments([a for a, _ in pairs])
        X2, _, _ = segments([b for _, b in pairs])
        inside = np.split(sampson_distance_many(F, X1, X2, seg) < p.ransac_threshold, starts[1:])
        inl = [inside[b] if ok[b] else np.zeros(len(pairs[b][0]), bool) for b in range(len(pairs))]
        redo = [b for b in range(len(pairs)) if ok[b] and not inl[b].all()]
        for b in redo:
            x1, x2 = pairs[b]
            try:
                _, inl[b] = estimate_fundamental_robust(x1, x2, "ransac", p.ransac_threshold, 0.999, p.ransac_iters,
                                                        np.random.default_rng(seeds[b]))
            except ValueError:
                inl[b] = np.zeros(len(x1), bool)
        if redo:
            F2, ok2 = eight_point_many([pairs[b][0][inl[b]] for b in redo], [pairs[b][1][inl[b]] for b in redo])
            F[redo] = np.where(ok2[:, None, None], F2, 0.0)
        return F, inl

    def _principal_points(self, cam: CameraReading, m: EpipoleConsensusFeatures) -> tuple[np.ndarray, np.ndarray]:
        """(principal point of image 1, of image 2) of a pair in its canonical order (image 1 the
        lower index's): from K when calibrated, the image centre when not (beta)."""
        p = self.params
        if p.beta is None:
            own, nbr = np.asarray(cam.K, float)[:2, 2], np.asarray(m.K, float)[:2, 2] if m.K is not None else None
        else:
            own, nbr = np.asarray(cam.size, float) / 2, np.asarray(m.size, float) / 2
        if nbr is None:
            raise ValueError(f"{self.spec.id}: calibrated (beta: null) but robot {m.sender} sent no K")
        return (own, nbr) if self.spec.index < m.index else (nbr, own)

    def _planar_fundamentals(self, pairs: list[tuple[np.ndarray, np.ndarray]], seeds: list[int],
                             pps: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, list[np.ndarray]]:
        """As :meth:`_fundamentals`, with the planar-motion model (``model: planar``; cameras at one
        height turning about the vertical, agents.vision.planar_motion: 4 unknowns, 3 points a
        sample, then the Sampson refit on the inliers), fitted in centred pixels x - c and turned
        back to pixels: F = C2^-T F_c C1^-1 with C = [[1, 0, cx], [0, 1, cy], [0, 0, 1]]."""
        p = self.params
        F = np.zeros((len(pairs), 3, 3))
        inl: list[np.ndarray] = []
        for b, ((x1, x2), (c1, c2)) in enumerate(zip(pairs, pps)):
            try:
                Fc, ok = planar_fundamental(x1 - c1, x2 - c2, np.random.default_rng(seeds[b]), p.ransac_threshold)
            except (ValueError, np.linalg.LinAlgError):
                inl.append(np.zeros(len(x1), bool))
                continue
            C1i, C2i = np.eye(3), np.eye(3)
            C1i[:2, 2], C2i[:2, 2] = -c1, -c2
            F[b] = C2i.T @ Fc @ C1i
            inl.append(np.asarray(ok, bool))
        return F, inl

    def _estimates(self, cam: CameraReading, msgs: list[tuple[EpipoleConsensusFeatures, tuple[np.ndarray, np.ndarray]]]):
        """Per (message, own features) pair: the pair's estimate (a dict of PairEstimate fields) or
        None when the views do not share enough, and the inlier count.

        Both robots of a pair solve the *same* problem: the robot with the lower index is image 1
        for the matching, the fit (RANSAC seeded by the pair and the step) and the 8-point refit;
        the other robot transposes F. So without noise the two get the same F and the same inliers.
        """
        p = self.params
        i = self.spec.index
        pairs: list[tuple[np.ndarray, np.ndarray]] = [None] * len(msgs)  # type: ignore[list-item]
        by_own: dict[int, list[int]] = {}
        for c, (_, own) in enumerate(msgs):
            by_own.setdefault(id(own), []).append(c)
        for idx in by_own.values():
            own = msgs[idx[0]][1]
            for c, pr in zip(idx, self._matches(own, [msgs[c][0] for c in idx])):
                pairs[c] = pr
        out: list[tuple[dict | None, int]] = [(None, len(pr[0])) for pr in pairs]
        use = [c for c, pr in enumerate(pairs) if len(pr[0]) >= p.min_inliers]
        if not use:
            return out
        seeds = [(msgs[c][0].k * 1_000_003 + min(i, msgs[c][0].index) * 1009 + max(i, msgs[c][0].index)) % (2**31) for c in use]
        if p.model == "planar":
            F, inl = self._planar_fundamentals([pairs[c] for c in use], seeds, [self._principal_points(cam, msgs[c][0]) for c in use])
        else:
            F, inl = self._fundamentals([pairs[c] for c in use], seeds)
        keep = []
        for b, c in enumerate(use):
            n_in = int(inl[b].sum())
            out[c] = (None, n_in)
            if F[b].any() and n_in >= p.min_inliers and n_in >= p.min_inlier_ratio * len(pairs[c][0]):
                keep.append(b)
        if not keep:
            return out
        x_own, x_nbr, F_own, K_own, K_nbr = [], [], [], [], []
        for b in keep:
            m = msgs[use[b]][0]
            x1, x2 = pairs[use[b]][0][inl[b]], pairs[use[b]][1][inl[b]]
            first = i < m.index
            x_own.append(x1 if first else x2)
            x_nbr.append(x2 if first else x1)
            F_own.append(F[b] if first else F[b].T)      # x_nbr^T F_own x_own = 0
            if p.beta is None:
                if m.K is None:
                    raise ValueError(f"{self.spec.id}: calibrated (beta: null) but robot {m.sender} sent no K")
                K_own.append(np.asarray(cam.K, float))
                K_nbr.append(np.asarray(m.K, float))
            else:
                K_own.append(assumed_intrinsics(p.beta, tuple(cam.size)))
                K_nbr.append(assumed_intrinsics(p.beta, tuple(m.size)))
        est = relative_headings(np.stack(F_own), x_own, x_nbr, np.stack(K_own), np.stack(K_nbr))
        for r, b in enumerate(keep):
            out[use[b]] = ({k: float(v[r]) for k, v in est.items()}, out[use[b]][1])
        return out

    def step(self, obs: Observation, inbox: list[Message]) -> Decision:
        p = self.params
        cam: CameraReading = obs[p.camera]
        feats = self._features(cam)
        labels = self._labelled(obs, feats) if p.correspondences == "labels" else None
        if labels is not None:
            feats = (feats[0], feats[1], labels)
        self.history[obs.k] = feats
        for k in [k for k in self.history if k <= obs.k - p.history]:
            del self.history[k]

        latest: dict[str, EpipoleConsensusFeatures] = {}
        for m in inbox:
            if isinstance(m, EpipoleConsensusFeatures) and (m.sender not in latest or m.k >= latest[m.sender].k):
                latest[m.sender] = m
        msgs = []
        for m in sorted(latest.values(), key=lambda m: m.index):
            own = self.history.get(m.k) if p.pairing == "synchronous" else feats
            if own is not None:
                msgs.append((m, own))
        rows = []
        for (m, _), (est, n_in) in zip(msgs, self._estimates(cam, msgs)):
            if est is None:
                continue
            w_ij = est["w_oriented"] if p.ambiguity == "oriented" else est["w_slides"]
            k_own = m.k if p.pairing == "synchronous" else obs.k
            rows.append((m.index, est["d"], w_ij, est["e_ij"], est["e_ji"], est["s"], n_in, m.k, k_own))
        w_i = p.K * sum(r[2] for r in rows)
        turn = float(np.clip(slides_to_framework_rate(w_i), -p.w_max, p.w_max))

        slots = np.full((len(PAIR_KEYS), p.info_slots), np.nan)
        for c, r in enumerate(rows[: p.info_slots]):
            slots[:, c] = r
        info = {"w_i": float(w_i), "links": len(rows), "neighbours": len(latest)}
        info.update({n: slots[c] for c, n in enumerate(PAIR_KEYS)})
        if labels is None:
            out = EpipoleConsensusFeatures(k=obs.k, index=self.spec.index, uv=feats[0], desc=feats[1], size=tuple(cam.size),
                                           K=np.asarray(cam.K, float) if p.beta is None else None)
        else:  # the labelled features only, and no descriptors: the labels are the correspondences
            tagged = labels >= 0
            out = EpipoleConsensusFeatures(k=obs.k, index=self.spec.index, uv=feats[0][tagged], desc=np.zeros((0, 0), np.float32),
                                           size=tuple(cam.size), K=np.asarray(cam.K, float) if p.beta is None else None,
                                           labels=labels[tagged])
        return Decision(action=np.array([p.v, turn]), outbox=[out], info=info)
