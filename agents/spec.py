"""The typed spec a behaviour is handed at reset, and the requirements it declares.

A behaviour never reads the scenario's YAML. The framework turns each group's blocks into the
records below, once, and checks every behaviour's declared :class:`Needs` against them when the
scenario is validated (``swarm validate``), so a run never fails in ``reset`` on something the
scenario file already showed.

Sensor records (``AgentSpec.sensors``, by sensor name)::

    CameraSpec          pinhole: K (3, 3), size (width, height), T_body_camera (4, 4), look,
                        noise_px, max_range, z_near, fov (horizontal, vertical; rad), render
    MarkerCameraSpec    a CameraSpec that sees a group's tagged robot markers (formation_markers)
    StereoSpec          a rig of two CameraSpecs (left, right) and its baseline (m)
    BearingSpec         1D omnidirectional camera (bearings; a panorama when ``render``)
    CompassSpec, OdometrySpec, ImuSpec, RelativeRobotsSpec

Body records (``AgentSpec.body``): :class:`BodySpec` holds the kind, the action's names and
limits and the body's constants by name (``body.constants["wheel_radius"]``).

Requirements, declared next to ``Params`` as a classmethod of the params (so a need can depend
on them, e.g. a camera that must render only when ``features: image``)::

    @classmethod
    def needs(cls, p: Params) -> Needs:
        return Needs(sensors={p.camera: SensorNeed(CameraSpec, param="camera")},
                     body=("unicycle", "diffdrive"), goal=GoalNeed(views=1))
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from comms.messages import Record

# ----------------------------------------------------------------------------------------------
# sensor records


class SensorSpec(Record):
    """Base of the sensor records: ``kind`` is the scenario's sensor kind."""

    kind: str


class CameraSpec(SensorSpec):
    """A pinhole camera: intrinsics ``K`` (3, 3), image ``size`` (width, height) in pixels,
    ``T_body_camera`` (4, 4; OpenCV camera frame, x right, y down, z optical axis) and the mount's
    named direction ``look`` (forward | backward | down | body), Gaussian pixel noise
    ``noise_px``, visibility ``z_near`` < depth <= ``max_range`` (m), ``fov`` (horizontal,
    vertical) full angles (rad) of the image rectangle, ``render`` (readings carry images every
    ``render_every`` ticks) and what it ``sees`` (landmarks | robots)."""

    K: np.ndarray
    size: tuple[int, int]
    T_body_camera: np.ndarray
    look: str = "forward"
    noise_px: float = 0.0
    max_range: float = math.inf
    z_near: float = 0.05
    fov: tuple[float, float] = (0.0, 0.0)
    render: bool = False
    render_every: int = 1
    sees: str = "landmarks"


class MarkerCameraSpec(CameraSpec):
    """A down-looking camera that sees the robots of ``group`` as tagged markers (body disc and
    nose dot ``nose`` m ahead, codes of ``code_dim``; agents.markers)."""

    group: str = "robot"
    nose: float = 0.15
    code_dim: int = 32


class StereoSpec(SensorSpec):
    """A stereo rig: two identical cameras ``left`` and ``right`` (each with its own
    T_body_camera), ``baseline`` (m) between them, ``T_body_rig`` the rig's centre, ``render``
    as both cameras'."""

    left: CameraSpec
    right: CameraSpec
    baseline: float
    T_body_rig: np.ndarray
    render: bool = False


class BearingSpec(SensorSpec):
    """1D omnidirectional camera: bearing noise (rad), ``max_range`` (m); with ``render`` a
    ``width`` x ``height`` cylindrical panorama from ``mount_height`` m above the body origin."""

    noise: float = 0.0
    max_range: float = math.inf
    render: bool = False
    width: int = 1024
    height: int = 192
    mount_height: float = 0.5
    render_every: int = 1


class CompassSpec(SensorSpec):
    """Absolute heading with Gaussian noise (rad)."""

    noise: float = 0.0


class OdometrySpec(SensorSpec):
    """Wheel odometry: noise of v (m/s) and of w (rad/s)."""

    noise_v: float = 0.0
    noise_w: float = 0.0


class ImuSpec(SensorSpec):
    """Inertial navigation data: noise of Omega (rad/s) and of V (m/s)."""

    noise_omega: float = 0.0
    noise_velocity: float = 0.0


class RelativeRobotsSpec(SensorSpec):
    """Relative planar positions of the robots within ``max_range`` (m), noise (m)."""

    noise: float = 0.0
    max_range: float = math.inf


class BodySpec(Record):
    """The body a behaviour drives: ``kind``, its action (names, lower and upper limits) and its
    constants by name (e.g. ``v_max``, ``wheel_radius``, ``mass``, ``input``)."""

    kind: str
    action_names: tuple[str, ...]
    action_low: np.ndarray
    action_high: np.ndarray
    constants: dict[str, Any] = {}

    def constant(self, name: str) -> Any:
        """A body constant; a KeyError names the body kind and the constants it has."""
        try:
            return self.constants[name]
        except KeyError:
            raise KeyError(f"a {self.kind} body has no constant {name!r}; it has {sorted(self.constants)}") from None


class LayerRef(Record):
    """One layer of a composed behaviour: its name and where its class lives."""

    name: str
    module: str
    qualname: str


# ----------------------------------------------------------------------------------------------
# requirements


SENSOR_WORDS: dict[type, str] = {}


def sensor_word(t: type) -> str:
    """How a sensor record type reads in a message ("camera", "stereo rig", ...)."""
    return SENSOR_WORDS.get(t, t.__name__.removesuffix("Spec").lower())


SENSOR_WORDS.update({CameraSpec: "camera", MarkerCameraSpec: "marker camera", StereoSpec: "stereo rig",
                     BearingSpec: "bearing", CompassSpec: "compass", OdometrySpec: "odometry", ImuSpec: "imu",
                     RelativeRobotsSpec: "relative_robots"})


@dataclass(frozen=True)
class SensorNeed:
    """A sensor the behaviour reads: of one of ``types`` (records above; subclasses count),
    rendering images if ``render``, mounted looking ``look`` if given. ``param`` names the
    Params field that holds the sensor's name (for the message), None for a fixed name."""

    types: type | tuple[type, ...]
    param: str | None = None
    render: bool = False
    look: str | None = None

    def problem(self, name: str, have: dict[str, SensorSpec]) -> str | None:
        """What is wrong with the agent's sensors for this need, or None."""
        types = self.types if isinstance(self.types, tuple) else (self.types,)
        words = " or ".join(sensor_word(t) for t in types)
        where = f"params.{self.param} = {name!r}" if self.param else f"a sensor named {name!r}"
        s = have.get(name)
        if s is None:
            got = ", ".join(f"{n} ({v.kind})" for n, v in sorted(have.items())) or "none"
            return f"needs {words} sensor ({where}); the group's sensors: {got}"
        if not isinstance(s, types):
            return f"needs {words} sensor ({where}); sensors.{name} is of kind {s.kind!r}"
        if self.render and not getattr(s, "render", False):
            return f"needs sensors.{name}.render: true (it works from images)"
        if self.look is not None and getattr(s, "look", None) != self.look:
            return f"needs sensors.{name}.mount.look: {self.look} (got {getattr(s, 'look', None)!r})"
        return None


@dataclass(frozen=True)
class GoalNeed:
    """Goal views the behaviour needs: at least ``views`` of them (``goal.pose``,
    ``goal.poses`` or ``goal.path``; ``path`` only when ``path``), and a reference view
    (``goal.reference``) if ``reference``; ``hint`` says what to write."""

    views: int = 1
    reference: bool = False
    path: bool = False
    hint: str = ""


@dataclass(frozen=True)
class Needs:
    """What a behaviour requires of its agent; checked for every group by ``swarm validate``.

    ``sensors``: sensor name -> :class:`SensorNeed`; ``body``: accepted body kinds (empty: any);
    ``body_check``: extra condition on the :class:`BodySpec`, returning a problem or None;
    ``goal``: a :class:`GoalNeed` or None; ``after``: layers that must run before this one on
    the same robot (in a composition), whose products it reads from ``obs.upstream``.
    """

    sensors: dict[str, SensorNeed] = field(default_factory=dict)
    body: tuple[str, ...] = ()
    body_check: Callable[[BodySpec], str | None] | None = None
    goal: GoalNeed | None = None
    after: tuple[str, ...] = ()


@dataclass(frozen=True)
class GoalSummary:
    """What validation knows of an agent's goal before any image is taken."""

    kind: str | None  # "pose", "poses", "path" or None
    views: int
    reference: bool


def problems(needs: Needs, sensors: dict[str, SensorSpec], body: BodySpec, goal: GoalSummary,
             before: tuple[str, ...] = ()) -> list[str]:
    """Every unmet requirement, each as the end of a sentence ("needs ..."); ``before``: the layers
    that run before this one on the robot."""
    out = [p for name, need in needs.sensors.items() if (p := need.problem(name, sensors)) is not None]
    for layer in needs.after:
        if layer not in before:
            out.append(f"needs the layer {layer} before it on the same robot (e.g. behaviour: [{layer}, ...])")
    if needs.body and body.kind not in needs.body:
        out.append(f"needs body.kind {' or '.join(needs.body)}, got {body.kind!r}")
    elif needs.body_check is not None and (p := needs.body_check(body)) is not None:
        out.append(p)
    g = needs.goal
    if g is not None:
        hint = f" ({g.hint})" if g.hint else ""
        if g.path and goal.kind not in ("path", None):
            out.append(f"needs goal.path, got goal.{goal.kind}{hint}")
        elif goal.views < g.views:
            what = "a goal view" if g.views == 1 else f"at least {g.views} goal views"
            out.append(f"needs {what} (goal.pose, goal.poses or goal.path), got {goal.views}{hint}")
        if g.reference and not goal.reference:
            out.append(f"needs a reference view: goal.reference{hint}")
    return out


def fov(K: np.ndarray, size: tuple[int, int]) -> tuple[float, float]:
    """Full horizontal and vertical angles (rad) of the image rectangle of a pinhole."""
    w, h = size
    u0, v0, fx, fy = K[0, 2], K[1, 2], K[0, 0], K[1, 1]
    return (float(math.atan2(w - u0, fx) + math.atan2(u0, fx)), float(math.atan2(h - v0, fy) + math.atan2(v0, fy)))


__all__ = [
    "BearingSpec", "BodySpec", "CameraSpec", "CompassSpec", "GoalNeed", "GoalSummary", "ImuSpec", "LayerRef",
    "MarkerCameraSpec", "Needs", "OdometrySpec", "RelativeRobotsSpec", "SensorNeed", "SensorSpec", "StereoSpec",
    "fov", "problems",
]
