"""Sensor models: what each robot's own sensors give, with noise. Registered by ``kind``.

A scenario gives each agent group a ``sensors`` mapping, name -> parameters (``kind`` defaults to
the name)::

    sensors:
      camera: {kind: pinhole, fx: 500, fy: 500, u0: 320, v0: 240, width: 640, height: 480, noise_px: 0.5}
      compass: {noise: 0.01}

A sensor observes a batch of robots at given body poses (``T_world_body``, n x 4 x 4) and returns,
per robot, its reading (a record from agents.observations) and the ground truth behind it (true
landmark ids, ...) which the framework keeps and hands out only through the oracle switch.

``observe_stacked`` gives the same as a :class:`~swarm.sensing.stacks.Stack`: the group's readings
in arrays, each agent's reading made when it is read. The pinhole (and stereo), bearing and
compass sensors stack natively (``stack``: the batch's work in whole-array operations, the random
draws in the order of the per-robot loop); the others are stacked from their ``observe``.
"""

from __future__ import annotations

from typing import Annotated, Any, ClassVar, Literal

import msgspec
import numpy as np

from agents.geometry import NonNeg, Pos, PosInt
from agents.observations import BearingReading, CameraReading, ImuReading, OdometryReading
from agents.spec import (BearingSpec, CameraSpec, CompassSpec, ImuSpec, OdometrySpec, SensorSpec, StereoSpec, fov)
from agents.batch import BearingColumns, CameraColumns
from swarm.sensing.images import INLINE, Images
from swarm.sensing.pinhole import intrinsics, mount_transform, project, visible
from swarm.sensing.stacks import (BearingStack, CameraStack, CompassStack, PairsStack, Stack, StereoStack,
                                  row_pointers)
from swarm.world.so3 import rpy_to_R, wrap


SENSORS: dict[str, type["Sensor"]] = {}


class Mount(msgspec.Struct, forbid_unknown_fields=True):
    """Where a camera sits on its body: named direction, position (m, body frame), extra rpy."""

    look: Literal["forward", "backward", "down", "body"] = "forward"
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def transform(self) -> np.ndarray:
        R_extra = rpy_to_R(np.asarray(self.rpy)) if any(self.rpy) else None
        return mount_transform(self.look, self.position, R_extra)


class Sensor:
    """Base class: ``kind``, ``Params``, ``observe`` and ``record`` (what a behaviour is told of
    the sensor: its typed record of agents.spec)."""

    kind: ClassVar[str] = ""
    Params: ClassVar[type[msgspec.Struct]]

    def __init_subclass__(cls, **kw) -> None:
        super().__init_subclass__(**kw)
        if cls.kind:
            SENSORS[cls.kind] = cls

    name: str = ""                  # the sensor's name in the agent's readings (make_sensor sets it)
    images: Images = INLINE         # where its images are made (Sensing sets it: now, or in the agent)

    def __init__(self, params: msgspec.Struct) -> None:
        self.p = params

    @classmethod
    def scenario_error(cls, params: dict[str, Any], world: Any) -> tuple[str, str] | None:
        """What this sensor's validated ``params`` need from the scenario's ``world`` block and
        do not get, as (param name, message), or None (checked once, by swarm.config.validate)."""
        return None

    def record(self) -> SensorSpec:
        """The sensor as its behaviour sees it (agents.spec); subclasses give their own record."""
        return SensorSpec(kind=self.kind)

    def frame_period(self, dt: float) -> int:
        """Ticks between two frames: round(1 / (rate_hz dt)), at least 1 (1 without ``rate_hz``)."""
        rate = getattr(self.p, "rate_hz", None)
        return 1 if rate is None else max(1, round(1.0 / (rate * dt)))

    def observe(self, T_world_body: np.ndarray, world: Any, agents: np.ndarray, rng: np.random.Generator,
                states: np.ndarray | None = None, body: Any = None) -> list[tuple[Any, dict[str, Any]]]:
        """Readings and truths for robots ``agents`` (global indices) at poses ``T_world_body``.

        ``states`` and ``body`` are the robots' body states and model when observing the live
        world, None when observing at goal poses.
        """
        raise NotImplementedError

    def observe_stacked(self, T_world_body: np.ndarray, world: Any, agents: np.ndarray, rng: np.random.Generator,
                        states: np.ndarray | None = None, body: Any = None) -> Stack:
        """What ``observe`` gives, as a Stack: from ``stack`` when the class that defines this
        sensor's ``observe`` also defines ``stack``, else from ``observe`` (a subclass that
        overrides ``observe`` only, e.g. formation_markers, keeps its own readings)."""
        if _stacks_natively(type(self)):
            return self.stack(T_world_body, world, agents, rng, states=states, body=body)
        return PairsStack(self.observe(T_world_body, world, agents, rng, states=states, body=body))


def _stacks_natively(cls: type) -> bool:
    for klass in cls.__mro__:
        if "observe" in vars(klass):
            return "stack" in vars(klass)
    return False


class PinholeParams(msgspec.Struct, forbid_unknown_fields=True):
    kind: str = "pinhole"
    fx: Pos = 500.0
    fy: Pos = 500.0
    skew: float = 0.0
    u0: float = 320.0
    v0: float = 240.0
    width: Annotated[int, msgspec.Meta(gt=0, le=8192)] = 640
    height: Annotated[int, msgspec.Meta(gt=0, le=8192)] = 480
    mount: Mount = msgspec.field(default_factory=Mount)
    noise_px: NonNeg = 0.0
    quantise: bool = False
    desc_noise: NonNeg = 0.0
    z_near: Pos = 0.05
    max_range: Pos = 1e9
    sees: Literal["landmarks", "robots"] = "landmarks"
    marker_height: float = 0.0
    render: bool = False
    render_every: PosInt = 1
    image_noise: NonNeg = 0.0
    blur: NonNeg = 0.0
    rate_hz: Pos | None = None  # frames per second (None: one per tick); the steps between get the last frame

    def K(self) -> np.ndarray:
        return intrinsics(self.fx, self.fy, self.u0, self.v0, self.skew)

    def camera_fields(self, T_body_camera: np.ndarray) -> dict[str, Any]:
        """The fields of a :class:`~agents.spec.CameraSpec` for a camera at ``T_body_camera``."""
        K, size = self.K(), (self.width, self.height)
        return dict(kind=self.kind, K=K, size=size, T_body_camera=T_body_camera, look=self.mount.look,
                    noise_px=self.noise_px, max_range=self.max_range, z_near=self.z_near, fov=fov(K, size),
                    render=self.render, render_every=self.render_every, sees=self.sees)


def _marker_descriptors(n: int, dim: int) -> np.ndarray:
    d = np.random.default_rng(12345).standard_normal((n, dim))
    return (d / np.linalg.norm(d, axis=1, keepdims=True)).astype(np.float32)


def _targets(p: PinholeParams, world: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The points a camera looks at: landmarks, or robot markers (id = agent index)."""
    if p.sees == "landmarks":
        lm = world.landmarks
        return lm.points, lm.desc, lm.ids
    pos = world.positions().copy()
    pos[:, 2] += p.marker_height
    dim = world.landmarks.desc.shape[1] if len(world.landmarks) else 32
    return pos, _marker_descriptors(len(pos), dim), np.arange(len(pos))


def camera_view(p: PinholeParams, T_world_camera: np.ndarray, world: Any, agents: np.ndarray,
                rng: np.random.Generator, images: Images = INLINE, path: tuple[str, ...] = ("camera",)
                ) -> list[tuple[CameraReading, dict[str, Any]]]:
    """One (reading, truth) per camera: :func:`camera_stack`, reading by reading."""
    return camera_stack(p, T_world_camera, world, agents, rng, images, path).pairs()


def camera_stack(p: PinholeParams, T_world_camera: np.ndarray, world: Any, agents: np.ndarray,
                 rng: np.random.Generator, images: Images = INLINE, path: tuple[str, ...] = ("camera",)) -> Stack:
    """Project the targets into n cameras, cull, add noise: the n cameras' readings, stacked.

    With ``render: true`` the reading also carries the rendered uint8 BGR image of the scene
    (swarm/sensing/scene.py), for OpenCV pipelines, every ``render_every`` ticks (None between),
    made by ``images`` (now, or where the agent runs: swarm.sensing.images) for the reading at
    ``path`` of each agent's readings.
    """
    pts, desc, ids = _targets(p, world)
    K = p.K()
    size = (p.width, p.height)
    if len(pts):
        uv, z = project(T_world_camera, K, pts)
        mask = visible(uv, z, size, p.z_near, p.max_range)
        if p.sees == "robots":
            own = np.flatnonzero(agents >= 0)
            mask[own, agents[own]] = False  # a robot does not see its own marker
    n = len(T_world_camera)
    rendering = p.render and world.k % p.render_every == 0
    if len(pts):
        rows, cols = np.nonzero(mask)  # grouped by camera
        u_all = uv[rows, cols]
        if p.noise_px > 0:
            u_all += rng.normal(0.0, p.noise_px, u_all.shape)
        if p.quantise:
            u_all = np.round(u_all)
        # Raster order (by image row, then column), as a detector scans an image: the order of
        # the features says nothing about which landmark each one is.
        order = np.lexsort((u_all[:, 0], np.floor(u_all[:, 1]), rows))
        rows, cols, u_all = rows[order], cols[order], u_all[order]
        d_all = desc[cols]
        if p.desc_noise > 0:
            d_all = (d_all + rng.normal(0.0, p.desc_noise, d_all.shape)).astype(np.float32)
        z_all, id_all = z[rows, cols], ids[cols]
        if not rendering:
            return CameraStack(CameraColumns(uv=u_all, desc=d_all, indptr=row_pointers(rows, n), K=K, size=size,
                                             stamp=world.t),
                               z_all, id_all, T_world_camera)
        ends = np.cumsum(np.bincount(rows, minlength=n)).tolist()
        spans = list(zip([0] + ends[:-1], ends))
        per = ((u_all[a:b], d_all[a:b], z_all[a:b], id_all[a:b]) for a, b in spans)
    else:
        dim = desc.shape[1] if desc.ndim == 2 else 32
        if not rendering:
            return CameraStack(CameraColumns(uv=np.zeros((0, 2)), desc=np.zeros((0, dim), np.float32),
                                             indptr=np.zeros(n + 1, np.int64), K=K, size=size, stamp=world.t),
                               np.zeros(0), np.zeros(0, int), T_world_camera)
        per = ((np.zeros((0, 2)), np.zeros((0, dim), np.float32), np.zeros(0), np.zeros(0, int)) for _ in range(n))
    out = []
    for i, (u, d, depth, seen) in enumerate(per):  # rendering: each camera's image, in camera order
        image = images.pinhole(int(agents[i]), list(path), K, size, T_world_camera[i], world, p.image_noise, p.blur,
                               int(rng.integers(2**31)))
        reading = CameraReading(uv=u, desc=d, K=K, size=size, image=image, stamp=world.t)
        out.append((reading, {"ids": seen, "depth": depth, "T_world_camera": T_world_camera[i]}))
    return PairsStack(out)


class Pinhole(Sensor):
    """Pinhole camera seeing landmarks (or other robots' markers), with pixel noise and culling."""

    kind = "pinhole"
    Params = PinholeParams

    def __init__(self, params: PinholeParams) -> None:
        super().__init__(params)
        self.T_body_camera = params.mount.transform()

    def record(self) -> CameraSpec:
        return CameraSpec(**self.p.camera_fields(self.T_body_camera))

    def observe(self, T_world_body, world, agents, rng, states=None, body=None):
        return self.stack(T_world_body, world, agents, rng, states, body).pairs()

    def stack(self, T_world_body, world, agents, rng, states=None, body=None) -> Stack:
        return camera_stack(self.p, T_world_body @ self.T_body_camera, world, agents, rng, self.images, (self.name,))


class StereoParams(PinholeParams, forbid_unknown_fields=True):
    kind: str = "stereo"
    baseline: Pos = 0.12


class Stereo(Sensor):
    """Two identical pinholes, the left one at -baseline/2 along the camera x axis (x right)."""

    kind = "stereo"
    Params = StereoParams

    def __init__(self, params: StereoParams) -> None:
        super().__init__(params)
        T = params.mount.transform()
        off = np.eye(4)
        off[0, 3] = -params.baseline / 2.0
        self.T_body_left = T @ off
        off2 = np.eye(4)
        off2[0, 3] = params.baseline / 2.0
        self.T_body_right = T @ off2
        self.T_body_rig = T

    def record(self) -> StereoSpec:
        p = self.p
        return StereoSpec(kind=self.kind, left=CameraSpec(**{**p.camera_fields(self.T_body_left), "kind": "pinhole"}),
                          right=CameraSpec(**{**p.camera_fields(self.T_body_right), "kind": "pinhole"}),
                          baseline=p.baseline, T_body_rig=self.T_body_rig, render=p.render)

    def observe(self, T_world_body, world, agents, rng, states=None, body=None):
        return self.stack(T_world_body, world, agents, rng, states, body).pairs()

    def stack(self, T_world_body, world, agents, rng, states=None, body=None) -> Stack:
        left = camera_stack(self.p, T_world_body @ self.T_body_left, world, agents, rng, self.images, (self.name, "left"))
        right = camera_stack(self.p, T_world_body @ self.T_body_right, world, agents, rng, self.images, (self.name, "right"))
        return StereoStack(left, right, self.p.baseline)


class Bearing(Sensor):
    """1D omnidirectional camera: bearing of each landmark in the robot's plane, sorted by angle.

    The bearing is atan2(y_b, x_b) of the landmark in the body frame (x forward, y left), i.e.
    counter-clockwise from the heading, in (-pi, pi]. Landmarks within ``max_range`` are seen.

    With ``render: true`` the reading also carries the panorama (uint8 BGR, ``width`` x
    ``height``) of the world's textured planes (``world.planes``) rendered by
    swarm.sensing.render.render_panorama from a camera ``mount_height`` m above the body origin,
    panorama frame = body frame (x heading, y left, z up): cylindrical projection, column u =
    (pi - beta) width / (2 pi) - 0.5 (beta the bearing above; the column grows clockwise, the
    heading at the centre column), every ``render_every`` ticks (None between), with
    ``image_noise`` grey levels of Gaussian noise after a ``blur`` px Gaussian blur.
    """

    kind = "bearing"

    class Params(msgspec.Struct, forbid_unknown_fields=True):
        kind: str = "bearing"
        noise: NonNeg = 0.0
        max_range: Pos = 1e9
        desc_noise: NonNeg = 0.0
        render: bool = False
        width: Annotated[int, msgspec.Meta(ge=64, le=8192)] = 1024
        height: Annotated[int, msgspec.Meta(ge=8, le=4096)] = 192
        mount_height: float = 0.5
        render_every: PosInt = 1
        image_noise: NonNeg = 0.0
        blur: NonNeg = 0.0
        rate_hz: Pos | None = None  # frames per second (None: one per tick); the steps between get the last frame

    @classmethod
    def scenario_error(cls, params: dict[str, Any], world: Any) -> tuple[str, str] | None:
        if params.get("render") and not world.planes:
            return "render", "true needs textured planes in world.planes (walls, boxes...)"
        return None

    def record(self) -> BearingSpec:
        p = self.p
        return BearingSpec(kind=self.kind, noise=p.noise, max_range=p.max_range, render=p.render, width=p.width,
                           height=p.height, mount_height=p.mount_height, render_every=p.render_every)

    def observe(self, T_world_body, world, agents, rng, states=None, body=None):
        return self.stack(T_world_body, world, agents, rng, states, body).pairs()

    def stack(self, T_world_body, world, agents, rng, states=None, body=None) -> Stack:
        """All robots at once when the only draws are the bearings' noise (one normal draw over
        every robot's bearings in robot order is the per-robot draws, concatenated); robot by
        robot when descriptor noise or images interleave their draws with the bearings'."""
        lm = world.landmarks
        R = T_world_body[:, :3, :3]
        t = T_world_body[:, :3, 3]
        pb = np.einsum("nji,nmj->nmi", R, lm.points[None] - t[:, None])
        dist = np.linalg.norm(pb[..., :2], axis=-1)
        ang = wrap(np.arctan2(pb[..., 1], pb[..., 0]))
        if not (self.p.desc_noise > 0 or (self.p.render and world.k % self.p.render_every == 0)):
            rows, cols = np.nonzero((dist <= self.p.max_range) & (dist > 1e-9))  # by robot, then landmark
            b = ang[rows, cols]
            if self.p.noise > 0:
                b = wrap(b + rng.normal(0.0, self.p.noise, b.shape))
            order = np.lexsort((b, rows))  # by robot, then angle (stable: as argsort per robot)
            rows, cols, b = rows[order], cols[order], b[order]
            return BearingStack(BearingColumns(bearings=b, desc=lm.desc[cols], indptr=row_pointers(rows, len(R)),
                                               stamp=world.t), lm.ids[cols])
        out = []
        for i in range(len(T_world_body)):
            m = np.flatnonzero((dist[i] <= self.p.max_range) & (dist[i] > 1e-9))
            b = ang[i, m]
            if self.p.noise > 0:
                b = wrap(b + rng.normal(0.0, self.p.noise, b.shape))
            order = np.argsort(b, kind="stable")  # by angle: the order says nothing of identity
            m, b = m[order], b[order]
            d = lm.desc[m]
            if self.p.desc_noise > 0:
                d = (d + rng.normal(0.0, self.p.desc_noise, d.shape)).astype(np.float32)
            image = None
            if self.p.render and world.k % self.p.render_every == 0:
                image = self._panorama(int(agents[i]), T_world_body[i], world, int(rng.integers(2**31)))
            out.append((BearingReading(bearings=b, desc=d, image=image, stamp=world.t), {"ids": lm.ids[m]}))
        return PairsStack(out)

    def _panorama(self, agent: int, T_world_body: np.ndarray, world: Any, seed: int) -> np.ndarray | None:
        if not len(world.planes):
            raise ValueError("sensors.bearing.render: true needs textured planes in world.planes (walls, boxes...)")
        T = T_world_body.copy()
        T[:3, 3] += T[:3, 2] * self.p.mount_height
        return self.images.panorama(agent, [self.name], (self.p.width, self.p.height), T, world, self.p.image_noise,
                                    self.p.blur, seed)


class Compass(Sensor):
    """Absolute heading (yaw of the body), with Gaussian noise (rad)."""

    kind = "compass"

    class Params(msgspec.Struct, forbid_unknown_fields=True):
        kind: str = "compass"
        noise: NonNeg = 0.0

    def record(self) -> CompassSpec:
        return CompassSpec(kind=self.kind, noise=self.p.noise)

    def observe(self, T_world_body, world, agents, rng, states=None, body=None):
        return self.stack(T_world_body, world, agents, rng, states, body).pairs()

    def stack(self, T_world_body, world, agents, rng, states=None, body=None) -> Stack:
        yaw = np.arctan2(T_world_body[:, 1, 0], T_world_body[:, 0, 0])
        if self.p.noise > 0:
            yaw = wrap(yaw + rng.normal(0.0, self.p.noise, yaw.shape))
        return CompassStack(yaw)


class Odometry(Sensor):
    """Forward speed and yaw rate of a ground robot from its wheels (the last applied action)."""

    kind = "odometry"

    class Params(msgspec.Struct, forbid_unknown_fields=True):
        kind: str = "odometry"
        noise_v: NonNeg = 0.0
        noise_w: NonNeg = 0.0

    def record(self) -> OdometrySpec:
        return OdometrySpec(kind=self.kind, noise_v=self.p.noise_v, noise_w=self.p.noise_w)

    def observe(self, T_world_body, world, agents, rng, states=None, body=None):
        n = len(T_world_body)
        v, w = np.zeros(n), np.zeros(n)
        if states is not None and world.last_actions:
            g = world.group_of(int(agents[0]))
            u = world.last_actions[world.groups.index(g)]
            if hasattr(g.body, "body_velocity"):
                v, w = g.body.body_velocity(u)
            else:
                v, w = u[:, 0].copy(), u[:, 1].copy()
        if self.p.noise_v > 0:
            v = v + rng.normal(0.0, self.p.noise_v, n)
        if self.p.noise_w > 0:
            w = w + rng.normal(0.0, self.p.noise_w, n)
        return [(OdometryReading(v=float(a), w=float(b)), {}) for a, b in zip(v, w)]


class Imu(Sensor):
    """Inertial navigation data (seed 001, section II: R, Omega and V assumed known from the INS).

    For a quadrotor: its R, body Omega and body V; for other bodies R from the pose and zero rates.
    """

    kind = "imu"

    class Params(msgspec.Struct, forbid_unknown_fields=True):
        kind: str = "imu"
        noise_omega: NonNeg = 0.0
        noise_velocity: NonNeg = 0.0

    def record(self) -> ImuSpec:
        return ImuSpec(kind=self.kind, noise_omega=self.p.noise_omega, noise_velocity=self.p.noise_velocity)

    def observe(self, T_world_body, world, agents, rng, states=None, body=None):
        n = len(T_world_body)
        omega, vel = np.zeros((n, 3)), np.zeros((n, 3))
        if states is not None and getattr(body, "kind", "") == "quadrotor":
            omega, vel = states[:, 15:18].copy(), states[:, 3:6].copy()
        if self.p.noise_omega > 0:
            omega = omega + rng.normal(0.0, self.p.noise_omega, omega.shape)
        if self.p.noise_velocity > 0:
            vel = vel + rng.normal(0.0, self.p.noise_velocity, vel.shape)
        return [(ImuReading(R=T_world_body[i, :3, :3].copy(), omega=omega[i], velocity=vel[i]), {}) for i in range(n)]


def make_sensor(name: str, params: dict) -> Sensor:
    kind = params.get("kind", name)
    if kind not in SENSORS:
        raise ValueError(f"unknown sensor kind {kind!r}; known: {sorted(SENSORS)}")
    cls = SENSORS[kind]
    sensor = cls(msgspec.convert({**params, "kind": kind}, cls.Params))
    sensor.name = name
    return sensor
