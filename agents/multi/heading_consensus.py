"""Heading consensus from exchanged headings: the baseline for the epipole-based consensus.

Each robot measures its own heading (compass), broadcasts it to its one-hop neighbours, and turns
by the linear consensus protocol on the circle

    w_i = K * sum_{j in N_i} wrap(theta_j - theta_i)

while driving forward at speed v, so the range-limited graph switches as the robots move. N_i is
the set of robots whose message arrived this step (the behaviour learns its neighbours from what
it receives). With K * max degree * dt < 1 the discrete protocol is stable; on a connected graph
the headings reach a common value (the consensus protocol of the "Multi-robot systems" slides of
000_591438af36df7527.txt, written in the framework's frame: theta counter-clockwise from +x).

The sum runs over the inbox in its order (sender, seq), one addition after the other. The batched
step (``step_batch``, one call for the whole group) does the same maths on arrays: each term by the
same float operations (agents.geometry's ``wrap`` on arrays is bit-equal to the scalar one), the sums by
``np.bincount``, which also adds each receiver's terms one after the other in inbox order, from
0.0: so each robot's w is the per-agent step's, to the bit (tests/swarm/runtime/test_batched.py).
"""

from __future__ import annotations


import msgspec
import numpy as np

from agents.base import Behaviour, Decision
from agents.geometry import Pos, wrap
from agents.batch import BatchDecision, StackedObservation
from agents.observations import Observation
from agents.spec import CompassSpec, Needs, SensorNeed
from comms.columns import ColumnarInbox, MessageColumns
from comms.messages import Message


class HeadingMsg(Message):
    """A robot's own heading estimate (rad)."""

    heading: float


class HeadingConsensus(Behaviour):
    """Align headings with one-hop neighbours by exchanging compass headings (baseline)."""

    name = "heading_consensus"
    messages = (HeadingMsg,)

    class Params(msgspec.Struct, forbid_unknown_fields=True):
        K: Pos = 0.5
        v: float = 0.2
        w_max: Pos = 2.0

    @classmethod
    def needs(cls, p: Params) -> Needs:
        return Needs(sensors={"compass": SensorNeed(CompassSpec)}, body=("unicycle",))

    def step(self, obs: Observation, inbox: list[Message]) -> Decision:
        theta = obs["compass"].heading
        others = [m.heading for m in inbox if isinstance(m, HeadingMsg)]
        total = 0.0
        for h in others:  # in inbox order, one addition after the other (what step_batch does)
            total += wrap(h - theta)
        w = self.params.K * total
        w = min(max(float(w), -self.params.w_max), self.params.w_max)
        return Decision(
            action=np.array([self.params.v, w]),
            outbox=[HeadingMsg(heading=theta)],
            info={"w": w, "neighbours": len(others)},
        )

    @classmethod
    def step_batch(cls, agents: list["HeadingConsensus"], obs: StackedObservation, inbox: ColumnarInbox) -> BatchDecision:
        """Every agent's :meth:`step` at once (the group shares its params)."""
        p = agents[0].params
        n = len(agents)
        theta = obs["compass"].heading
        msgs = inbox.of(HeadingMsg)
        r = msgs.receiver
        total = np.bincount(r, weights=wrap(msgs["heading"] - theta[r]), minlength=n)
        w = np.minimum(np.maximum(p.K * total, -p.w_max), p.w_max)
        action = np.empty((n, 2))
        action[:, 0] = p.v
        action[:, 1] = w
        return BatchDecision(
            action=action,
            outbox=[MessageColumns(HeadingMsg, senders=np.arange(n), fields={"heading": theta})],
            info={"w": w, "neighbours": np.bincount(r, minlength=n)},
        )
