"""Stereo leader of 003_15bc755234cb4f6e.txt: a unicycle carrying the coloured circular target
(the scenario's ``carried_target`` plane) along the trajectories of its tables.

The leader runs open loop on the observation's clock t: a list of segments, each ``until`` a time
(s) with a constant forward speed v (m/s) and turn rate w (rad/s, counter-clockwise > 0, the
framework's and the paper's eq. (1) convention alike); after the last segment it stops.
Tables 1 and 3 (the paper's units are mm/s and deg/s, converted here):

* circular: v = 200 mm/s = 0.2 m/s, w = 8 deg/s = 0.13963 rad/s (radius v / w = 1.432 m);
* sinusoidal: v = 0.2 m/s, w = +5 deg/s = +0.08727 rad/s for 0 < t < 200 s and -5 deg/s for
  200 s < t < 412 s.

It sends no messages: the follower sees it only through its cameras.
"""

from __future__ import annotations

import math

import msgspec
import numpy as np

from agents.base import Behaviour, Decision
from agents.geometry import Pos
from agents.observations import Observation
from agents.spec import Needs
from comms.messages import Message

__all__ = ["LeaderSegment", "StereoLeader", "leader_command"]


class LeaderSegment(msgspec.Struct, forbid_unknown_fields=True):
    """Drive at (v, w) until time ``until`` (s)."""

    until: Pos
    v: float
    w: float


def _circle() -> list[LeaderSegment]:
    return [LeaderSegment(until=1e9, v=0.2, w=math.radians(8.0))]


class StereoLeaderParams(msgspec.Struct, forbid_unknown_fields=True):
    segments: list[LeaderSegment] = msgspec.field(default_factory=_circle)

    def __post_init__(self) -> None:
        if not self.segments:
            raise ValueError("segments: expected at least one segment")
        ends = [s.until for s in self.segments]
        if any(b <= a for a, b in zip(ends, ends[1:])):
            raise ValueError(f"segments: the `until` times must increase, got {ends}")


def leader_command(t: float, segments: list[LeaderSegment]) -> tuple[float, float]:
    """(v, w) of the segment running at time t; (0, 0) after the last one."""
    for s in segments:
        if t < s.until:
            return s.v, s.w
    return 0.0, 0.0


class StereoLeader(Behaviour):
    """Leader: unicycle on a timed (v, w) schedule carrying the stereo target (003 tables)."""

    name = "stereo_leader"
    Params = StereoLeaderParams

    @classmethod
    def needs(cls, p: StereoLeaderParams) -> Needs:
        return Needs(body=("unicycle",))

    def step(self, obs: Observation, inbox: list[Message]) -> Decision:
        v, w = leader_command(obs.t, self.params.segments)
        return Decision(action=np.array([v, w]), info={"v": v, "w": w})
