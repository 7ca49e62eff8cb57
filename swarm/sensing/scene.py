"""The scene a camera renders: the scenario's ``world.planes`` as textured planes, plus markers
that move with robots (a disc on top of each robot seen from above, the stereo target carried by a
leader). Static planes are built once per world and cached; moving ones every frame.

``world.planes`` entries (``kind`` selects the form; lengths in metres, colours BGR 0-255)::

    {kind: floor, size: [20, 20], center: [0, 0], seed: 1}
    {kind: wall, p0: [-5, 5], p1: [5, 5], height: 2.5, z0: 0, seed: 2}
    {kind: box, center: [1, 2, 0.5], size: [1, 1, 1], seed: 3}
    {kind: plane, center: [0, 0, 0], axis_u: [1, 0, 0], axis_v: [0, 1, 0], size: [1, 1], seed: 4}
    {kind: robot_discs, group: robot, radius: 0.15, colour: [0, 0, 230]}     # one per robot
    {kind: carried_target, group: leader, radius: 0.1, height: 0.4, offset: -0.1, colour: [0, 0, 230]}

``max_cr`` on a floor, wall, box or plane clips its texture's red chroma (YCbCr Cr, OpenCV offset
128) to that value, keeping luminance and Cb (swarm.sensing.render.clamp_chroma): a scene without
red look-alikes of a red target, like the lab of the stereo leader/follower (003, section IV). The
procedural textures draw random colours, so unclamped floors and walls are full of red discs on
contrasting backgrounds (a sweep of 200 random views of a 16 m lab found a "target" in 123).
"""

from __future__ import annotations

from typing import Annotated, Any

import msgspec
import numpy as np

from agents.geometry import Pos

MaxCr = Annotated[int, msgspec.Meta(ge=128, le=255)] | None


class Floor(msgspec.Struct, tag="floor", tag_field="kind", forbid_unknown_fields=True):
    size: tuple[float, float] = (20.0, 20.0)
    center: tuple[float, float] = (0.0, 0.0)
    seed: int = 0
    texels_per_metre: Pos = 60.0
    max_cr: MaxCr = None


class Wall(msgspec.Struct, tag="wall", tag_field="kind", forbid_unknown_fields=True):
    p0: tuple[float, float]
    p1: tuple[float, float]
    height: Pos = 2.5
    z0: float = 0.0
    seed: int = 0
    texels_per_metre: Pos = 100.0
    max_cr: MaxCr = None


class Box(msgspec.Struct, tag="box", tag_field="kind", forbid_unknown_fields=True):
    center: tuple[float, float, float]
    size: tuple[float, float, float] = (1.0, 1.0, 1.0)
    seed: int = 0
    max_cr: MaxCr = None


class Plane(msgspec.Struct, tag="plane", tag_field="kind", forbid_unknown_fields=True):
    center: tuple[float, float, float]
    axis_u: tuple[float, float, float] = (1.0, 0.0, 0.0)
    axis_v: tuple[float, float, float] = (0.0, 1.0, 0.0)
    size: tuple[float, float] = (1.0, 1.0)
    seed: int = 0
    texels_per_metre: Pos = 100.0
    max_cr: MaxCr = None


class RobotDiscs(msgspec.Struct, tag="robot_discs", tag_field="kind", forbid_unknown_fields=True):
    group: str
    radius: Pos = 0.15
    colour: tuple[int, int, int] = (0, 0, 230)
    height: float = 0.01


class CarriedTarget(msgspec.Struct, tag="carried_target", tag_field="kind", forbid_unknown_fields=True):
    """A vertical coloured disc on a board carried by each robot of ``group``, facing backwards
    (towards a follower), its centre ``height`` above the floor and ``offset`` along the heading."""

    group: str
    radius: Pos = 0.1
    height: float = 0.4
    offset: float = -0.1
    colour: tuple[int, int, int] = (0, 0, 230)
    background: tuple[int, int, int] = (255, 255, 255)


PlaneSpec = Floor | Wall | Box | Plane | RobotDiscs | CarriedTarget


def parse_planes(raw: list[dict[str, Any]]) -> list[PlaneSpec]:
    return [msgspec.convert(p, PlaneSpec) for p in raw]


def _static(specs: list[PlaneSpec]) -> list:
    from swarm.sensing import render as R

    out: list = []
    for s in specs:
        if isinstance(s, Floor):
            planes = [R.floor_plane(s.size, s.center, s.seed, s.texels_per_metre)]
        elif isinstance(s, Wall):
            planes = [R.wall_plane(s.p0, s.p1, s.height, s.z0, s.seed, s.texels_per_metre)]
        elif isinstance(s, Box):
            planes = list(R.box_solid(s.center, s.size, s.seed))
        elif isinstance(s, Plane):
            planes = [R.textured_plane(s.center, s.axis_u, s.axis_v, s.size, seed=s.seed, texels_per_metre=s.texels_per_metre)]
        else:
            continue
        if s.max_cr is not None:
            planes = [R.TexturedPlane(p.corner, p.edge_u, p.edge_v, R.clamp_chroma(p.texture, s.max_cr), p.alpha) for p in planes]
        out.extend(planes)
    return out


def moving_groups(specs: list[PlaneSpec]) -> list[str]:
    """The agent groups whose poses the scene's moving planes follow."""
    return [s.group for s in specs if isinstance(s, (RobotDiscs, CarriedTarget))]


def group_poses(world: Any, groups: list[str]) -> dict[str, np.ndarray]:
    """``T_world_body`` (n, 4, 4) of the robots of each named group."""
    by_name = {g.name: (g, x) for g, x in zip(world.groups, world.states)}
    out = {}
    for name in groups:
        if name not in by_name:
            raise ValueError(f"world.planes: no agent group {name!r} to carry a marker")
        g, x = by_name[name]
        out[name] = g.body.pose(x)
    return out


def _moving(specs: list[PlaneSpec], world: Any) -> list:
    return moving_planes(specs, group_poses(world, moving_groups(specs)))


def moving_planes(specs: list[PlaneSpec], poses: dict[str, np.ndarray]) -> list:
    """The planes that move with robots (discs on top, carried targets), at the groups' poses."""
    from swarm.sensing import render as R

    out: list = []
    for s in specs:
        if not isinstance(s, (RobotDiscs, CarriedTarget)):
            continue
        for Tb in poses[s.group]:
            p, fwd = Tb[:3, 3], Tb[:3, 0]
            if isinstance(s, RobotDiscs):
                out.append(R.disc_marker(p[:2], s.radius, s.colour, height=p[2] + s.height))
            else:
                c = p + s.offset * fwd + np.array([0.0, 0.0, s.height])
                out.append(R.circle_target(c, -fwd, s.radius, s.colour, s.background))
    return out


_CACHE: dict[int, tuple[Any, list, list]] = {}


def static_scene(planes: Any) -> tuple[list[PlaneSpec], list]:
    """(plane specs, static textured planes) of a world's ``planes``, built once per planes object."""
    key = id(planes)
    hit = _CACHE.get(key)
    if hit is None or hit[0] is not planes:
        specs = parse_planes(list(planes))
        hit = (planes, specs, _static(specs))
        _CACHE.clear()
        _CACHE[key] = hit
    return hit[1], hit[2]


def scene_of(world: Any) -> list:
    """Every textured plane of the world now (static ones cached by the planes tuple)."""
    specs, static = static_scene(world.planes)
    return static + _moving(specs, world)
