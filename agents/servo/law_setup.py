"""How a ground-robot servo law is set up: its variant presets (``paper``: the seed's law as
printed, ``default``: the project's) and what it declares it needs (agents.spec)."""

from __future__ import annotations

from agents.spec import CameraSpec, GoalNeed, Needs, SensorNeed


def apply_variant(params, variants: dict[str, dict[str, object]]) -> None:
    """Fill every field of ``params`` left None from its variant's preset (``variants[params.variant]``,
    a law's VARIANTS: ``paper`` the seed's law as printed, ``default`` the project's); a field given
    in the scenario overrides its variant's value (as agents/servo/uav_adaptive.py's ``resolve``)."""
    for k, v in variants[params.variant].items():
        if getattr(params, k) is None:
            setattr(params, k, v)


def ground_needs(sensor: str, types: type | tuple[type, ...] = CameraSpec, param: str = "camera",
                 render: bool = False, views: int = 1, hint: str = "goal: {pose: [x, y, theta]}") -> Needs:
    """What a ground-robot servo law needs: the sensor named by ``params.<param>`` (rendering
    when it works from images), a unicycle body (its action is (v, w)) and ``views`` goal views."""
    return Needs(sensors={sensor: SensorNeed(types, param=param, render=render)}, body=("unicycle",),
                 goal=GoalNeed(views=views, path=views > 1, hint=hint))
