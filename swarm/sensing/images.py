"""Where a sensor's images are made: in the coordinator now, or where the agent runs.

Rendering is the heavy part of sensing (tens of ms per view). On the parallel executors a
reading's image is not rendered in the coordinator: the sensor records a :class:`RenderJob`
(the camera's pose and intrinsics, the image noise seed drawn where it always was, the poses of
the robots whose markers the scene shows) and the agent's process renders it before its behaviour
steps, from the static scene it built once from ``world.planes`` (:class:`SceneRenderer`). The
inputs are the same, so the image is the same, byte for byte, and N cameras render in parallel.

A sensor asks its :class:`Images` for each image: ``pinhole`` and ``panorama`` return the image
(rendered now) or None (a job recorded for the agent, filled in before its step by
:func:`complete`). Goal views are always rendered now.
"""

from __future__ import annotations

from typing import Any

import msgspec
import numpy as np

from comms.messages import Record


class RenderJob(Record):
    """One image for the agent to render: it goes to ``readings[path[0]]`` (``path[1]``: the eye
    of a stereo reading). ``projection`` pinhole (``K``) or panorama; ``noise``/``blur`` as the
    sensor's ``image_noise``/``blur``; ``seed`` the image's noise seed; ``poses`` the robots
    (group -> T_world_body (n, 4, 4)) whose moving planes the scene holds; ``markers`` formation
    markers to paint (rows x, y, z of the body disc, x, y, z of the nose dot), ``marker_radius``."""

    path: list[str]
    projection: str
    size: tuple[int, int]
    T_world_camera: np.ndarray
    K: np.ndarray | None = None
    noise: float = 0.0
    blur: float = 0.0
    seed: int = 0
    poses: dict[str, np.ndarray] = {}
    markers: np.ndarray | None = None
    marker_radius: float = 0.0


def marker_planes(markers: np.ndarray | None, radius: float) -> list:
    """Robot j's body disc and nose dot in MARKER_PALETTE[j] (agents.markers), rows of ``markers``."""
    from agents.markers import MARKER_PALETTE
    from swarm.sensing import render as R

    out = []
    for j, row in enumerate(np.zeros((0, 6)) if markers is None else np.asarray(markers, float)):
        col = MARKER_PALETTE[j % len(MARKER_PALETTE)]
        out.append(R.disc_marker(row[:2], radius, col, height=row[2] + 0.01))
        out.append(R.disc_marker(row[3:5], 0.4 * radius, col, height=row[5] + 0.02))
    return out


class SceneRenderer:
    """Renders jobs from the static scene of ``planes`` (world.planes), built once."""

    def __init__(self, planes: list[dict[str, Any]]) -> None:
        from swarm.sensing.scene import parse_planes, _static

        self.specs = parse_planes(list(planes))
        self.static = _static(self.specs)

    def render(self, job: RenderJob) -> np.ndarray:
        from swarm.sensing import render as R
        from swarm.sensing.scene import moving_planes

        scene = self.static + moving_planes(self.specs, job.poses) + marker_planes(job.markers, job.marker_radius)
        T = np.asarray(job.T_world_camera, float)
        if job.projection == "panorama":
            return R.render_panorama(tuple(job.size), T, scene, noise_sigma=job.noise, blur_sigma=job.blur, seed=job.seed)
        return R.render(np.asarray(job.K, float), tuple(job.size), T, scene, noise_sigma=job.noise, blur_sigma=job.blur,
                        seed=job.seed)


class Images:
    """A sensor's image maker: ``deferred`` records jobs per agent (``jobs``) instead of rendering."""

    def __init__(self, deferred: bool = False) -> None:
        self.deferred = deferred
        self.jobs: dict[int, list[RenderJob]] = {}

    def take(self) -> dict[int, list[RenderJob]]:
        """The jobs recorded since the last call, by agent index."""
        jobs, self.jobs = self.jobs, {}
        return jobs

    def _job(self, agent: int, job: RenderJob) -> None:
        self.jobs.setdefault(agent, []).append(job)

    def pinhole(self, agent: int, path: list[str], K: np.ndarray, size: tuple[int, int], T_world_camera: np.ndarray,
                world: Any, noise: float, blur: float, seed: int, markers: np.ndarray | None = None,
                marker_radius: float = 0.0) -> np.ndarray | None:
        """A pinhole view of the world's scene (plus ``markers``), or None with a job for the agent."""
        from swarm.sensing import render as R
        from swarm.sensing.scene import group_poses, moving_groups, moving_planes, static_scene

        specs, static = static_scene(world.planes)
        poses = group_poses(world, moving_groups(specs))
        if self.deferred and agent >= 0:
            self._job(agent, RenderJob(path=path, projection="pinhole", size=size, T_world_camera=T_world_camera, K=K,
                                       noise=noise, blur=blur, seed=seed, poses=poses, markers=markers,
                                       marker_radius=marker_radius))
            return None
        scene = static + moving_planes(specs, poses) + marker_planes(markers, marker_radius)
        return R.render(K, size, T_world_camera, scene, noise_sigma=noise, blur_sigma=blur, seed=seed)

    def panorama(self, agent: int, path: list[str], size: tuple[int, int], T_world_camera: np.ndarray, world: Any,
                 noise: float, blur: float, seed: int) -> np.ndarray | None:
        """A cylindrical panorama of the world's scene, or None with a job for the agent."""
        from swarm.sensing import render as R
        from swarm.sensing.scene import group_poses, moving_groups, moving_planes, static_scene

        specs, static = static_scene(world.planes)
        poses = group_poses(world, moving_groups(specs))
        if self.deferred and agent >= 0:
            self._job(agent, RenderJob(path=path, projection="panorama", size=size, T_world_camera=T_world_camera,
                                       noise=noise, blur=blur, seed=seed, poses=poses))
            return None
        scene = static + moving_planes(specs, poses)
        return R.render_panorama(size, T_world_camera, scene, noise_sigma=noise, blur_sigma=blur, seed=seed)


INLINE = Images(deferred=False)


def _get(readings: dict[str, Any], path: tuple[str, ...]) -> Any:
    r = readings.get(path[0])
    return getattr(r, path[1], None) if r is not None and len(path) > 1 else r


def _put(readings: dict[str, Any], path: tuple[str, ...], image: np.ndarray) -> None:
    name = path[0]
    if len(path) == 1:
        readings[name] = msgspec.structs.replace(readings[name], image=image)
    else:
        eye = msgspec.structs.replace(getattr(readings[name], path[1]), image=image)
        readings[name] = msgspec.structs.replace(readings[name], **{path[1]: eye})


class AgentImages:
    """In the process where agents run: renders their jobs from the scene of ``planes`` (built at
    the first job) and gives a reading between two frames of a slow camera (the same ``stamp``)
    the image it had at its frame."""

    def __init__(self, planes: list[dict[str, Any]]) -> None:
        self.planes = planes
        self.renderer: SceneRenderer | None = None
        self.last: dict[tuple[int, tuple[str, ...]], tuple[float, np.ndarray]] = {}  # (agent, path) -> (stamp, image)

    def complete(self, agent: int, readings: dict[str, Any], jobs: list[RenderJob]) -> dict[str, Any]:
        """Agent ``agent``'s readings with their images in place."""
        if not jobs and not self.last:
            return readings
        out = dict(readings)
        for job in jobs:
            if self.renderer is None:
                self.renderer = SceneRenderer(self.planes)
            path = tuple(job.path)
            image = self.renderer.render(job)
            _put(out, path, image)
            self.last[(agent, path)] = (float(_get(out, path).stamp), image)
        done = {tuple(j.path) for j in jobs}
        for (a, path), (stamp, image) in self.last.items():
            if a != agent or path in done:
                continue
            r = _get(out, path)
            if r is not None and r.image is None and float(r.stamp) == stamp:  # the same frame again
                _put(out, path, image)
        return out
