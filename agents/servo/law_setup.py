"""How a ground-robot servo law is set up: its variant presets (``paper``: the seed's law as
printed, ``default``: the project's), what it declares it needs (agents.spec), and what every
pinhole ground law shares: its parameters (``PinholeLawParams``) and its start
(``PinholeGroundLaw``).

Start (default variant; the grid of starts: benchmarks/bench_servo_grid.py). The pinhole laws need
the target in the image: ``search`` turns the robot in place until at least ``search_matches``
features match the goal image (towards their centroid once seen; a full turn without them:
"cannot start"); a first image whose matches' centroid is within ``search_start`` of the
half-width starts at once, so a start that shows its target is unchanged. The law's clock starts
there (``t0``). Lost matches later (too few for F or H): the robot turns back towards the side
where the target was last seen (``last_u``) and restarts the law from the image that shows it
centred (a new first image; at most ``restarts`` times), instead of stopping for good."""

from __future__ import annotations

from typing import Annotated, Literal

import msgspec
import numpy as np

from agents.base import AgentSpec, Behaviour
from agents.geometry import Pos
from agents.servo.matching import ImageMatcher
from agents.servo.switching import ModeLog, TargetSearch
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


class PinholeGroundLaw(Behaviour):
    """The part of a pinhole ground law that is not its law: it needs its camera (rendering with
    ``features: image``), a unicycle and one goal view; at reset it holds the goal view
    (``goal``), the SIFT matcher on the goal image (``matcher``, ``features: image``), the target
    search (``search``, None without it), the law's start time ``t0``, the restart count
    ``restarted``, the side where the target was last seen ``last_u`` (centred px) and the mode
    log ``modes``. A law subclasses it, sets its ``Params`` (a PinholeLawParams) and calls
    ``super().reset`` before building its own state."""

    Params = PinholeLawParams

    @classmethod
    def needs(cls, p: PinholeLawParams) -> Needs:
        return ground_needs(p.camera, render=p.features == "image")

    def reset(self, spec: AgentSpec, rng: np.random.Generator) -> None:
        super().reset(spec, rng)
        p = self.params
        self.goal = spec.goal_views[0][p.camera]
        self.matcher = ImageMatcher(self.goal.image) if p.features == "image" else None
        self.search = TargetSearch(p.search_w, p.search_matches, p.search_centre, p.search_start) if p.search else None
        self.t0 = 0.0
        self.restarted = 0
        self.last_u = 0.0
        self.modes = ModeLog()
