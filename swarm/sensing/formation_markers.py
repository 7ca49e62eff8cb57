"""A down-looking pinhole that sees each ground robot of a group as two tagged markers.

Kind ``formation_markers`` (issue 9, flying-camera formation). Each robot of ``group`` carries a
printed marker seen from above: a body disc over its centre and a smaller nose dot ``nose`` metres
ahead along its heading. A single point per robot fixes its position in the image but not its
heading, and the law of 000_591438af36df7527.txt ("Multi robot control with flying camera (H)",
steps 1-3) needs both the robot's image position and its image orientation phi_m (in the current
image and in the image of the desired configuration): the deck's robots carry such markers.

Identification (no true ids reach the behaviour): the marker of robot number j (``robot_j``)
carries the code ``tag_code(j, code_dim)`` (agents/markers.py): the body disc's
descriptor is +code, the nose dot's -code, so a decoder recovers (j, role) from ``desc`` alone,
with ``desc_noise`` added like any descriptor. In the rendered image (``render: true``) robot j's
body disc and nose dot are painted in ``MARKER_PALETTE[j]``: identity by colour, role by size.

Reading: a standard :class:`CameraReading` (uv (M, 2), desc (M, code_dim), K, size, image), so it
crosses process boundaries like any camera reading. Truth: ``ids`` robot numbers, ``role``
0 body / 1 nose.

Goal view (the "image of the desired configuration"): at reset the framework observes the
camera's goal pose with the *current* world, in which the robots are not in formation. This
sensor therefore places the robots at ``goal_formation`` (x, y, theta per robot, group order)
whenever it is asked for a goal view (``states is None``); live views use the true robot poses.
"""

from __future__ import annotations

from typing import Annotated, Any

import msgspec
import numpy as np

from agents.geometry import Pos
from agents.markers import MARKER_PALETTE, tag_code
from agents.observations import CameraReading
from agents.spec import MarkerCameraSpec
from swarm.sensing.pinhole import project, visible
from swarm.sensing.sensors import Pinhole, PinholeParams
from swarm.world.so3 import make_T, rot_z


class FormationMarkerParams(PinholeParams, forbid_unknown_fields=True):
    kind: str = "formation_markers"
    group: str = "robot"
    nose: Pos = 0.15
    code_dim: Annotated[int, msgspec.Meta(ge=4)] = 32
    body_radius: Pos = 0.07
    goal_formation: list[list[float]] = []

    def __post_init__(self) -> None:
        for j, p in enumerate(self.goal_formation):
            if len(p) != 3:
                raise ValueError(f"goal_formation[{j}]: expected [x, y, theta], got {p!r}")
        if len(self.goal_formation) > len(MARKER_PALETTE) and self.render:
            raise ValueError(f"goal_formation: at most {len(MARKER_PALETTE)} robots can be told apart by colour")


def marker_points(T_world_robot: np.ndarray, nose: float, height: float) -> tuple[np.ndarray, np.ndarray]:
    """World points (n, 3) of the body discs and of the nose dots of robots at ``T_world_robot``."""
    c = T_world_robot[:, :3, 3] + np.array([0.0, 0.0, height])
    return c, c + nose * T_world_robot[:, :3, 0]


class FormationMarkers(Pinhole):
    """Pinhole seeing robots' tagged body+nose markers (positions, headings and codes)."""

    kind = "formation_markers"
    Params = FormationMarkerParams

    def record(self) -> MarkerCameraSpec:
        p = self.p
        return MarkerCameraSpec(**p.camera_fields(self.T_body_camera), group=p.group, nose=p.nose, code_dim=p.code_dim)

    def _robot_poses(self, world: Any, live: bool) -> np.ndarray:
        if not live and self.p.goal_formation:
            f = np.asarray(self.p.goal_formation, dtype=float)
            return make_T(rot_z(f[:, 2]), np.column_stack([f[:, :2], np.zeros(len(f))]))
        for g, x in zip(world.groups, world.states):
            if g.name == self.p.group:
                return g.body.pose(x)
        raise ValueError(f"sensor formation_markers: no agent group {self.p.group!r} (param `group`)")

    def observe(self, T_world_body, world, agents, rng, states=None, body=None):
        p = self.p
        T_robot = self._robot_poses(world, live=states is not None)
        n_rob = len(T_robot)
        centre, tip = marker_points(T_robot, p.nose, p.marker_height)
        pts = np.concatenate([centre, tip])
        codes = np.stack([tag_code(j, p.code_dim) for j in range(n_rob)]) if n_rob else np.zeros((0, p.code_dim))
        desc = np.concatenate([codes, -codes]).astype(np.float32)
        ids = np.concatenate([np.arange(n_rob), np.arange(n_rob)])
        role = np.concatenate([np.zeros(n_rob, int), np.ones(n_rob, int)])
        T_cam = T_world_body @ self.T_body_camera
        K, size = p.K(), (p.width, p.height)
        uv, z = project(T_cam, K, pts)
        mask = visible(uv, z, size, p.z_near, p.max_range)
        out = []
        for i in range(len(T_cam)):
            image = None
            if p.render:
                markers = np.column_stack([centre, tip])
                image = self.images.pinhole(int(agents[i]), [self.name], K, size, T_cam[i], world, p.image_noise, p.blur,
                                            int(rng.integers(2**31)), markers=markers, marker_radius=p.body_radius)
            m = np.flatnonzero(mask[i])
            u = uv[i, m]
            if p.noise_px > 0:
                u = u + rng.normal(0.0, p.noise_px, u.shape)
            if p.quantise:
                u = np.round(u)
            d = desc[m]
            if p.desc_noise > 0:
                d = (d + rng.normal(0.0, p.desc_noise, d.shape)).astype(np.float32)
            reading = CameraReading(uv=u, desc=d, K=K, size=size, image=image, stamp=world.t)
            out.append((reading, {"ids": ids[m], "role": role[m], "depth": z[i, m], "T_world_camera": T_cam[i]}))
        return out
