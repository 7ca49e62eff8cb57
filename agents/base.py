"""The Behaviour interface: what runs on one robot.

A behaviour is a small object with explicit state. It never touches the world, the clock, the
network or the screen (DESIGN.md, "The behaviour interface")::

    reset(spec, rng) -> None                       # once, before the first step
    step(obs, inbox) -> Decision(action, outbox)   # once per control period

Required
    ``name``      class attribute: the name scenarios use (``behaviour: heading_consensus``).
    ``Params``    class attribute: a ``msgspec.Struct`` of the behaviour's parameters with types,
                  defaults and constraints; scenario files are validated against it, so a
                  misspelt gain is an error naming the key.
    ``reset``     build the state from the spec (its id, body, sensors, params, goal views) and the
                  agent's own seeded generator.
    ``step``      turn an :class:`~agents.observations.Observation` and the inbox (messages from
                  one-hop neighbours, ordered by sender and sequence number) into a
                  :class:`Decision`.

Declared (next to ``Params``; checked by ``swarm validate`` for every group, so ``reset`` never
fails on something the scenario file shows)
    ``needs``     classmethod ``needs(params) -> agents.spec.Needs``: the sensors (by name and
                  record type), body kinds and goal views the behaviour reads (default: none).
    ``messages``  class attribute: the Message types the behaviour reads from its inbox; in a
                  composed behaviour (agents.compose) each message goes to the layers that
                  declare its type.

Optional
    ``describe``  one-line description for ``swarm list`` (defaults to the first docstring line).
    ``perception_names`` and ``perceive``: for a behaviour whose sensors give images, the
                  numbers it perceives in them (e.g. found, d, phi of a detected target); the
                  PettingZoo env puts them in the agent's observation, since images do not fit a
                  flat vector.
    ``step_batch`` classmethod ``step_batch(agents, obs, inbox) -> agents.batch.BatchDecision``:
                  one step of all the agents of a group at once, for groups of thousands. ``agents``
                  the group's behaviours (reset one by one as usual: their state is the agents'
                  state; row j is ``agents[j]``), ``obs`` an ``agents.batch.StackedObservation``,
                  ``inbox`` a ``comms.columns.ColumnarInbox``; it returns stacked actions, the
                  outbox as message columns, info as columns. Row j must be, to the bit, what
                  ``agents[j].step`` gives on the same input (the per-agent step is the reference);
                  it changes no agent's state unless it returns (when it raises, the executor steps
                  those agents one by one instead). The inprocess executor runs it for every group
                  whose behaviour has one (a Ray actor or a process holding a group can do the
                  same); agents out of the run are rows whose results are dropped.

Rules: no globals, no wall clock, no I/O; all randomness from the ``rng`` given to ``reset``. A
behaviour learns its neighbours from what it receives. ``Decision.info`` carries the law's own
quantities (epipoles, homography entries, ...) for logs and plots: numbers or small arrays.
``Decision.products`` hands values to the later layers of a composed behaviour on the same robot
in the same step (``obs.upstream[layer name]``); they are neither logged nor sent.
``swarm.check.check_behaviour`` tests a behaviour against these rules.
"""

from __future__ import annotations

from typing import Any, Callable, ClassVar

import msgspec
import numpy as np

from agents.observations import CameraReading, Observation
from agents.spec import BodySpec, LayerRef, Needs, SensorSpec
from comms.messages import Message, Record


class NoParams(msgspec.Struct, forbid_unknown_fields=True):
    """For behaviours without parameters."""


class AgentSpec(Record):
    """What a behaviour is told about itself at reset (typed records of agents.spec).

    ``body`` the :class:`~agents.spec.BodySpec`; ``sensors`` sensor name -> its record
    (:class:`~agents.spec.CameraSpec`, ...); ``params`` the behaviour's validated ``Params`` as a
    dict (``reset`` turns it into ``self.params``); ``goal_views`` the readings its sensors give
    at each goal pose (the goal images), taken at reset; ``reference_view`` the readings at the
    scenario's ``goal.reference`` pose (None without one, e.g. the UAV's reference image at F*);
    ``dt`` the control period (s); ``layers`` the layers of a composed behaviour (agents.compose).
    """

    id: str
    index: int
    group: str
    behaviour: str
    dt: float
    body: BodySpec
    sensors: dict[str, SensorSpec]
    params: dict[str, Any]
    goal_views: list[dict[str, Any]] = []
    reference_view: dict[str, Any] | None = None
    oracle: bool = False
    layers: list[LayerRef] = []


class Decision(Record):
    """A behaviour's output for one control period."""

    action: np.ndarray
    outbox: list[Message] = []
    info: dict[str, Any] = {}
    events: list[str] = []
    products: dict[str, Any] = {}


class Behaviour:
    """Base class; see the module docstring for what must and may be implemented."""

    name: ClassVar[str] = ""
    Params: ClassVar[type[msgspec.Struct]] = NoParams
    messages: ClassVar[tuple[type[Message], ...]] = ()

    @classmethod
    def needs(cls, params: Any) -> Needs:
        """What this behaviour requires of its agent, given its validated ``params``."""
        return Needs()

    spec: AgentSpec
    params: Any
    rng: np.random.Generator

    def reset(self, spec: AgentSpec, rng: np.random.Generator) -> None:
        """Store spec, typed params and rng; subclasses call ``super().reset`` then build state."""
        self.spec = spec
        self.params = msgspec.convert(spec.params, self.Params)
        self.rng = rng

    def step(self, obs: Observation, inbox: list[Message]) -> Decision:
        raise NotImplementedError

    step_batch: ClassVar[Callable[..., Any] | None] = None  # optional; see the module docstring

    perception_names: ClassVar[tuple[str, ...]] = ()

    @classmethod
    def perceive(cls, params: Any, obs: Observation) -> list[float]:
        """Optional: the numbers named by ``perception_names`` that the behaviour's own pipeline
        perceives in ``obs`` (a pure function of the observation and the parameters)."""
        raise NotImplementedError(f"{cls.__name__} declares no perception")

    @classmethod
    def describe(cls) -> str:
        doc = (cls.__doc__ or "").strip().splitlines()
        return doc[0] if doc else cls.name


__all__ = ["AgentSpec", "Behaviour", "CameraReading", "Decision", "Needs", "NoParams", "Observation"]
