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
hello_every        ticks between the beacons of a robot with nothing to tell (so that robots
                   meeting later find each other)
neighbour_timeout  ticks without hearing a neighbour before the robot stops waiting for it
                   (liveness only: never decides a label)
v, w               constant body velocity while associating (0: stand still); moving robots
                   make the communication graph switch during the protocol
=================  =====================================================================

The robot holds still (or drives at (v, w)) and reads its features once, at its first step; the
protocol (node.py) runs as long as the robot does: a neighbour met later is associated then.
``info``: phase (0 discover .. 3 done), round (propagation rounds), peers (association
neighbours), links (own local links), kept (own links kept by the final resolution),
inconsistent (own features in inconsistent components), waiting (robots it waits for), done,
final (own features with a final label) and ``labels`` (max_features,) global label of each own
feature (-1 while not final, NaN padding).

``Decision.products`` (what the later layers of a composition on the same robot read in the same
step, agents.compose): ``uv`` (n, 2) and ``desc`` (n, D) the robot's associated features,
``labels`` (n,) their global labels (-1 while not final), ``final`` (n,) and ``done``
(node.OwnLabels). A final label is the same on every robot that holds the feature, at every step.
"""

from __future__ import annotations

from typing import Annotated, Literal

import msgspec
import numpy as np

from agents import events as ev
from agents.base import AgentSpec, Behaviour, Decision
from agents.geometry import Pos
from agents.multi.association import messages as assoc_messages
from agents.multi.association.node import AssociationNode, NodeConfig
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
    max_dist: Pos = 0.6
    ratio: Annotated[float, msgspec.Meta(gt=0, le=1)] = 1.0
    resolution: Literal["trees", "max_error_cut", "none"] = "max_error_cut"
    hello_every: Annotated[int, msgspec.Meta(ge=1)] = 4
    neighbour_timeout: Annotated[int, msgspec.Meta(ge=1)] = 12
    v: float = 0.0
    w: float = 0.0


def node_config(p: AssociationParams) -> NodeConfig:
    return NodeConfig(p.max_dist, p.ratio, p.resolution, p.hello_every, p.neighbour_timeout)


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
        self.node = AssociationNode(spec.index, node_config(p))
        self.uv = np.zeros((0, 2))
        self.desc = np.zeros((0, 0), np.float32)
        self.was_done = False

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
        own = self.node.own_labels()
        return {"uv": self.uv, "desc": self.desc, "labels": np.asarray(own.labels, np.int64), "final": own.final,
                "done": own.done}

    def events(self) -> list[str]:
        n = self.node
        out = []
        if n.done and not self.was_done:
            out.append(ev.ASSOCIATION_DONE.text(tick=n.tick, rounds=n.progress.rounds, peers=len(n.peers),
                                                inconsistent=n.n_inconsistent))
        elif self.was_done and not n.done:
            out.append(ev.ASSOCIATION_WITHDRAWN.text(tick=n.tick, waiting=n.waiting()))
        self.was_done = n.done
        return out

    def info(self) -> dict:
        return association_info(self.node, self.params.max_features, self.uv if self.params.features == "opencv" else None)


def association_info(n: AssociationNode, max_features: int, uv: np.ndarray | None = None) -> dict:
    """The ``info`` of an association node (module docstring), padded to ``max_features``."""
    own = n.own_labels()
    m = len(n.keys)
    labels = np.full(max_features, np.nan)
    labels[:m] = own.labels
    links = n.link_list()
    out = {"phase": n.phase, "round": n.progress.rounds, "peers": len(n.peers), "links": len(links),
           "kept": sum(1 for *_, k in links if k), "inconsistent": n.n_inconsistent,
           "waiting": len(n.waiting()), "done": int(n.done), "final": int(own.final.sum()), "labels": labels}
    if uv is not None:
        pad = np.full((max_features, 2), np.nan)
        pad[:m] = uv[:m]
        out["uv"] = pad
    return out
