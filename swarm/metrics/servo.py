"""Metrics of single-robot visual servoing: the mean pose error against the scenario's goal pose
(``servo_mean_*``; the worst one and the time within bounds are in servo_fov.py: ``servo_worst_*``,
``servo_settled_time``), and the law's switching (from ``Decision.info["mode"]``, see
agents/servo/_ground.py).

Errors are averaged over every agent of the groups that have a ``goal.pose`` (or ``goal.poses``).
"""

from __future__ import annotations

import numpy as np

from swarm.metrics import MetricContext, metric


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
