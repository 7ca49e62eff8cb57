"""Small behaviours to test composition with (registered from outside `agents`)."""

from __future__ import annotations

import msgspec
import numpy as np

from agents.base import Behaviour, Decision
from agents.compose import Composite, Phase
from comms.messages import Message
from swarm.registry import register_behaviour


class CountMsg(Message):
    value: int


class PingMsg(Message):
    value: float


class OtherMsg(Message):
    value: int


@register_behaviour
class Counter(Behaviour):
    """Counts the messages it receives (in a composition: its CountMsg only); broadcasts a CountMsg, a PingMsg and an OtherMsg."""

    name = "t_counter"
    messages = (CountMsg,)

    def reset(self, spec, rng):
        super().reset(spec, rng)
        self.total = 0
        self.draw = float(rng.random())

    def step(self, obs, inbox):
        self.total += len(inbox)
        out = [CountMsg(value=obs.k), PingMsg(value=self.draw), OtherMsg(value=1)]
        return Decision(action=np.array([0.1, 0.0]), outbox=out, info={"total": self.total, "draw": self.draw},
                        products={"total": self.total})


@register_behaviour
class Reader(Behaviour):
    """Turns by the counter's total of this step (read from upstream) and counts its pings."""

    name = "t_reader"
    messages = (PingMsg,)

    class Params(msgspec.Struct, forbid_unknown_fields=True):
        gain: float = 0.01

    def reset(self, spec, rng):
        super().reset(spec, rng)
        self.steps = 0
        self.pings: list[float] = []

    def step(self, obs, inbox):
        self.steps += 1
        self.pings.extend(m.value for m in inbox)
        total = obs.upstream.get("t_counter", {}).get("total", -1)
        return Decision(action=np.array([0.0, self.params.gain * total]), info={"upstream_total": total, "steps": self.steps})


@register_behaviour
class Phased(Composite):
    """Counter alone until it has heard 3 messages, then counter and reader, the reader driving."""

    name = "t_phased"
    layer_classes = (Counter, Reader)
    phases = {"count": Phase(("t_counter",), "t_counter"), "read": Phase(None, "t_reader")}

    class Params(msgspec.Struct, forbid_unknown_fields=True):
        t_counter: Counter.Params = msgspec.field(default_factory=Counter.Params)
        t_reader: Reader.Params = msgspec.field(default_factory=Reader.Params)
        after: int = 3

    def next_phase(self, phase, decisions):
        if phase == "count" and decisions["t_counter"].info["total"] >= self.params.after:
            return "read"
        return phase
