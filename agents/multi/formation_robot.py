"""Ground robot of the flying-camera formation: applies the (v, w) the camera sends it.

Source: 000_591438af36df7527.txt, "Multi robot control with flying camera (H)": the robots are
nonholonomic vehicles with, in the deck's frame (x lateral, y forward, phi from +y,
counter-clockwise),

    xdot = -v sin(phi),   ydot = v cos(phi),   phidot = w.

The flying camera is the central decision: it computes every robot's (v, w) from the image and
sends it by message (:class:`FlycamCommand`). This behaviour applies the last command it heard
this tick; when it hears nothing (out of range, lost message, camera lost it from view) it stops
and waits, and writes an event when it starts and stops waiting.

Frames: the deck's (x, y, phi) is the framework's unicycle (x, y, theta) with the same axes and
phi = theta - pi/2 (:func:`unicycle_to_slide`); v and w are the same numbers in both, so the
command is applied unchanged. Sign convention: w > 0 turns counter-clockwise seen from above.
"""

from __future__ import annotations


import msgspec
import numpy as np

from agents import events as ev
from agents.base import AgentSpec, Behaviour, Decision
from agents.geometry import Pos
from agents.observations import Observation
from agents.spec import Needs
from comms.messages import Message

def unicycle_to_slide(pose: np.ndarray) -> np.ndarray:
    """Framework unicycle (x, y, theta) -> the deck's (x, y, phi), phi = theta - pi/2 (wrapped).

    Then (-v sin phi, v cos phi) = (v cos theta, v sin theta): the deck's kinematics are the
    framework's, with the heading measured from +y instead of +x.
    """
    p = np.asarray(pose, dtype=float).reshape(-1, 3).copy()
    p[:, 2] = np.pi - np.mod(np.pi - (p[:, 2] - np.pi / 2), 2 * np.pi)
    return p


def robot_number(agent_id: str) -> int:
    """j of an agent id ``<group>_<j>``."""
    try:
        return int(agent_id.rsplit("_", 1)[1])
    except (IndexError, ValueError):
        raise ValueError(f"agent id {agent_id!r}: expected <group>_<number>") from None


class FlycamCommand(Message):
    """The flying camera's command to one robot: forward speed v (m/s), turn rate w (rad/s,
    counter-clockwise), and the step of the switched law it comes from (12 or 3)."""

    v: float
    w: float
    stage: int = 12


class FormationRobot(Behaviour):
    """Ground robot that applies the flying camera's (v, w) and stops when it hears nothing."""

    name = "formation_robot"
    messages = (FlycamCommand,)

    class Params(msgspec.Struct, forbid_unknown_fields=True):
        v_max: Pos = 0.5
        w_max: Pos = 2.0

    @classmethod
    def needs(cls, p: Params) -> Needs:
        return Needs(body=("unicycle",))

    def reset(self, spec: AgentSpec, rng: np.random.Generator) -> None:
        super().reset(spec, rng)
        self.waiting = False
        self.heard_once = False

    def step(self, obs: Observation, inbox: list[Message]) -> Decision:
        cmds = [m for m in inbox if isinstance(m, FlycamCommand) and m.to == self.spec.id]
        events: list[str] = []
        if cmds:
            c = cmds[-1]
            v = float(np.clip(c.v, -self.params.v_max, self.params.v_max))
            w = float(np.clip(c.w, -self.params.w_max, self.params.w_max))
            if self.waiting:
                events.append(ev.COMMAND_AGAIN.text(k=obs.k))
            self.waiting, self.heard_once = False, True
            stage = c.stage
        else:
            v = w = 0.0
            stage = 0
            if not self.waiting:
                events.append(ev.NO_COMMAND.text(k=obs.k))
            self.waiting = True
        return Decision(action=np.array([v, w]), info={"v": v, "w": w, "waiting": float(self.waiting), "cmd_stage": float(stage)},
                        events=events)
