"""Behaviour ``map_merging``: distributed localization in a common frame and merging of the
robots' local landmark maps under the global labels of the data association.

Source: 000_591438af36df7527.txt, "Distributed Data Association" (map merging: "compute the
robot positions in a common reference frame; each robot measures the relative position of its
neighbors; local maps aligned before merging; it only needs to be computed once"; figures
"merged map after 5 iterations / after 20 iterations").

Frames: the framework's (world x east, y north; theta counter-clockwise from +x); body frame x
forward, y left. The common frame is the body frame of robot ``anchor`` (its pose there is
(0, 0, 0)). The method is written in the framework's planar frame (no conversion is needed: the
slides give no frame of their own); :func:`to_common` is the one conversion, body -> common.

1. Local map. Stereo rig (003 eqs. 25-26 via agents.vision.triangulation): left/right features
   matched by descriptor (mutual nearest neighbour, same row within ``epipolar_px``), triangulated
   in the rig's mid frame, moved to the body frame by the mount. Descriptors are the left ones.
2. Data association of the local maps' descriptors: the ``data_association`` protocol
   (agents/multi/association: correct under latency, loss and switching links), which gives
   every landmark a global label once it is final.
3. Relative orientation from the two mutual position measurements (derivation): with
   z_ij = R(theta_i)^T (p_j - p_i) and z_ji = R(theta_j)^T (p_i - p_j),
   R(theta_j) z_ji = -R(theta_i) z_ij, so theta_j + atan2(z_ji) = theta_i + atan2(z_ij) + pi:
       theta_ij = theta_j - theta_i = atan2(z_ij) - atan2(z_ji) + pi   (wrapped).
   Each robot sends its measurements; the receiver reads the z_ji about itself.
4. Jacobi iterations on the anchored graph Laplacian (one per tick, one message exchange):
       theta_i <- theta_i + mean_j wrap(theta_j - theta_ij - theta_i)
       p_i     <- mean_j (p_j - e_ij),   e_ij = (R(theta_i) z_ij - R(theta_j) z_ji) / 2
   over the neighbours j already informed (reached from the anchor); the anchor keeps (0, 0, 0).
   On a connected graph the grounded Laplacian's Jacobi iteration converges to the weighted
   least-squares solution; measurements are averaged over the ticks (the robots stand still).
5. Merging: each robot moves its local map into the common frame with its current estimate and
   floods (label, point) lists of its landmarks whose label is final (a label withdrawn by news
   leaves the list until it is final again); the merged map is the mean per label of the latest
   lists of all robots (a lost list is replaced by the next one). Localization and merging start
   when the robot's association is first done: iteration k of the merged map is the k-th
   localization step after association.
"""

from __future__ import annotations

from typing import Annotated

import msgspec
import numpy as np

from agents.base import AgentSpec, Behaviour, Decision
from agents.geometry import Pos, rot2, wrap
from agents.multi.association.behaviour import PROTOCOL_MESSAGES, AssociationParams, node_config
from agents.multi.association.matching import match_pair
from agents.multi.association.node import AssociationNode
from agents.observations import Observation
from agents.spec import Needs, RelativeRobotsSpec, SensorNeed, StereoSpec
from comms.messages import Message


def to_common(pose: np.ndarray, xyz_body: np.ndarray) -> np.ndarray:
    """Body-frame points (n, 3) -> common frame, for the planar pose (x, y, theta) of the body."""
    out = np.array(xyz_body, dtype=float, copy=True).reshape(-1, 3)
    out[:, :2] = xyz_body[:, :2] @ rot2(pose[2]).T + pose[:2]
    return out


def relative_heading(z_ij: np.ndarray, z_ji: np.ndarray) -> float:
    """theta_j - theta_i from the two mutual body-frame measurements (module docstring, 3)."""
    return float(wrap(np.arctan2(z_ij[1], z_ij[0]) - np.arctan2(z_ji[1], z_ji[0]) + np.pi))


def stereo_local_map(reading, T_body_mid: np.ndarray, gate: float, epipolar_px: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(points (n, 3) in the body frame, descriptors (n, D), left indices (n,)) from a stereo reading."""
    from agents.vision.triangulation import triangulate_rectified

    L, R = reading.left, reading.right
    il, ir, _ = match_pair(L.desc, R.desc, gate)
    ok = (np.abs(L.uv[il, 1] - R.uv[ir, 1]) < epipolar_px) & (L.uv[il, 0] - R.uv[ir, 0] > 0.5)
    il, ir = il[ok], ir[ok]
    if len(il) == 0:
        return np.zeros((0, 3)), np.zeros((0, L.desc.shape[1] if L.desc.ndim == 2 else 32), np.float32), il
    P = triangulate_rectified(L.uv[il], R.uv[ir], L.K, R.K, reading.baseline, frame="mid")
    Pb = P @ T_body_mid[:3, :3].T + T_body_mid[:3, 3]
    return Pb, np.asarray(L.desc[il], np.float32), il


class MapMergePose(Message):
    """Localization: the sender's pose estimate in the common frame (valid when ``informed``)
    and its relative measurements of the robots it sees (ids, body-frame xy)."""

    informed: bool
    pose: np.ndarray
    seen: list[str]
    xy: np.ndarray


class MapMergeLayer(Message):
    """Merging: the latest local maps in the common frame the sender knows, one per robot:
    ``owners[r]`` made it at its iteration ``iters[r]``; points ``xyz[ptr[r]:ptr[r+1]]`` with
    global labels ``labels[...]``."""

    owners: list[str]
    iters: list[int]
    ptr: np.ndarray
    labels: np.ndarray
    xyz: np.ndarray


class MapMerging(Behaviour):
    """Distributed localization in a common frame and merging of local landmark maps under global labels."""

    name = "map_merging"
    messages = (*PROTOCOL_MESSAGES, MapMergePose, MapMergeLayer)

    class Params(msgspec.Struct, forbid_unknown_fields=True):
        stereo: str = "stereo"
        ranges: str = "ranges"
        anchor: Annotated[int, msgspec.Meta(ge=0)] = 0
        max_landmarks: Annotated[int, msgspec.Meta(gt=0, le=4096)] = 160
        stereo_gate: Pos = 0.6
        epipolar_px: Pos = 2.0
        association: AssociationParams = msgspec.field(default_factory=AssociationParams)

    @classmethod
    def needs(cls, p: Params) -> Needs:
        return Needs(sensors={p.stereo: SensorNeed(StereoSpec, param="stereo"),
                              p.ranges: SensorNeed(RelativeRobotsSpec, param="ranges")}, body=("unicycle",))

    def reset(self, spec: AgentSpec, rng: np.random.Generator) -> None:
        super().reset(spec, rng)
        p = self.params
        self.T_body_mid = np.asarray(spec.sensors[p.stereo].T_body_rig, float)
        a = p.association
        self.node = AssociationNode(spec.index, node_config(a))
        self.started = False
        self.is_anchor = spec.index == p.anchor
        self.pose = np.zeros(3)
        self.informed = self.is_anchor
        self.z_sum: dict[str, np.ndarray] = {}
        self.z_n: dict[str, int] = {}
        self.others: dict[str, MapMergePose] = {}
        self.layers: dict[str, tuple[int, np.ndarray, np.ndarray]] = {}
        self.iter = 0

    def _measure(self, obs: Observation) -> None:
        rr = obs[self.params.ranges]
        for j, xy in zip(rr.ids, np.asarray(rr.xy)):
            self.z_sum[j] = self.z_sum.get(j, np.zeros(2)) + xy
            self.z_n[j] = self.z_n.get(j, 0) + 1

    def z(self, j: str) -> np.ndarray:
        return self.z_sum[j] / self.z_n[j]

    def _localize(self) -> None:
        if self.is_anchor:
            return
        me = self.spec.id
        nb = []
        for j, m in self.others.items():
            if not m.informed or j not in self.z_sum or me not in m.seen:
                continue
            z_ji = np.asarray(m.xy)[m.seen.index(me)]
            nb.append((m.pose, self.z(j), z_ji))
        if not nb:
            return
        if not self.informed:      # first estimate: from the informed neighbours directly
            self.pose[2] = float(np.angle(np.mean([np.exp(1j * (pj[2] - relative_heading(zij, zji))) for pj, zij, zji in nb])))
            self.informed = True
        th = self.pose[2] + float(np.mean([wrap(pj[2] - relative_heading(zij, zji) - self.pose[2]) for pj, zij, zji in nb]))
        pos = np.mean([pj[:2] - 0.5 * (rot2(th) @ zij - rot2(pj[2]) @ zji) for pj, zij, zji in nb], axis=0)
        self.pose = np.array([pos[0], pos[1], float(wrap(th))])

    def step(self, obs: Observation, inbox: list) -> Decision:
        p = self.params
        if self.node.desc is None:
            self.map_body, desc, self.map_idx = stereo_local_map(obs[p.stereo], self.T_body_mid, p.stereo_gate, p.epipolar_px)
            self.map_body, desc, self.map_idx = self.map_body[: p.max_landmarks], desc[: p.max_landmarks], self.map_idx[: p.max_landmarks]
            self.node.set_features(desc)
        self._measure(obs)
        for m in inbox:
            if isinstance(m, MapMergePose):
                self.others[m.sender] = m
            elif isinstance(m, MapMergeLayer):
                for r, owner in enumerate(m.owners):
                    if owner not in self.layers or self.layers[owner][0] < m.iters[r]:
                        a, b = m.ptr[r], m.ptr[r + 1]
                        self.layers[owner] = (m.iters[r], m.labels[a:b].copy(), m.xyz[a:b].copy())
        outbox = self.node.step(inbox)
        rr = obs[p.ranges]
        self.started = self.started or self.node.done
        if self.started:
            self._localize()
            self.iter += 1
            if self.informed:
                own = self.node.own_labels()
                self.layers[self.spec.id] = (self.iter, own.labels[own.final], to_common(self.pose, self.map_body[own.final]))
            outbox.append(MapMergePose(informed=self.informed, pose=self.pose.copy(), seen=list(rr.ids),
                                     xy=np.array([self.z(j) for j in rr.ids]).reshape(-1, 2)))
            if self.layers:
                owners = sorted(self.layers)
                ptr = np.concatenate([[0], np.cumsum([len(self.layers[o][1]) for o in owners])]).astype(np.int64)
                outbox.append(MapMergeLayer(owners=owners, iters=[self.layers[o][0] for o in owners], ptr=ptr,
                                          labels=np.concatenate([self.layers[o][1] for o in owners]).astype(np.int64),
                                          xyz=np.concatenate([self.layers[o][2] for o in owners]).reshape(-1, 3)))
        return Decision(action=np.zeros(2), outbox=outbox, info=self.info())

    def merged(self) -> tuple[np.ndarray, np.ndarray]:
        """(labels (L,), points (L, 3)) of the merged map this robot holds: mean per label."""
        if not self.layers:
            return np.zeros(0, np.int64), np.zeros((0, 3))
        lab = np.concatenate([v[1] for v in self.layers.values()])
        xyz = np.concatenate([v[2] for v in self.layers.values()])
        u, inv = np.unique(lab, return_inverse=True)
        pts = np.zeros((len(u), 3))
        np.add.at(pts, inv, xyz)
        return u, pts / np.bincount(inv)[:, None]

    def info(self) -> dict:
        L = self.params.max_landmarks
        lab, pts = self.merged()
        ml, mp = np.full(L, np.nan), np.full((L, 3), np.nan)
        k = min(L, len(lab))
        ml[:k], mp[:k] = lab[:k], pts[:k]
        own = np.full(L, np.nan)
        idx = np.full(L, np.nan)
        m = len(self.node.keys)
        own[:m] = self.node.own_labels().labels
        idx[:m] = self.map_idx[:m]
        return {"mm_iter": self.iter, "mm_informed": int(self.informed), "mm_pose": self.pose.copy(),
                "mm_map_label": ml, "mm_map": mp, "labels": own, "mm_left_idx": idx,
                "done": int(self.node.done), "peers": len(self.node.peers), "round": self.node.progress.rounds}
