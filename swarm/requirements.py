"""Each group's behaviours against what they declare they need (agents.spec.Needs).

``check_group`` builds the records a behaviour will be handed (its sensors' and body's, from the
validated scenario blocks) and what is known of its goal before any image is taken, then asks
every layer of the group's behaviour for its needs, given that layer's params. An unmet need is a
:class:`~swarm.errors.ConfigError` of one line naming the group, the behaviour and what is
missing, e.g.::

    agents[0] (group robot, servo_epipolar): needs camera sensor (params.camera = 'cam2'); the group's sensors: camera (pinhole)
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import msgspec

from agents.base import Behaviour
from agents.compose import Composite
from agents.spec import BodySpec, GoalSummary, SensorSpec, problems
from swarm.errors import ConfigError

if TYPE_CHECKING:
    from swarm.config import AgentGroup


def sensor_records(g: AgentGroup) -> dict[str, SensorSpec]:
    """The records of a validated group's sensors, by name (what AgentSpec.sensors holds)."""
    from swarm.sensing.sensors import make_sensor

    return {name: make_sensor(name, params).record() for name, params in g.sensors.items()}


def body_record(g: AgentGroup) -> BodySpec:
    """The record of a validated group's body (what AgentSpec.body holds)."""
    from swarm.world.bodies import make_body

    return make_body(g.body["kind"], {k: v for k, v in g.body.items() if k != "kind"}).record()


def goal_summary(g: AgentGroup) -> GoalSummary:
    goal = g.goal
    if goal is None:
        return GoalSummary(kind=None, views=0, reference=False)
    return GoalSummary(kind=goal.kind, views=len(goal.view_poses(0)), reference=goal.reference is not None)


def layers_with_params(g: AgentGroup) -> list[tuple[type[Behaviour], Any]]:
    """Every layer the group runs and its typed params (one pair for a plain behaviour)."""
    from swarm.registry import behaviour

    if isinstance(g.behaviour, list):
        return [(cls, msgspec.convert(g.params.get(cls.name, {}), cls.Params)) for cls in map(behaviour, g.behaviour)]
    cls = behaviour(g.behaviour)
    params = msgspec.convert(g.params, cls.Params)
    if issubclass(cls, Composite) and cls.layer_classes:
        typed = cls.layer_params(params)
        return [(c, typed[c.name]) for c in cls.layer_classes]
    return [(cls, params)]


def check_group(index: int, g: AgentGroup) -> None:
    """Raise a one-line ConfigError if a layer of the group lacks what it needs."""
    sensors, body, goal = sensor_records(g), body_record(g), goal_summary(g)
    layers = layers_with_params(g)
    for li, (cls, params) in enumerate(layers):
        found = problems(cls.needs(params), sensors, body, goal, tuple(c.name for c, _ in layers[:li]))
        if found:
            raise ConfigError(f"agents[{index}] (group {g.group}, {cls.name}): {'; '.join(found)}")
