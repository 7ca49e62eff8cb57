"""The 3D scene of a run in viser, shared by the live viewer (live.py) and the replay (replay.py).

:class:`SceneView` owns the viser scene handles and draws one :class:`Frame` inside one
``server.atomic()`` block. It is called from one thread only (the viewer's render thread or the
replay loop); GUI callbacks never touch it. The geometry is in geometry.py and meshes.py.

Scene tree: every top-level node is a layer the panel toggles (swarm.view_options.LAYERS)::

    /world/floor  /world/planes/<i>       floor grid, walls, boxes, textured planes
    /features/points                      landmarks, coloured by association label when known
    /goals/<group>/{poses,bodies,path}    goal poses of the scenario (config.Goal.group_poses)
    /robots/bodies/<group>                one instanced mesh per group (ground robot, quadrotor,
                                          flying camera, free camera)
    /robots/frames/<group>                body frames (x red, y green, z blue)
    /robots/targets/<group>               carried stereo targets (world.planes carried_target)
    /names/<agent>                        each robot's name, with its phase (a named composite)
    /trails/<group>                       fading trails
    /frustums/<group>/<sensor>            camera frustums (pinhole and stereo sensors)
    /graph/{delivered,dropped,idle}       communication edges by link state at this step
    /selected/marker                      the agent shown in the panel

Large swarms (more than :data:`POINTS_ABOVE` robots, e.g. swarm_10k): each group's robots are
one point cloud (no body frames, names, frustums or carried targets), trails are drawn for at
most :data:`TRAILS_MAX` robots and each link state's edges are thinned to at most
:data:`EDGES_MAX` (every k-th pair), so a frame of 10,000 robots is a few arrays.

Frames: world x east, y north, z up (viser's up is set to +z); camera frames are OpenCV's
(x right, y down, z forward), as in swarm/sensing/pinhole.py.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from swarm.view_options import LAYERS, ViewOptions, robot_size
from swarm.viz.cameras import camera_rigs
from swarm.viz.colours import EDGE_COLOURS, LANDMARK_COLOUR, group_colour, label_colours
from swarm.viz.geometry import edge_states, frustum_segments, pair_segments, thin, trail_segments, wxyz
from swarm.viz.meshes import body_mesh, box_mesh, target_mesh
from swarm.viz.panel_text import agent_label
from swarm.world.state import World

POINTS_ABOVE = 1000  # more robots than this: the point-cloud scene (module docstring)
TRAILS_MAX = 300     # most robots with a trail in the point-cloud scene
EDGES_MAX = 4000     # most edges drawn per link state in the point-cloud scene


def every_kth(rows: np.ndarray, most: int) -> np.ndarray:
    """At most ``most`` of ``rows``: every k-th, from the first (k = ceil(len / most))."""
    return rows if len(rows) <= most else rows[:: -(-len(rows) // most)]


def thinned_edge_states(edges: np.ndarray, delivered: Any, dropped: Any, most: int) -> dict[str, np.ndarray]:
    """:func:`~swarm.viz.geometry.edge_states` of every k-th edge of the graph (at most ``most``),
    and of every k-th dropped pair: the same states, for a fraction of the pairs."""
    def keys(x: Any) -> np.ndarray:
        a = np.asarray(x, dtype=np.int64).reshape(-1, 2)
        return np.minimum(a[:, 0], a[:, 1]) * (1 << 31) + np.maximum(a[:, 0], a[:, 1])

    e = every_kth(np.asarray(edges, dtype=np.int64).reshape(-1, 2), most)
    ek = keys(e)
    drop_keys = np.unique(keys(dropped))
    lost = np.isin(ek, drop_keys)
    carried = np.isin(ek, keys(delivered)) & ~lost
    drop = every_kth(drop_keys, most)
    return {"dropped": np.stack([drop >> 31, drop & ((1 << 31) - 1)], axis=1), "delivered": e[carried],
            "idle": e[~carried & ~lost]}


class PerAgent(Sequence):
    """``fn(decision)`` of each agent's decision (None without one), made when read: a frame of
    10,000 robots reads one agent's info, not 10,000."""

    def __init__(self, decisions: Sequence[Any], fn: Any) -> None:
        self.decisions, self.fn = decisions, fn

    def __len__(self) -> int:
        return len(self.decisions)

    def __getitem__(self, i):  # type: ignore[override]
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        d = self.decisions[i]
        return None if d is None else self.fn(d)


@dataclass
class Frame:
    """What one drawn frame shows: the world after tick ``k``, the graph and links of tick k,
    the agents' info and outboxes (None in a replay), trails, labels, the status line and the
    selected agent's readings when the tick hands them out (``StepResult.observations``)."""

    k: int
    world: World
    edges: np.ndarray
    delivered: Any = ()
    dropped: Any = ()
    info: list[dict[str, Any] | None] | None = None
    outbox: list[list[Any] | None] | None = None
    trails: np.ndarray | None = None
    labels: np.ndarray | None = None
    status: str = ""
    readings: dict[int, Any] = field(default_factory=dict)


class SceneView:
    """The viser scene of a scenario; :meth:`draw` updates it for one :class:`Frame`.

    ``phases``: per agent group, the phase names of its named composite (None: no phases), for
    the robots' name labels (swarm.viz.panel_text.phase_tables)."""

    def __init__(self, server: Any, scenario: Any, world: World, sensors: list[dict[str, Any]], opts: ViewOptions,
                 phases: Sequence[tuple[str, ...] | None] | None = None) -> None:
        self.server = server
        self.sc = scenario
        self.opts = opts
        self.size = robot_size(opts, scenario.world.bounds)
        self.groups = world.groups
        self.ids = world.ids
        self.n = world.n_agents
        self.points = self.n > POINTS_ABOVE
        self.rigs = [] if self.points else camera_rigs(sensors)
        self.colours = np.concatenate([np.tile(np.array(group_colour(gi), np.uint8), (g.count, 1))
                                       for gi, g in enumerate(self.groups)])
        groups = list(phases) if phases is not None else [None] * len(self.groups)
        self.phases = [groups[gi] for gi, g in enumerate(self.groups) for _ in range(g.count)]
        self.n_landmarks = len(world.landmarks)
        self.visible = {name: name not in opts.hide for name in LAYERS}
        self._last_labels: np.ndarray | None = None
        self._trail_shape: dict[int, tuple] = {}
        self._names: list[str] = list(self.ids)
        self._build(world)
        for name in opts.hide:
            self.layer[name].visible = False

    # -- static scene ----------------------------------------------------------------------
    def _build(self, world: World) -> None:
        s, sc, o, size = self.server.scene, self.sc, self.opts, self.size
        s.set_up_direction("+z")
        # no environment map: its loader keeps the canvas at 5% opacity until it decodes, which a
        # software-rendering browser may never finish; plain lights read better for flat colours
        s.configure_environment_map(None)
        s.configure_default_lights(True, cast_shadow=False)
        s.add_light_ambient("/lights/ambient", intensity=0.6)
        self.layer = {name: s.add_frame(f"/{name}", show_axes=False) for name in LAYERS}
        x0, x1, y0, y1 = sc.world.bounds
        w, h = x1 - x0, y1 - y0
        cell = 10 ** np.floor(np.log10(max(w, h) / 10)) if max(w, h) > 0 else 1.0
        s.add_grid("/world/floor", width=w, height=h, position=((x0 + x1) / 2, (y0 + y1) / 2, -0.002),
                   cell_size=cell / 2, section_size=cell, cell_color=(215, 215, 215), section_color=(170, 170, 170),
                   plane_opacity=0.0, shadow_opacity=0.0)
        self._planes(world)
        pts = world.landmarks.points
        if len(pts):
            self.landmarks = s.add_point_cloud("/features/points", np.asarray(pts, np.float32), LANDMARK_COLOUR,
                                               point_size=o.point_size, point_shape="circle", precision="float32")
        else:
            self.landmarks = None
        self._goals()
        poses = world.poses()
        q, p = wxyz(poses[:, :3, :3]), poses[:, :3, 3]
        self.bodies, self.frames, self.targets, self.trails, self.frustums = {}, {}, {}, {}, {}
        carried = [pl for pl in world.planes if pl.get("kind") == "carried_target"]
        for gi, g in enumerate(self.groups):
            sl = g.slice
            if self.points:  # one point per robot, one cloud per group; trails of every k-th robot
                self.bodies[gi] = s.add_point_cloud(f"/robots/bodies/{g.name}", p[sl].astype(np.float32), self.colours[sl],
                                                    point_size=0.6 * size, point_shape="circle", precision="float32")
                self.trails[gi] = self._segments(f"/trails/{g.name}", np.zeros((0, 2, 3)), self.colours[g.offset])
                continue
            v, f = body_mesh(g.body.kind, g.body.planar, size)
            self.bodies[gi] = s.add_batched_meshes_simple(
                f"/robots/bodies/{g.name}", v, f, q[sl], p[sl], batched_colors=self.colours[sl],
                side="double", flat_shading=True, lod="off", cast_shadow=False, receive_shadow=False)
            self.frames[gi] = s.add_batched_axes(f"/robots/frames/{g.name}", q[sl], p[sl],
                                                 axes_length=0.6 * size, axes_radius=0.04 * size)
            self.trails[gi] = self._segments(f"/trails/{g.name}", np.zeros((0, 2, 3)), self.colours[g.offset])
            for ti, pl in enumerate(c for c in carried if c.get("group") == g.name):
                tv, tf, is_disc = target_mesh(float(pl.get("radius", 0.1)), float(pl.get("height", 0.4)), float(pl.get("offset", -0.1)))
                bgr = pl.get("colour", (0, 0, 230))
                rgb = (int(bgr[2]), int(bgr[1]), int(bgr[0]))
                self.targets[(gi, ti, 0)] = s.add_batched_meshes_simple(
                    f"/robots/targets/{g.name}_{ti}/disc", tv, tf[is_disc], q[sl], p[sl], batched_colors=rgb,
                    side="double", flat_shading=True, lod="off", cast_shadow=False, receive_shadow=False)
                self.targets[(gi, ti, 1)] = s.add_batched_meshes_simple(
                    f"/robots/targets/{g.name}_{ti}/board", tv, tf[~is_disc], q[sl], p[sl], batched_colors=(250, 250, 250),
                    side="double", flat_shading=True, lod="off", cast_shadow=False, receive_shadow=False)
        self._name_at = p + self._name_lift()
        self.names = [] if self.points else [
            s.add_label(f"/names/{a}", a, position=tuple(self._name_at[i]), anchor="bottom-center")
            for i, a in enumerate(self.ids)]
        for ri, rig in enumerate(self.rigs):
            g = self.groups[rig.group]
            self.frustums[ri] = self._segments(f"/frustums/{g.name}/{rig.sensor}", np.zeros((0, 2, 3)),
                                               tuple(int(0.6 * c) for c in group_colour(rig.group)), thickness=1.5)
        self.graph = {state: self._segments(f"/graph/{state}", np.zeros((0, 2, 3)), col, thickness=2.0)
                      for state, col in EDGE_COLOURS.items()}
        self.marker = s.add_icosphere("/selected/marker", radius=0.25 * size, color=(255, 200, 0),
                                      position=(0, 0, 0), cast_shadow=False, receive_shadow=False)
        # a view from the south-west, above the scene
        c = np.array([(x0 + x1) / 2, (y0 + y1) / 2, 0.0])
        r = 0.55 * max(w, h, 2.0)
        zmax = float(np.max(p[:, 2])) if len(p) else 0.0
        self.home = (c + np.array([-0.35 * r, -0.8 * r, 0.7 * r + zmax]), c + np.array([0, 0, 0.3 * zmax]))
        self.server.initial_camera.up = (0.0, 0.0, 1.0)
        self.server.initial_camera.position = self.home[0]
        self.server.initial_camera.look_at = self.home[1]

    def _name_lift(self) -> np.ndarray:
        return np.array([0.0, 0.0, 0.9 * self.size])

    def _segments(self, name: str, seg: np.ndarray, colour: Any, thickness: float = 2.5):
        """Line segments of ``thickness`` screen pixels (readable at every zoom)."""
        kw = dict(thickness=thickness, thickness_units="screen")
        if len(seg) == 0:
            return self.server.scene.add_line_segments(name, np.zeros((1, 2, 3), np.float32), colour, visible=False, **kw)
        return self.server.scene.add_line_segments(name, seg.astype(np.float32), colour, **kw)

    def _set_segments(self, handle: Any, seg: np.ndarray, colours: Any = None) -> None:
        if len(seg) == 0:
            if handle.visible:
                handle.visible = False
            return
        if colours is not None:
            handle.colors = colours
        handle.points = seg.astype(np.float32)
        if not handle.visible:
            handle.visible = True

    def _planes(self, world: World) -> None:
        s = self.server.scene
        for i, pl in enumerate(world.planes):
            kind = pl.get("kind")
            if kind == "wall":
                (ax, ay), (bx, by) = pl["p0"], pl["p1"]
                z0, z1 = pl.get("z0", 0.0), pl.get("z0", 0.0) + pl.get("height", 2.5)
                v = np.array([[ax, ay, z0], [bx, by, z0], [bx, by, z1], [ax, ay, z1]])
                s.add_mesh_simple(f"/world/planes/{i}_wall", v, np.array([[0, 1, 2], [0, 2, 3]]), color=(205, 200, 190),
                                  opacity=0.18, side="double", cast_shadow=False, receive_shadow=False)
            elif kind == "box":
                v, f = box_mesh(pl["center"], pl.get("size", (1, 1, 1)))
                s.add_mesh_simple(f"/world/planes/{i}_box", v, f, color=(190, 170, 140), side="double", flat_shading=True)
            elif kind == "plane":
                c, u, w = (np.asarray(pl.get(k, d), float) for k, d in (("center", (0, 0, 0)), ("axis_u", (1, 0, 0)), ("axis_v", (0, 1, 0))))
                su, sv = pl.get("size", (1.0, 1.0))
                u, w = u / np.linalg.norm(u) * su / 2, w / np.linalg.norm(w) * sv / 2
                v = np.array([c - u - w, c + u - w, c + u + w, c - u + w])
                s.add_mesh_simple(f"/world/planes/{i}_plane", v, np.array([[0, 1, 2], [0, 2, 3]]), color=(180, 200, 220),
                                  opacity=0.6, side="double", cast_shadow=False, receive_shadow=False)

    def _goals(self) -> None:
        """The goal poses of each group, from the scenario's goal resolver (config.Goal)."""
        s, size = self.server.scene, self.size
        self.desired_formation: list[Any] = []  # handles of the desired formations drawn
        for gi, (g, grp) in enumerate(zip(self.sc.agents, self.groups)):
            poses = g.goal.group_poses() if g.goal is not None else []
            if poses:
                T = grp.body.pose(grp.body.initial_state(np.asarray(poses, dtype=float)))
                q, p = wxyz(T[:, :3, :3]), T[:, :3, 3]
                s.add_batched_axes(f"/goals/{g.group}/poses", q, p, axes_length=0.8 * size, axes_radius=0.02 * size)
                if len(T) <= 6:  # a long path of goal images is drawn as its poses and the line only
                    v, f = body_mesh(grp.body.kind, grp.body.planar, size)
                    s.add_batched_meshes_simple(f"/goals/{g.group}/bodies", v, f, q, p, batched_colors=group_colour(gi), opacity=0.3,
                                                side="double", lod="off", cast_shadow=False, receive_shadow=False)
                if g.goal.path and len(p) > 1:
                    s.add_line_segments(f"/goals/{g.group}/path", np.stack([p[:-1], p[1:]], 1).astype(np.float32),
                                        group_colour(gi), thickness=1.5, thickness_units="screen")
            self._desired_formation(g)
            if g.goal is not None and g.goal.reference is not None:  # the pose of the reference image (the UAV's F*)
                Tr = grp.body.pose(grp.body.initial_state(np.asarray([g.goal.reference], dtype=float)))
                s.add_batched_axes(f"/goals/{g.group}/reference", wxyz(Tr[:, :3, :3]), Tr[:, :3, 3],
                                   axes_length=1.2 * size, axes_radius=0.03 * size)

    def _desired_formation(self, g: Any) -> None:
        """The layout a formation camera's goal image shows (its sensor's ``goal_formation``), as
        ghost bodies of the robots' group with a dashed outline: the desired formation, up to the
        rigid motion the law leaves free."""
        for name, sensor in g.sensors.items():
            form = sensor.get("goal_formation") if isinstance(sensor, dict) else None
            target = next((i for i, h in enumerate(self.sc.agents) if h.group == sensor.get("group")), None) if form else None
            if target is None:
                continue
            grp = self.groups[target]
            f = np.asarray(form, dtype=float)
            T = grp.body.pose(grp.body.initial_state(f)) if grp.body.planar else None
            if T is None:
                continue
            q, p = wxyz(T[:, :3, :3]), T[:, :3, 3]
            v, fc = body_mesh(grp.body.kind, grp.body.planar, self.size)
            s = self.server.scene
            self.desired_formation.append(s.add_batched_meshes_simple(
                f"/goals/{g.group}/{name}/formation", v, fc, q, p, batched_colors=(90, 90, 90),
                opacity=0.25, side="double", lod="off", cast_shadow=False, receive_shadow=False))
            ring = np.vstack([p, p[:1]]).astype(np.float32)
            s.add_line_segments(f"/goals/{g.group}/{name}/formation_outline", np.stack([ring[:-1], ring[1:]], 1),
                                (90, 90, 90), thickness=1.0, thickness_units="screen")

    def _draw_names(self, pos: np.ndarray, info: list[dict[str, Any] | None] | None) -> None:
        """Move a robot's name when the robot has moved by 5% of its size since the name was
        placed (one message per label: most frames move few of them), and set its text when its
        phase changes."""
        if not self.names:
            return
        top = pos + self._name_lift()
        moved = np.flatnonzero(np.max(np.abs(top - self._name_at), axis=1) > 0.05 * self.size)
        for i in moved:
            self.names[i].position = top[i]
        self._name_at[moved] = top[moved]
        for i, h in enumerate(self.names):
            text = agent_label(self.ids[i], info[i] if info else None, self.phases[i])
            if text != self._names[i]:
                h.text = self._names[i] = text

    # -- per frame -------------------------------------------------------------------------
    def set_layer(self, name: str, on: bool) -> None:
        if name in self.layer and self.visible.get(name) != on:
            self.visible[name] = on
            self.layer[name].visible = on

    def home_camera(self) -> None:
        for c in self.server.get_clients().values():
            c.camera.position, c.camera.look_at = self.home

    def draw(self, fr: Frame, selected: int | None = None) -> None:
        """Update every moving node of a visible layer for ``fr``, in one atomic update."""
        world = fr.world
        if self.points:  # positions only: no meshes, frames or frustums to orient
            poses, pos, q = None, world.positions(), None
        else:
            poses = world.poses()
            pos = poses[:, :3, 3]
            q = wxyz(poses[:, :3, :3])
        on = self.visible
        with self.server.atomic():
            for gi, g in enumerate(self.groups):
                sl = g.slice
                if on["robots"] and self.points:
                    self.bodies[gi].points = pos[sl].astype(np.float32)
                elif on["robots"]:
                    for h in (self.bodies[gi], self.frames[gi], *(h for key, h in self.targets.items() if key[0] == gi)):
                        h.batched_positions = pos[sl]
                        h.batched_wxyzs = q[sl]
                if on["trails"] and fr.trails is not None:
                    if self.points:
                        sl = slice(g.offset, g.offset + g.count, -(-g.count // TRAILS_MAX))
                    hist = thin(fr.trails[:, sl], self.opts.trail_points)
                    seg, col = trail_segments(hist + np.array([0.0, 0.0, 0.01]), self.colours[sl])
                    same = self._trail_shape.get(gi) == seg.shape
                    self._set_segments(self.trails[gi], seg, None if same else col)
                    self._trail_shape[gi] = seg.shape
            if on["names"]:
                self._draw_names(pos, fr.info)
            if on["frustums"]:
                for ri, rig in enumerate(self.rigs):
                    g = self.groups[rig.group]
                    Tb = poses[g.slice]
                    T = np.concatenate([Tb @ Tc for Tc in rig.T_body_camera])
                    self._set_segments(self.frustums[ri], frustum_segments(T, rig.K, rig.size, self.opts.frustum_depth))
            if on["graph"]:
                if self.points:
                    states = thinned_edge_states(fr.edges, fr.delivered, fr.dropped, EDGES_MAX)
                else:
                    states = edge_states(fr.edges, fr.delivered, fr.dropped)
                for state, pairs in states.items():
                    self._set_segments(self.graph[state], pair_segments(pos, pairs, 0.3 * self.size))
            if self.landmarks is not None and fr.labels is not None and on["features"]:
                if self._last_labels is None or not np.array_equal(fr.labels, self._last_labels):
                    self.landmarks.colors = label_colours(fr.labels)
                    self._last_labels = np.array(fr.labels)
            if selected is not None and 0 <= selected < self.n and on["selected"]:
                self.marker.position = pos[selected] + np.array([0.0, 0.0, 0.6 * self.size])
