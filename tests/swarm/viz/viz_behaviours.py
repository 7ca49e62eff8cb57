"""A named composite to test the viewer's phases with (registered from outside `agents`):
heading consensus for ``after`` steps, then a halt."""

from __future__ import annotations

import msgspec
import numpy as np

from agents.base import Behaviour, Decision
from agents.compose import Composite, Phase
from agents.multi.heading_consensus import HeadingConsensus
from swarm.registry import register_behaviour


@register_behaviour
class Halt(Behaviour):
    """Stands still."""

    name = "t_viz_halt"

    def step(self, obs, inbox):
        return Decision(action=np.zeros(2), info={"still": 1.0})


@register_behaviour
class AlignThenHalt(Composite):
    """Heading consensus for ``after`` steps, then halt."""

    name = "t_viz_align_then_halt"
    layer_classes = (HeadingConsensus, Halt)
    phases = {"align": Phase(("heading_consensus",), "heading_consensus"), "halt": Phase(("t_viz_halt",), "t_viz_halt")}

    class Params(msgspec.Struct, forbid_unknown_fields=True):
        heading_consensus: HeadingConsensus.Params = msgspec.field(default_factory=HeadingConsensus.Params)
        t_viz_halt: Halt.Params = msgspec.field(default_factory=Halt.Params)
        after: int = 5

    def reset(self, spec, rng):
        super().reset(spec, rng)
        self.steps = 0

    def next_phase(self, phase, decisions):
        self.steps += 1
        return "halt" if self.steps >= self.params.after else phase
