"""The mission robot: distributed association, then epipole attitude consensus on its labels, then
the flying camera's formation commands, each phase switched by the robot's own conditions.

Layers (agents.compose), each using the previous one's output, never ground truth:

1. ``data_association`` (000_591438af36df7527.txt, "Distributed Data Association"): the robot's
   image features get global labels agreed with its neighbours, inconsistencies resolved;
2. ``epipole_consensus`` with ``correspondences: labels`` (000, "Multi robot control based on
   epipoles"): the correspondences between two neighbours' images are the features with equal
   global labels; the robot turns by the consensus law on the epipoles they give;
3. ``formation_robot`` (000, "Multi robot control with flying camera (H)"): the robot applies the
   (v, w) the flying camera sends it, and stops when it hears nothing.

Phases (the supervisor, :meth:`MissionRobot.next_phase`, after every step)::

    associate  association only; the robot stands still          -> align when its labels are done
    align      association keeps answering; consensus turns      -> form when settled: ``settle_steps``
               the robot                                            consecutive steps with at least
                                                                    ``min_links`` links and |w_i| below
                                                                    ``align_tol`` (rad/s); or as many
                                                                    steps without links once a
                                                                    neighbour has formed
    form       association keeps answering; the camera drives     (final)

Each robot broadcasts its phase every step (:class:`MissionStatus`). A robot that forms stops
sending consensus features (its consensus layer no longer steps), so the robots still aligning
do not follow a robot the camera is turning; a robot left without links by neighbours that formed
has no one left to agree with and forms too (the formation's last step aligns its heading, relative to the
formation, with the desired image's).

A robot whose labels are withdrawn before it forms (new information reached the association)
goes back to ``associate``; one that loses its links while aligning waits (no links: no turn, no
progress towards ``form``): it never moves on information it does not have.
"""

from __future__ import annotations

from typing import Annotated

import msgspec
import numpy as np

from agents.base import AgentSpec, Decision
from agents.compose import Composite, Phase
from agents.multi.association.behaviour import AssociationParams, DataAssociation
from agents.multi.epipole_consensus import EpipoleConsensus
from agents.multi.formation_robot import FormationRobot
from agents.observations import Observation
from comms.messages import Message


class MissionStatus(Message):
    """A mission robot's phase (index into ``MissionRobot.phases``), broadcast every step."""

    phase: int


def _consensus_on_labels() -> EpipoleConsensus.Params:
    return EpipoleConsensus.Params(correspondences="labels", features="image", model="planar")


class MissionRobot(Composite):
    """Ground robot of the mission: association, then consensus on its labels, then formation."""

    name = "mission_robot"
    layer_classes = (DataAssociation, EpipoleConsensus, FormationRobot)
    phases = {
        "associate": Phase(("data_association",), "data_association"),
        "align": Phase(("data_association", "epipole_consensus"), "epipole_consensus"),
        "form": Phase(("data_association", "formation_robot"), "formation_robot"),
    }

    class Params(msgspec.Struct, forbid_unknown_fields=True):
        data_association: AssociationParams = msgspec.field(default_factory=lambda: AssociationParams(features="opencv"))
        epipole_consensus: EpipoleConsensus.Params = msgspec.field(default_factory=_consensus_on_labels)
        formation_robot: FormationRobot.Params = msgspec.field(default_factory=FormationRobot.Params)
        align_tol: Annotated[float, msgspec.Meta(gt=0)] = 0.015
        settle_steps: Annotated[int, msgspec.Meta(ge=1)] = 8
        min_links: Annotated[int, msgspec.Meta(ge=1)] = 1

    messages = (MissionStatus,)

    def reset(self, spec: AgentSpec, rng: np.random.Generator) -> None:
        super().reset(spec, rng)
        self.settled = 0   # consecutive steps aligned (links, |w_i| < align_tol)
        self.orphaned = 0  # consecutive steps without links since a neighbour formed
        self.heard: dict[str, int] = {}  # neighbour -> its last phase

    def step(self, obs: Observation, inbox: list[Message]) -> Decision:
        for m in inbox:
            if isinstance(m, MissionStatus):
                self.heard[m.sender] = m.phase
        d = super().step(obs, [m for m in inbox if not isinstance(m, MissionStatus)])
        d.outbox.append(MissionStatus(phase=self.phase_names.index(self.phase)))
        return d

    def next_phase(self, phase: str, decisions: dict[str, Decision]) -> str:
        p = self.params
        if phase == "form":  # the camera drives now; the labels are no longer read
            return phase
        if not decisions["data_association"].products.get("done"):
            self.settled = 0
            return "associate"
        if phase == "associate":
            return "align"
        info = decisions["epipole_consensus"].info
        still = info["links"] >= p.min_links and abs(info["w_i"]) < p.align_tol
        self.settled = self.settled + 1 if still else 0
        formed = self.phase_names.index("form")
        left = info["links"] == 0 and any(ph == formed for ph in self.heard.values())
        self.orphaned = self.orphaned + 1 if left else 0
        return "form" if self.settled >= p.settle_steps or self.orphaned >= p.settle_steps else "align"
