"""How a ground-robot servo law is set up: its variant presets (``paper``: the seed's law as
printed, ``default``: the project's), what it declares it needs (agents.spec), and the parameters
every pinhole ground law shares (``PinholeLawParams``)."""

from __future__ import annotations

from typing import Annotated, Literal

import msgspec

from agents.geometry import Pos
from agents.spec import CameraSpec, GoalNeed, Needs, SensorNeed

Fraction = Annotated[float, msgspec.Meta(gt=0, le=1)]


class PinholeLawParams(msgspec.Struct, forbid_unknown_fields=True):
    """The fields of the pinhole ground laws (epipolar, epipoles + homography, homography) that say
    how they move, match and start: speed limits, the matcher (``ratio``; ``ransac_px`` the robust
    fit's threshold; ``features``: scene descriptors or SIFT on rendered images), the camera, the
    variant, and the target search before the law starts (agents.servo.switching.TargetSearch)
    with its restarts after lost matches. A law's Params subclasses this, adds its own gains and
    may redeclare a field to change its default."""

    v_max: Pos = 0.5
    w_max: Pos = 0.6
    ratio: Fraction = 0.8
    ransac_px: Pos = 1.5
    features: Literal["desc", "image"] = "desc"
    camera: str = "camera"
    variant: Literal["paper", "default"] = "default"   # presets: the law's VARIANTS; a field given here overrides
    search: bool | None = None      # rotate until the target is in view (TargetSearch)
    search_w: Pos = 0.5             # rad/s
    search_matches: Annotated[int, msgspec.Meta(ge=4)] = 12
    search_start: Fraction = 0.5    # first image: centroid within this of the half-width
    search_centre: Fraction = 0.05  # while rotating
    restarts: Annotated[int, msgspec.Meta(ge=0)] = 3   # lost matches: search again and restart (with search)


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
