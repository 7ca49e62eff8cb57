"""Body models: the kinematics and dynamics that move robots. Pure and vectorised over robots.

Each model has a ``kind`` (the scenario's ``body.kind``), a ``Params`` struct (validated
strictly), the shape of its state and action, and pure functions on (n, state_dim) arrays:
``initial_state(poses)``, ``step(x, u, dt)``, ``pose(x)`` (n, 4, 4 ``T_world_body``),
``position(x)`` (n, 3). Actions are clipped to the body's limits by ``clip``.

Validity: ``invalid(x, ground)`` says, per robot, why a state is outside the body's valid region
(a body that flies below the ground ``z = ground``, a flipped quadrotor, a non-finite state), or
None when every state is valid; ``halted(x_before, x_after, ground)`` is the state the world then
holds the robot in: at rest where it touched the ground (the crossing interpolated between the
two states), or where its state first became invalid. The world (swarm/world/state.py) applies
both after every integration step; the tick stops the agent and the PettingZoo env terminates it.

Frames (DESIGN.md): world x east, y north, z up; a ground robot's body frame has x forward,
y left, z up; theta counter-clockwise from +x.
"""

from __future__ import annotations

from typing import ClassVar

import msgspec
import numpy as np

from agents.geometry import Pos
from agents.spec import BodySpec
from swarm.world.so3 import expm_so3, make_T, orthonormalise, rot_z, rpy_to_R, skew, wrap


BODIES: dict[str, type["BodyModel"]] = {}


class BodyModel:
    """Base of the body models; subclasses register by ``kind``."""

    kind: ClassVar[str] = ""
    Params: ClassVar[type[msgspec.Struct]]
    state_dim: ClassVar[int]
    action_dim: ClassVar[int]
    pose_dim: ClassVar[int]
    action_names: ClassVar[tuple[str, ...]]
    planar: ClassVar[bool] = False

    def __init_subclass__(cls, **kw) -> None:
        super().__init_subclass__(**kw)
        if cls.kind:
            BODIES[cls.kind] = cls

    def __init__(self, params: msgspec.Struct) -> None:
        self.p = params

    @property
    def action_low(self) -> np.ndarray:
        raise NotImplementedError

    @property
    def action_high(self) -> np.ndarray:
        raise NotImplementedError

    def clip(self, u: np.ndarray) -> np.ndarray:
        """Actions within the limits; NaN reads as 0 (the limits are read once: params are fixed)."""
        bounds = self.__dict__.get("_bounds")
        if bounds is None:
            bounds = self._bounds = (self.action_low, self.action_high)
        u = np.asarray(u, dtype=float)
        return np.clip(np.where(np.isnan(u), 0.0, u), *bounds)

    def initial_state(self, poses: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def step(self, x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        raise NotImplementedError

    def pose(self, x: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def position(self, x: np.ndarray) -> np.ndarray:
        return self.pose(x)[:, :3, 3]

    def stop_action(self, n: int) -> np.ndarray:
        """The action of a robot that stops (zero velocities, hover thrust for a quadrotor)."""
        return np.zeros((n, self.action_dim))

    def record(self) -> BodySpec:
        """The body as its behaviour sees it: kind, action names and limits, constants."""
        return BodySpec(kind=self.kind, action_names=tuple(self.action_names), action_low=self.action_low,
                        action_high=self.action_high, constants=msgspec.to_builtins(self.p))

    def invalid(self, x: np.ndarray, ground: float | None) -> np.ndarray | None:
        """Why each state is invalid: an (n,) array of reasons ('' for a valid state), or None when
        all are valid (the common answer, kept cheap). Here: a non-finite state, and a body that
        flies (not ``planar``) with its position below ``ground`` (None: no ground)."""
        finite = np.isfinite(x).all(axis=1)
        z = None if self.planar or ground is None else self.position(np.where(finite[:, None], x, 0.0))[:, 2]
        below = np.zeros(len(x), bool) if z is None else z < ground
        if finite.all() and not below.any():
            return None
        why = np.full(len(x), "", dtype=object)
        for i in np.flatnonzero(below):
            why[i] = f"below the ground (z = {z[i]:.3f} m < {ground:g} m)"
        why[~finite] = "non-finite state"
        return why

    def halted(self, before: np.ndarray, after: np.ndarray, ground: float | None) -> np.ndarray:
        """The states the world holds robots in once ``invalid`` (rows of ``before``/``after``):
        a body that crossed the ground at rest at the crossing point; else its last valid state."""
        out = np.array(before, dtype=float, copy=True)
        if ground is None or self.planar:
            return out
        p0, p1 = self.position(before), self.position(np.nan_to_num(after))
        crossed = np.isfinite(after).all(axis=1) & (p0[:, 2] >= ground) & (p1[:, 2] < ground)
        if crossed.any():
            s = ((p0[:, 2] - ground) / np.where(crossed, p0[:, 2] - p1[:, 2], 1.0))[:, None]
            p = p0 + s * (p1 - p0)
            p[:, 2] = ground
            out[crossed] = self.at_rest(out[crossed], p[crossed])
        return out

    def at_rest(self, x: np.ndarray, position: np.ndarray) -> np.ndarray:
        """States moved to ``position`` (n, 3), not moving; every body that flies defines it."""
        raise NotImplementedError


def _planar_pose(x: np.ndarray, z: float = 0.0) -> np.ndarray:
    c, s = np.cos(x[:, 2]), np.sin(x[:, 2])
    T = np.zeros((len(x), 4, 4))
    T[:, 0, 0], T[:, 0, 1], T[:, 1, 0], T[:, 1, 1] = c, -s, s, c
    T[:, 2, 2] = T[:, 3, 3] = 1.0
    T[:, 0, 3], T[:, 1, 3], T[:, 2, 3] = x[:, 0], x[:, 1], z
    return T


def _planar_position(x: np.ndarray, z: float = 0.0) -> np.ndarray:
    p = np.empty((len(x), 3))
    p[:, :2] = x[:, :2]
    p[:, 2] = z
    return p


def unicycle_step(x: np.ndarray, v: np.ndarray, w: np.ndarray, dt: float) -> np.ndarray:
    """Exact integration of xdot = v cos th, ydot = v sin th, thdot = w over dt, v and w constant.

    Seed 003_15bc755234cb4f6e.txt eq (1) (phi there is our theta).
    """
    th = x[:, 2]
    th1 = th + w * dt
    small = np.abs(w * dt) < 1e-9
    if not small.any():  # the usual case: the arc formula alone (the same values as below)
        return np.stack([x[:, 0] + v / w * (np.sin(th1) - np.sin(th)), x[:, 1] - v / w * (np.cos(th1) - np.cos(th)),
                         wrap(th1)], -1)
    w_safe = np.where(small, 1.0, w)
    dx = np.where(small, v * dt * np.cos(th + 0.5 * w * dt), v / w_safe * (np.sin(th1) - np.sin(th)))
    dy = np.where(small, v * dt * np.sin(th + 0.5 * w * dt), -v / w_safe * (np.cos(th1) - np.cos(th)))
    return np.stack([x[:, 0] + dx, x[:, 1] + dy, wrap(th1)], -1)


class Unicycle(BodyModel):
    """Unicycle: state (x, y, theta), action (v, w) in m/s and rad/s, limited."""

    kind = "unicycle"

    class Params(msgspec.Struct, forbid_unknown_fields=True):
        v_max: Pos = 1.0
        w_max: Pos = 2.0
        reverse: bool = True  # allow v < 0

    state_dim, action_dim, pose_dim = 3, 2, 3
    action_names = ("v", "w")
    planar = True

    @property
    def action_low(self) -> np.ndarray:
        return np.array([-self.p.v_max if self.p.reverse else 0.0, -self.p.w_max])

    @property
    def action_high(self) -> np.ndarray:
        return np.array([self.p.v_max, self.p.w_max])

    def initial_state(self, poses: np.ndarray) -> np.ndarray:
        poses = np.asarray(poses, dtype=float).reshape(-1, 3).copy()
        poses[:, 2] = wrap(poses[:, 2])
        return poses

    def step(self, x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        return unicycle_step(x, u[:, 0], u[:, 1], dt)

    def pose(self, x: np.ndarray) -> np.ndarray:
        return _planar_pose(x)

    def position(self, x: np.ndarray) -> np.ndarray:
        return _planar_position(x)


class DiffDrive(BodyModel):
    """Differential drive from wheel speeds (rad/s): action (omega_l, omega_r).

    Seed 003_15bc755234cb4f6e.txt eqs (3)-(5): v_r = r omega_r, v_l = r omega_l,
    w = r (omega_r - omega_l) / l, v = r (omega_r + omega_l) / 2. Defaults are Pioneer 3-DX-like:
    wheel radius 0.0975 m, axle length 0.381 m, wheel speed limit 12 rad/s (about 1.2 m/s).
    """

    kind = "diffdrive"

    class Params(msgspec.Struct, forbid_unknown_fields=True):
        wheel_radius: Pos = 0.0975
        axle_length: Pos = 0.381
        wheel_speed_max: Pos = 12.0

    state_dim, action_dim, pose_dim = 3, 2, 3
    action_names = ("omega_l", "omega_r")
    planar = True

    @property
    def action_low(self) -> np.ndarray:
        return np.full(2, -self.p.wheel_speed_max)

    @property
    def action_high(self) -> np.ndarray:
        return np.full(2, self.p.wheel_speed_max)

    def body_velocity(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(v, w) from wheel speeds, eq (5)."""
        r, l = self.p.wheel_radius, self.p.axle_length
        return r * (u[:, 1] + u[:, 0]) / 2.0, r * (u[:, 1] - u[:, 0]) / l

    def wheel_speeds(self, v: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Inverse of eq (5): (omega_l, omega_r) for a wanted (v, w)."""
        r, l = self.p.wheel_radius, self.p.axle_length
        return np.stack([(v - w * l / 2.0) / r, (v + w * l / 2.0) / r], -1)

    initial_state = Unicycle.initial_state

    def step(self, x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        v, w = self.body_velocity(u)
        return unicycle_step(x, v, w, dt)

    def pose(self, x: np.ndarray) -> np.ndarray:
        return _planar_pose(x)

    def position(self, x: np.ndarray) -> np.ndarray:
        return _planar_position(x)


class Quadrotor(BodyModel):
    """Rigid body under thrust and torques, seed 001_36124d192e7166e5.txt eqs (1)-(5).

    State: xi (3, world), V (3, body), R (9, body to world, row-major), Omega (3, body), T (1).
    Equations, in our z-up world (the paper's E_z points down; we flip gravity's sign)::

        xi_dot = R V                                  (1)
        m V_dot = -m Omega x V + F,  F = T e3 - m g R^T e3   (2), (5) with z up
        R_dot = R sk(Omega)                           (3)
        I Omega_dot = -Omega x I Omega + Gamma        (4)

    ``input: thrust`` takes action (T, Gamma_x, Gamma_y, Gamma_z); ``input: thrust_rate`` takes
    (T_dot, Gamma) and integrates T, held in [0, thrust_max] (the paper's eq (21) controls the
    thrust rate; rotors cannot push down). Integration is RK4 on (xi, V, R, Omega, T) with R
    re-orthonormalised (polar decomposition) after every step, so R stays on SO(3) without drift.
    Init pose: (x, y, z, yaw).
    """

    kind = "quadrotor"

    class Params(msgspec.Struct, forbid_unknown_fields=True):
        mass: Pos = 1.5
        inertia: tuple[float, float, float] = (0.4, 0.4, 0.6)
        gravity: Pos = 10.0
        input: str = "thrust"
        thrust_max: Pos = 100.0
        torque_max: Pos = 20.0
        thrust_rate_max: Pos = 200.0

        def __post_init__(self) -> None:
            if self.input not in ("thrust", "thrust_rate"):
                raise ValueError(f"expected input 'thrust' or 'thrust_rate', got {self.input!r}")

    state_dim, action_dim, pose_dim = 19, 4, 4
    action_names = ("thrust", "tau_x", "tau_y", "tau_z")

    @property
    def action_low(self) -> np.ndarray:
        t = -self.p.thrust_rate_max if self.p.input == "thrust_rate" else 0.0
        return np.array([t, -self.p.torque_max, -self.p.torque_max, -self.p.torque_max])

    @property
    def action_high(self) -> np.ndarray:
        t = self.p.thrust_rate_max if self.p.input == "thrust_rate" else self.p.thrust_max
        return np.array([t, self.p.torque_max, self.p.torque_max, self.p.torque_max])

    def stop_action(self, n: int) -> np.ndarray:
        u = np.zeros((n, 4))
        if self.p.input == "thrust":
            u[:, 0] = self.p.mass * self.p.gravity
        return u

    def initial_state(self, poses: np.ndarray) -> np.ndarray:
        poses = np.asarray(poses, dtype=float).reshape(len(np.atleast_2d(poses)), -1)
        n = len(poses)
        x = np.zeros((n, 19))
        x[:, 0:3] = poses[:, 0:3]
        yaw = poses[:, 3] if poses.shape[1] > 3 else np.zeros(n)
        x[:, 6:15] = rot_z(yaw).reshape(n, 9)
        x[:, 18] = self.p.mass * self.p.gravity  # start hovering
        return x

    def _rates(self, V, Rm, Om, T, Tdot, Gam):
        p = self.p
        I = np.asarray(p.inertia)
        e3 = np.array([0.0, 0.0, 1.0])
        xi_dot = np.einsum("nij,nj->ni", Rm, V)
        g_body = np.einsum("nji,j->ni", Rm, e3)  # R^T e3
        if p.input == "thrust_rate":  # within the RK4 stages too: the thrust acts in [0, thrust_max]
            T = np.clip(T, 0.0, p.thrust_max)
        F = T[:, None] * e3 - p.mass * p.gravity * g_body
        V_dot = -np.cross(Om, V) + F / p.mass
        Om_dot = (-np.cross(Om, Om * I) + Gam) / I
        return xi_dot, V_dot, Om_dot, Tdot

    def step(self, x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        n = len(x)
        xi, V, Rm, Om, T = x[:, 0:3], x[:, 3:6], x[:, 6:15].reshape(n, 3, 3), x[:, 15:18], x[:, 18]
        if self.p.input == "thrust":
            T = u[:, 0].copy()
            Tdot = np.zeros(n)
        else:
            Tdot = u[:, 0]
        Gam = u[:, 1:4]

        def rates(Vs, Rs, Os, Ts):
            xi_d, V_d, O_d, T_d = self._rates(Vs, Rs, Os, Ts, Tdot, Gam)
            return xi_d, V_d, Rs @ skew(Os), O_d, T_d

        def add(h, k):
            return V + h * k[1], Rm + h * k[2], Om + h * k[3], T + h * k[4]

        k1 = rates(V, Rm, Om, T)
        k2 = rates(*add(dt / 2, k1))
        k3 = rates(*add(dt / 2, k2))
        k4 = rates(*add(dt, k3))
        comb = [(a + 2 * b + 2 * c + d) / 6.0 for a, b, c, d in zip(k1, k2, k3, k4)]
        xi1, V1 = xi + dt * comb[0], V + dt * comb[1]
        R1 = orthonormalise(Rm + dt * comb[2])
        Om1, T1 = Om + dt * comb[3], T + dt * comb[4]
        if self.p.input == "thrust_rate":  # the rotors' thrust stays in [0, thrust_max]: they cannot push down
            T1 = np.clip(T1, 0.0, self.p.thrust_max)
        out = np.empty_like(x)
        out[:, 0:3], out[:, 3:6], out[:, 6:15], out[:, 15:18], out[:, 18] = xi1, V1, R1.reshape(n, 9), Om1, T1
        return out

    def pose(self, x: np.ndarray) -> np.ndarray:
        return make_T(x[:, 6:15].reshape(-1, 3, 3), x[:, 0:3])

    def invalid(self, x: np.ndarray, ground: float | None) -> np.ndarray | None:
        """As the base class, and flipped: the thrust axis (body z) more than 90 deg from up,
        where the thrust can no longer hold the body up (R_world_body[2, 2] < 0)."""
        why = super().invalid(x, ground)
        up = x[:, 14]  # R_world_body[2, 2] (row-major R in columns 6..14)
        flipped = up < 0
        if not flipped.any():
            return why
        if why is None:
            why = np.full(len(x), "", dtype=object)
        for i in np.flatnonzero(flipped & (why == "")):
            why[i] = f"flipped (thrust axis {np.degrees(np.arccos(np.clip(up[i], -1, 1))):.0f} deg from up)"
        return why

    def at_rest(self, x: np.ndarray, position: np.ndarray) -> np.ndarray:
        out = x.copy()
        out[:, 0:3] = position
        out[:, 3:6] = 0.0
        out[:, 15:18] = 0.0
        return out

    @staticmethod
    def unpack(x: np.ndarray) -> dict[str, np.ndarray]:
        """Named views of the state: xi, V, R, Omega, T."""
        n = len(x)
        return {"xi": x[:, 0:3], "V": x[:, 3:6], "R": x[:, 6:15].reshape(n, 3, 3), "Omega": x[:, 15:18], "T": x[:, 18]}


class FlyingCamera(BodyModel):
    """A camera that flies parallel to the floor: state (x, y, z, yaw), action (vx, vy, vz, wz).

    Velocities are in the body's own yawed frame (x forward, y left, z up). Its camera looks down
    (mount it with ``mount: down``).
    """

    kind = "flying_camera"

    class Params(msgspec.Struct, forbid_unknown_fields=True):
        v_max: Pos = 1.0
        w_max: Pos = 1.0

    state_dim, action_dim, pose_dim = 4, 4, 4
    action_names = ("vx", "vy", "vz", "wz")

    @property
    def action_low(self) -> np.ndarray:
        return -self.action_high

    @property
    def action_high(self) -> np.ndarray:
        return np.array([self.p.v_max, self.p.v_max, self.p.v_max, self.p.w_max])

    def initial_state(self, poses: np.ndarray) -> np.ndarray:
        poses = np.asarray(poses, dtype=float).reshape(-1, 4).copy()
        poses[:, 3] = wrap(poses[:, 3])
        return poses

    def step(self, x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        yaw = x[:, 3]
        yaw1 = yaw + u[:, 3] * dt
        mid = yaw + 0.5 * u[:, 3] * dt
        c, s = np.cos(mid), np.sin(mid)
        out = x.copy()
        out[:, 0] += (c * u[:, 0] - s * u[:, 1]) * dt
        out[:, 1] += (s * u[:, 0] + c * u[:, 1]) * dt
        out[:, 2] += u[:, 2] * dt
        out[:, 3] = wrap(yaw1)
        return out

    def pose(self, x: np.ndarray) -> np.ndarray:
        return make_T(rot_z(x[:, 3]), x[:, 0:3])

    def at_rest(self, x: np.ndarray, position: np.ndarray) -> np.ndarray:
        out = x.copy()
        out[:, 0:3] = position
        return out


class FreeCamera(BodyModel):
    """A 6-DOF body with full velocity control (for IBVS/PBVS): state (x, y, z, R row-major),
    action (v (3), omega (3)) expressed in the body frame, integrated exactly for constant twist
    direction by the exponential map on rotation. Init pose: (x, y, z, roll, pitch, yaw)."""

    kind = "free_camera"

    class Params(msgspec.Struct, forbid_unknown_fields=True):
        v_max: Pos = 1.0
        w_max: Pos = 1.0

    state_dim, action_dim, pose_dim = 12, 6, 6
    action_names = ("vx", "vy", "vz", "wx", "wy", "wz")

    @property
    def action_low(self) -> np.ndarray:
        return -self.action_high

    @property
    def action_high(self) -> np.ndarray:
        return np.array([self.p.v_max] * 3 + [self.p.w_max] * 3)

    def initial_state(self, poses: np.ndarray) -> np.ndarray:
        poses = np.asarray(poses, dtype=float).reshape(-1, 6)
        x = np.zeros((len(poses), 12))
        x[:, 0:3] = poses[:, 0:3]
        x[:, 3:12] = rpy_to_R(poses[:, 3:6]).reshape(-1, 9)
        return x

    def step(self, x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        n = len(x)
        Rm = x[:, 3:12].reshape(n, 3, 3)
        dR = expm_so3(u[:, 3:6] * dt)
        # translation: integral of R exp(sk(w) s) v ds, by the SE(3) left Jacobian
        w = u[:, 3:6] * dt
        th = np.linalg.norm(w, axis=1)[:, None, None]
        S = skew(w)
        small = th < 1e-8
        ths = np.where(small, 1.0, th)
        a = np.where(small, 0.5, (1 - np.cos(ths)) / ths**2)
        b = np.where(small, 1.0 / 6.0, (ths - np.sin(ths)) / ths**3)
        J = np.eye(3) + a * S + b * (S @ S)
        dp = np.einsum("nij,njk,nk->ni", Rm, J, u[:, 0:3] * dt)
        out = np.empty_like(x)
        out[:, 0:3] = x[:, 0:3] + dp
        out[:, 3:12] = orthonormalise(Rm @ dR).reshape(n, 9)
        return out

    def pose(self, x: np.ndarray) -> np.ndarray:
        return make_T(x[:, 3:12].reshape(-1, 3, 3), x[:, 0:3])

    def at_rest(self, x: np.ndarray, position: np.ndarray) -> np.ndarray:
        out = x.copy()
        out[:, 0:3] = position
        return out


def make_body(kind: str, params: dict) -> BodyModel:
    cls = BODIES[kind]
    return cls(msgspec.convert(params, cls.Params))
