"""Metrics of single-robot visual servoing, from the ground truth the framework keeps.

* Goal errors: ``servo_mean_*`` (mean over the agents whose group has a ``goal.pose`` or
  ``goal.poses``), ``servo_worst_*`` and ``final_*_6dof`` (worst over every agent with a goal;
  the goal of a ``goal.path`` is its last key pose), and ``servo_settled_time``.
* The route: ``servo_route_deviation`` (distance to the taught polyline of ``goal.path``).
* The law's switching: ``servo_switches``, ``servo_last_switch`` (from ``Decision.info["mode"]``,
  see agents/servo/switching.py) and ``servo_law_step`` (``info["step"]`` or ``info["key"]``).
* The image: ``fov_violations``, ``fov_min_margin`` and ``lyapunov_increase`` (``info["V"]``).
"""

from __future__ import annotations

import numpy as np

from swarm.metrics import MetricContext, metric
from swarm.world.so3 import rpy_to_R, wrap


def goal_errors(ctx: MetricContext) -> tuple[np.ndarray, np.ndarray]:
    """(position errors m, absolute heading errors rad) of every agent with a goal pose."""
    pos, head = [], []
    for gcfg, g, x in zip(ctx.scenario.agents, ctx.world.groups, ctx.world.states):
        if gcfg.goal is None or not g.body.planar:
            continue
        if gcfg.goal.kind not in ("pose", "poses"):  # a path is a route, not a goal pose
            continue
        goals = [gcfg.goal.final_pose(j) for j in range(g.count)]
        G = np.asarray(goals, dtype=float)
        pos.append(np.hypot(x[:, 0] - G[:, 0], x[:, 1] - G[:, 1]))
        d = x[:, 2] - G[:, 2]
        head.append(np.abs(np.arctan2(np.sin(d), np.cos(d))))
    if not pos:
        return np.zeros(0), np.zeros(0)
    return np.concatenate(pos), np.concatenate(head)


@metric("servo_mean_position_error", unit="m", doc="mean distance of the robots to their goal positions")
def servo_mean_position_error(ctx: MetricContext) -> float:
    p, _ = goal_errors(ctx)
    return float(p.mean()) if len(p) else float("nan")


@metric("servo_mean_heading_error", unit="deg", doc="mean absolute heading error to the goal poses")
def servo_mean_heading_error(ctx: MetricContext) -> float:
    _, h = goal_errors(ctx)
    return float(np.degrees(h.mean())) if len(h) else float("nan")


def _mode_changes(ctx: MetricContext) -> tuple[int, float]:
    """(switch count, time of the last switch) so far, over every agent that reports a mode."""
    st = ctx.scratch.setdefault("servo_modes", {"last": {}, "count": 0, "t": float("nan"), "k": None})
    if st["k"] != ctx.k:
        st["k"] = ctx.k
        t_now = float(ctx.world.t) - float(ctx.scenario.sim.dt)  # the decision's time
        for i, d in enumerate(ctx.decisions):
            if d is None or "mode" not in d.info:
                continue
            m = float(d.info["mode"])
            prev = st["last"].get(i)
            if prev is not None and m != prev:
                st["count"] += 1
                st["t"] = t_now
            st["last"][i] = m
    return st["count"], st["t"]


@metric("servo_switches", unit="", doc="number of controller switches so far (all robots)")
def servo_switches(ctx: MetricContext) -> float:
    return float(_mode_changes(ctx)[0])


@metric("servo_last_switch", unit="s", doc="time of the latest controller switch (NaN: none yet)")
def servo_last_switch(ctx: MetricContext) -> float:
    return float(_mode_changes(ctx)[1])


def _goals(ctx: MetricContext):
    """(group, agent index, state row, goal pose) for every agent with a goal."""
    for gcfg, g, x in zip(ctx.scenario.agents, ctx.world.groups, ctx.world.states):
        goal = gcfg.goal
        if goal is None:
            continue
        for j in range(g.count):
            pose = goal.final_pose(j)
            if pose is not None:
                yield gcfg, g, g.offset + j, x[j], np.asarray(pose, float)


def _worst(values: list[float]) -> float:
    return float(max(values)) if values else float("nan")


@metric("final_pose_error_6dof", unit="m", doc="distance from a free camera to its goal position")
def final_pose_error_6dof(ctx: MetricContext) -> float:
    return _worst([float(np.linalg.norm(x[0:3] - p[0:3])) for _, g, _, x, p in _goals(ctx) if g.body.kind == "free_camera"])


@metric("final_rotation_error_6dof", unit="deg", doc="rotation angle from a free camera's attitude to its goal attitude")
def final_rotation_error_6dof(ctx: MetricContext) -> float:
    out = []
    for _, g, _, x, p in _goals(ctx):
        if g.body.kind != "free_camera":
            continue
        R = x[3:12].reshape(3, 3)
        Rg = rpy_to_R(p[3:6])
        c = np.clip((np.trace(Rg.T @ R) - 1.0) / 2.0, -1.0, 1.0)
        out.append(float(np.degrees(np.arccos(c))))
    return _worst(out)


@metric("servo_worst_position_error", unit="m", doc="largest planar distance of a ground robot to its goal (last key pose)")
def servo_worst_position_error(ctx: MetricContext) -> float:
    return _worst([float(np.hypot(*(x[0:2] - p[0:2]))) for _, g, _, x, p in _goals(ctx) if g.body.planar])


@metric("servo_worst_heading_error", unit="deg", doc="largest absolute heading error of a ground robot at its goal (last key pose)")
def servo_worst_heading_error(ctx: MetricContext) -> float:
    return _worst([float(np.degrees(abs(wrap(x[2] - p[2])))) for _, g, _, x, p in _goals(ctx) if g.body.planar])


def _camera_name(gcfg) -> str | None:
    name = gcfg.params.get("camera", "camera")
    return name if name in gcfg.sensors else None


@metric("fov_violations", unit="", doc="target features outside the image (or behind the camera) at this step")
def fov_violations(ctx: MetricContext) -> float:
    """Landmarks of the world (the target) that the agent's camera does not show. The camera's
    truth lists the ids it shows; ``max_range`` is not used by these scenarios."""
    total = len(ctx.world.landmarks)
    worst = 0
    for gcfg, g, i, _, _ in _goals(ctx):
        cam = _camera_name(gcfg)
        if cam is None or not ctx.truths or cam not in ctx.truths[i]:
            continue
        worst = max(worst, total - len(np.unique(ctx.truths[i][cam]["ids"])))
    return float(worst)


@metric("fov_min_margin", unit="px", doc="smallest distance of a target feature's true projection to the image border")
def fov_min_margin(ctx: MetricContext) -> float:
    from swarm.sensing.pinhole import intrinsics, project

    out = []
    pts = ctx.world.landmarks.points
    for gcfg, g, i, _, _ in _goals(ctx):
        cam = _camera_name(gcfg)
        if cam is None or not ctx.truths or cam not in ctx.truths[i] or not len(pts):
            continue
        s = gcfg.sensors[cam]
        K = intrinsics(s["fx"], s["fy"], s["u0"], s["v0"], s["skew"])
        uv, z = project(ctx.truths[i][cam]["T_world_camera"][None], K, pts)
        m = np.minimum.reduce([uv[0, :, 0], s["width"] - uv[0, :, 0], uv[0, :, 1], s["height"] - uv[0, :, 1]])
        m = np.where(z[0] > 0, m, -1e3)
        out.append(float(m.min()))
    return float(min(out)) if out else float("nan")


@metric("lyapunov_increase", unit="", doc="increase of the law's Lyapunov value V (info V) since the previous step, 0 if it fell")
def lyapunov_increase(ctx: MetricContext) -> float:
    """Compared only while the set of matched features keeps its size (V sums over them)."""
    prev = ctx.scratch.setdefault("servo_V", {})
    worst = 0.0
    for i, d in enumerate(ctx.decisions):
        if d is None or "V" not in d.info:
            continue
        V, n = float(d.info["V"]), d.info.get("matches")
        if i in prev and prev[i][1] == n:
            worst = max(worst, V - prev[i][0])
        prev[i] = (V, n)
    return worst


@metric("servo_law_step", unit="", doc="the switched law's current step (FoV laws) or key image index (visual memory)")
def servo_law_step(ctx: MetricContext) -> float:
    vals = [float(d.info[k]) for d in ctx.decisions if d is not None for k in ("step", "key") if k in d.info]
    return max(vals) if vals else float("nan")


@metric("servo_settled_time", unit="s", doc="time since which every robot stays within 2 cm and 1 deg of its goal (NaN before)")
def servo_settled_time(ctx: MetricContext) -> float:
    ok = True
    any_goal = False
    for _, g, _, x, p in _goals(ctx):
        any_goal = True
        if g.body.planar:
            ok &= bool(np.hypot(*(x[0:2] - p[0:2])) < 0.02 and abs(wrap(x[2] - p[2])) < np.radians(1.0))
        elif g.body.kind == "free_camera":
            R, Rg = x[3:12].reshape(3, 3), rpy_to_R(p[3:6])
            ang = np.arccos(np.clip((np.trace(Rg.T @ R) - 1.0) / 2.0, -1.0, 1.0))
            ok &= bool(np.linalg.norm(x[0:3] - p[0:3]) < 0.02 and ang < np.radians(1.0))
    if not any_goal:
        return float("nan")
    if not ok:
        ctx.scratch["servo_settled_since"] = float("nan")
    elif np.isnan(ctx.scratch.get("servo_settled_since", float("nan"))):
        ctx.scratch["servo_settled_since"] = float(ctx.world.t)
    return ctx.scratch["servo_settled_since"]


@metric("servo_route_deviation", unit="m", doc="distance from a ground robot to the taught route (polyline of goal.path)")
def servo_route_deviation(ctx: MetricContext) -> float:
    out = []
    for gcfg, g, x in zip(ctx.scenario.agents, ctx.world.groups, ctx.world.states):
        if gcfg.goal is None or not gcfg.goal.path or not g.body.planar:
            continue
        P = np.asarray(gcfg.goal.path, float)[:, :2]
        a, b = P[:-1], P[1:]
        ab = b - a
        for q in x[:, :2]:
            s = np.clip(np.einsum("ij,ij->i", q - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12), 0, 1)
            out.append(float(np.min(np.linalg.norm(a + s[:, None] * ab - q, axis=1))))
    return _worst(out)
