"""Composed behaviours: several layers on one robot, stepped in order every control period.

A scenario composes with a list (``behaviour: [data_association, epipole_consensus]``,
``params: {data_association: {...}, epipole_consensus: {...}}``) or names a composite, a
:class:`Composite` subclass that lists its layers and phases. Semantics, per step:

Observation
    Every layer sees the robot's observation. ``obs.upstream`` holds, by layer name, the
    ``Decision.products`` of the layers stepped before it in this step, so a later layer reads an
    earlier layer's outputs of the same step (e.g. the association's global labels).
Inbox
    Each message goes to every layer whose ``messages`` declares its type (isinstance); a message
    no layer declares is dropped and counted in ``info["unrouted"]``. Order is kept.
Outbox, events
    The layers' outboxes and events, concatenated in layer order.
Action
    One layer owns the action: the current phase's ``owner`` (the last layer of a list). A
    composite may override :meth:`Composite.arbitrate` to combine the layers' actions instead.
Phases
    A phase names the layers that step in it (their state does not advance in other phases: a
    servo law that is to start from where the robot is when its phase begins) and the owner of
    the action. After each step the supervisor, :meth:`Composite.next_phase`, picks the phase of
    the next step from this step's decisions: the robot's own conditions, never a global clock.
    A switch is an event (``phase <a> -> <b>``). A list has one phase: every layer, the last owns.
Info
    Each layer's info keys prefixed by ``<layer>.``; ``phase`` (index into ``phases``) and
    ``unrouted`` are the composite's own.
Randomness
    Layer i gets the i-th child of the agent's generator (``rng.spawn``), the same on every
    executor, so a composite is as deterministic as its layers.

A named composite in a few lines::

    class AlignThenServo(Composite):
        name = "align_then_servo"
        layer_classes = (EpipoleConsensus, HomographyServo)
        phases = {"align": Phase(("epipole_consensus",), "epipole_consensus"),
                  "servo": Phase(("servo_homography",), "servo_homography")}

        class Params(msgspec.Struct, forbid_unknown_fields=True):
            epipole_consensus: EpipoleConsensus.Params = msgspec.field(default_factory=EpipoleConsensus.Params)
            servo_homography: HomographyServo.Params = msgspec.field(default_factory=HomographyServo.Params)

        def next_phase(self, phase, decisions):
            if phase == "align" and abs(decisions["epipole_consensus"].info["w_i"]) < 1e-3:
                return "servo"
            return phase
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any, ClassVar

import msgspec
import numpy as np

from agents import events as ev
from agents.base import AgentSpec, Behaviour, Decision
from agents.observations import Observation
from comms.messages import Message


@dataclass(frozen=True)
class Phase:
    """Layers stepped in this phase (None: all) and the layer whose action drives the robot."""

    layers: tuple[str, ...] | None
    owner: str


def load_layer_class(module: str, qualname: str) -> type[Behaviour]:
    """A layer's class from where it lives (a spec's LayerRef)."""
    obj: Any = importlib.import_module(module)
    for part in qualname.split("."):
        obj = getattr(obj, part)
    return obj


class Composite(Behaviour):
    """Base of composed behaviours; see the module docstring.

    Required of a named composite: ``name``, ``layer_classes``, ``Params`` with one field per
    layer (named like the layer, typed by its ``Params``) and ``phases``. Optional:
    ``first_phase`` (default: the first of ``phases``), ``next_phase`` (the supervisor: default,
    stay), ``arbitrate`` (default: the owner's action). Its requirements are its layers' needs,
    each checked with that layer's params (``swarm validate``).
    """

    layer_classes: ClassVar[tuple[type[Behaviour], ...]] = ()
    phases: ClassVar[dict[str, Phase]] = {}
    first_phase: ClassVar[str | None] = None

    # -- structure ----------------------------------------------------------------------------
    @classmethod
    def layer_params(cls, params: Any) -> dict[str, Any]:
        """Each layer's typed params, by layer name, from the composite's own params."""
        return {c.name: getattr(params, c.name) for c in cls.layer_classes}

    def _layers(self, spec: AgentSpec) -> list[tuple[type[Behaviour], dict[str, Any]]]:
        typed = self.layer_params(self.params)
        return [(c, msgspec.to_builtins(typed[c.name])) for c in self.layer_classes]

    # -- running ------------------------------------------------------------------------------
    def reset(self, spec: AgentSpec, rng: np.random.Generator) -> None:
        super().reset(spec, rng)
        layers = self._layers(spec)
        self.names = [c.name for c, _ in layers]
        if len(set(self.names)) != len(self.names):
            raise ValueError(f"{spec.id}: a composite's layers must have distinct names, got {self.names}")
        children = rng.spawn(len(layers))
        self.layers: list[Behaviour] = []
        for (cls, params), child in zip(layers, children):
            b = cls()
            b.reset(msgspec.structs.replace(spec, behaviour=cls.name, params=params, layers=[]), child)
            self.layers.append(b)
        phases = self.phase_table()
        self.phase_names = list(phases)
        self.phase = self.first_phase or self.phase_names[0]

    def phase_table(self) -> dict[str, Phase]:
        return self.phases

    def route(self, layer: Behaviour, inbox: list[Message]) -> list[Message]:
        """The messages of ``inbox`` this layer declares (``layer.messages``), in order."""
        types = layer.messages
        return [m for m in inbox if isinstance(m, types)] if types else []

    def arbitrate(self, decisions: dict[str, Decision], phase: Phase) -> np.ndarray:
        """The robot's action from the layers' decisions (default: the phase owner's)."""
        return decisions[phase.owner].action

    def next_phase(self, phase: str, decisions: dict[str, Decision]) -> str:
        """The supervisor: the phase of the next step, from this step's decisions."""
        return phase

    def step(self, obs: Observation, inbox: list[Message]) -> Decision:
        table = self.phase_table()
        phase = table[self.phase]
        claimed: set[int] = set()
        upstream: dict[str, Any] = {}
        decisions: dict[str, Decision] = {}
        outbox: list[Message] = []
        events: list[str] = []
        info: dict[str, Any] = {}
        for name, layer in zip(self.names, self.layers):
            mine = self.route(layer, inbox)
            claimed.update(id(m) for m in mine)
            if phase.layers is not None and name not in phase.layers:
                continue
            view = msgspec.structs.replace(obs, upstream=dict(upstream)) if upstream else obs
            d = layer.step(view, mine)
            if not isinstance(d, Decision):
                raise TypeError(f"layer {name} returned {type(d).__name__}, expected a Decision")
            decisions[name] = d
            upstream[name] = d.products
            outbox.extend(d.outbox)
            events.extend(d.events)
            info.update({f"{name}.{k}": v for k, v in d.info.items()})
        action = self.arbitrate(decisions, phase)
        info["phase"] = self.phase_names.index(self.phase)
        info["unrouted"] = sum(1 for m in inbox if id(m) not in claimed)
        nxt = self.next_phase(self.phase, decisions)
        if nxt != self.phase:
            if nxt not in table:
                raise ValueError(f"next_phase returned {nxt!r}, not one of {self.phase_names}")
            events.append(ev.PHASE.text(old=self.phase, new=nxt, k=obs.k))
            self.phase = nxt
        return Decision(action=action, outbox=outbox, info=info, events=events, products=upstream)


class Stack(Composite):
    """A list of behaviours on one robot (``behaviour: [a, b, ...]``): every layer steps every
    tick, the last owns the action. Its layers come from the spec (``spec.layers``) and its
    params are ``{layer name: that layer's params}``."""

    def reset(self, spec: AgentSpec, rng: np.random.Generator) -> None:
        self.spec_layers = [(load_layer_class(r.module, r.qualname), r.name) for r in spec.layers]
        if not self.spec_layers:
            raise ValueError(f"{spec.id}: a stack needs layers (behaviour: [a, b, ...])")
        super().reset(spec, rng)

    def _layers(self, spec: AgentSpec) -> list[tuple[type[Behaviour], dict[str, Any]]]:
        return [(cls, dict(spec.params.get(name, {}))) for cls, name in self.spec_layers]

    def phase_table(self) -> dict[str, Phase]:
        return {"all": Phase(None, self.names[-1])}

    class Params(msgspec.Struct):
        """Empty: a stack's params are its layers', validated layer by layer (swarm.config)."""


__all__ = ["Composite", "Phase", "Stack", "load_layer_class"]
