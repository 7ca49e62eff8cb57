"""A flying camera's own scripted motion: a body-frame velocity that varies in time.

The flying-camera formation law (agents/multi/flying_camera.py) never moves the camera: it only
commands the robots. To see it work from a moving camera, compose it with this layer, which owns
the action (the last layer of a list)::

    behaviour: [flying_camera_formation, scripted_flight]
    params: {scripted_flight: {velocity: [0.2, 0.1, 0.0], period: 12, yaw_rate: 0.35}}

Action (flying_camera body, velocities in the yawed body frame: x forward, y left, z up)::

    (vx, vy, vz) = velocity * sin(2 pi t / period)   (constant ``velocity`` if period = 0)
    wz           = yaw_rate                          (counter-clockwise seen from above)
"""

from __future__ import annotations


import msgspec
import numpy as np

from agents.base import Behaviour, Decision
from agents.geometry import NonNeg
from agents.observations import Observation
from agents.spec import Needs
from comms.messages import Message


class ScriptedFlight(Behaviour):
    """A flying camera moving on a script: sinusoidal body velocity and constant yaw rate."""

    name = "scripted_flight"

    class Params(msgspec.Struct, forbid_unknown_fields=True):
        velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
        yaw_rate: float = 0.0
        period: NonNeg = 0.0

    @classmethod
    def needs(cls, p: Params) -> Needs:
        return Needs(body=("flying_camera",))

    def step(self, obs: Observation, inbox: list[Message]) -> Decision:
        p = self.params
        f = np.sin(2 * np.pi * obs.t / p.period) if p.period > 0 else 1.0
        return Decision(action=np.array([*(np.asarray(p.velocity) * f), p.yaw_rate]))
