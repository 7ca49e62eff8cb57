"""Behaviour ``data_association``: each robot runs the distributed association protocol on its
own camera features (node.py), talking only to its one-hop neighbours.

Params

=================  =====================================================================
sensor             name of the camera sensor whose features are associated (``camera``)
features           ``reading``: the reading's descriptors (one per projected landmark);
                   ``opencv``: SIFT/ORB on the rendered image (needs ``render: true``)
method             OpenCV detector for ``features: opencv`` (sift | orb)
max_features       cap on the robot's feature count (and the width of the logged labels)
max_dist, ratio    matcher gate and symmetric ratio test (matching.py)
resolution         trees | max_error_cut | none
exchange_steps     ticks of descriptor exchange before the association graph is frozen
v, w               constant body velocity while associating (0: stand still); moving robots
                   make the communication graph switch during the protocol
=================  =====================================================================

The robot holds still (or drives at (v, w)) and reads its features once, at its first step.
``info``: phase (0 exchange .. 3 done), round, peers, links, kept, inconsistent (own features in
inconsistent components), waiting (peers it waits for), done, and ``labels`` (max_features,)
global label of each own feature (-1 before done, NaN padding).

``Decision.products`` (for the later layers of a composition on the same robot, agents.compose):
``uv`` (n, 2) and ``desc`` (n, D) the robot's associated features, ``labels`` (n,) their global
labels (-1 before done) and ``done``.
"""

from __future__ import annotations

from typing import Annotated, Literal

import msgspec
import numpy as np

from agents.base import AgentSpec, Behaviour, Decision
from agents.multi.association import messages as assoc_messages
from agents.multi.association.node import DONE, AssociationNode, NodeConfig
from agents.observations import CameraReading, Observation
from agents.spec import CameraSpec, Needs, SensorNeed
from comms.messages import Message

#: every message type of the protocol (agents/multi/association/messages.py)
PROTOCOL_MESSAGES: tuple[type[Message], ...] = tuple(
    v for v in vars(assoc_messages).values()
    if isinstance(v, type) and issubclass(v, Message) and v.__module__ == assoc_messages.__name__)


class AssociationParams(msgspec.Struct, forbid_unknown_fields=True):
    sensor: str = "camera"
    features: Literal["reading", "opencv"] = "reading"
    method: Literal["sift", "orb"] = "sift"
    max_features: Annotated[int, msgspec.Meta(gt=0, le=4096)] = 256
    max_dist: Annotated[float, msgspec.Meta(gt=0)] = 0.6
    ratio: Annotated[float, msgspec.Meta(gt=0, le=1)] = 1.0
    resolution: Literal["trees", "max_error_cut", "none"] = "max_error_cut"
    exchange_steps: Annotated[int, msgspec.Meta(ge=1)] = 3
    v: float = 0.0
    w: float = 0.0


def opencv_features(image: np.ndarray, method: str, max_features: int) -> tuple[np.ndarray, np.ndarray]:
    """(uv (m, 2), descriptors (m, D) float32) of the strongest ``max_features`` keypoints."""
    from agents.vision.features import detect_and_describe

    f = detect_and_describe(image, method=method, max_features=max_features)
    order = np.argsort(-f.responses, kind="stable")[:max_features]
    return f.points[order], np.asarray(f.descriptors[order], dtype=np.float32)


def features_of(reading: CameraReading, p: AssociationParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(uv, descriptors, index into the reading's rows or -1) of the features to associate."""
    if p.features == "opencv":
        if reading.image is None:
            raise ValueError(f"params.features: 'opencv' needs the camera {p.sensor!r} to render images (render: true)")
        uv, d = opencv_features(reading.image, p.method, p.max_features)
        return uv, d, np.full(len(uv), -1, dtype=np.int64)
    n = min(len(reading.desc), p.max_features)
    return np.asarray(reading.uv[:n]), np.asarray(reading.desc[:n], np.float32), np.arange(n, dtype=np.int64)


class DataAssociation(Behaviour):
    """Distributed feature association with inconsistency detection and resolution, global labels."""

    name = "data_association"
    Params = AssociationParams
    messages = PROTOCOL_MESSAGES

    @classmethod
    def needs(cls, p: AssociationParams) -> Needs:
        return Needs(sensors={p.sensor: SensorNeed(CameraSpec, param="sensor", render=p.features == "opencv")},
                     body=("unicycle",))

    def reset(self, spec: AgentSpec, rng: np.random.Generator) -> None:
        super().reset(spec, rng)
        p = self.params
        self.node = AssociationNode(spec.index, NodeConfig(p.max_dist, p.ratio, p.resolution, p.exchange_steps))
        self.uv = np.zeros((0, 2))
        self.desc = np.zeros((0, 0), np.float32)

    def start(self, obs: Observation) -> None:
        uv, desc, _ = features_of(obs[self.params.sensor], self.params)
        self.uv, self.desc = uv, desc
        self.node.set_features(desc)

    def step(self, obs: Observation, inbox: list) -> Decision:
        if self.node.desc is None:
            self.start(obs)
        outbox = self.node.step(inbox)
        return Decision(action=np.array([self.params.v, self.params.w]), outbox=outbox, info=self.info(),
                        events=self.events(), products=self.products())

    def products(self) -> dict:
        """The robot's features and their global labels, for the layers after this one."""
        n = self.node
        done = n.phase == DONE and n.labels is not None
        labels = np.asarray(n.labels, np.int64) if done else np.full(len(self.uv), -1, np.int64)
        return {"uv": self.uv, "desc": self.desc, "labels": labels, "done": done}

    def events(self) -> list[str]:
        n = self.node
        if n.phase == DONE and n.done_tick == n.tick:
            return [f"association done at tick {n.tick}: {n.final_round} rounds, "
                    f"{int(n.detection.inconsistent.sum())} own features in inconsistent components"]
        return []

    def info(self) -> dict:
        n = self.node
        mf = self.params.max_features
        labels = np.full(mf, np.nan)
        m = len(n.keys)
        if n.labels is not None:
            labels[:m] = n.labels
        else:
            labels[:m] = -1
        links = sum(len(pl) for pl in n.links.values())
        kept = sum(int(k.sum()) for k in n.kept.values()) if n.phase == DONE else links
        out = {"phase": n.phase, "round": n.round, "peers": len(n.peers), "links": links, "kept": kept,
               "inconsistent": int(n.detection.inconsistent.sum()) if n.detection is not None else 0,
               "waiting": len(n.need()), "done": int(n.phase == DONE), "labels": labels}
        if self.params.features == "opencv":
            uv = np.full((mf, 2), np.nan)
            uv[:m] = self.uv[:m]
            out["uv"] = uv
        return out
