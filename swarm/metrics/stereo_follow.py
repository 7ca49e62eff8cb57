"""Ground-truth metrics of the stereo leader/follower (003_15bc755234cb4f6e.txt, section VII).

The follower is the first robot of the first group running ``stereo_follower``; the leader is the
first robot of the group carrying the ``carried_target`` plane. The true target centre is taken
into the follower's rig frame (midway between the cameras, OpenCV axes: the frame of eq. 26) and
reduced to the paper's d (eq. 27) and phi (eq. 28, > 0 to the right), exactly as the follower
does from pixels, so estimate and truth are comparable.

Metrics after the step (the closed loop's state): ``stereo_follow_distance`` (m),
``stereo_follow_distance_error`` (d - d_d, m), ``stereo_follow_angle`` (deg).
``stereo_follow_estimate_error`` (m) is the follower's stereo estimate of d minus the true d at
the time of its images (the world before the step: planar bodies integrate exactly for a
constant action, so the world is stepped back by -dt with the applied actions; NaN when the
target was not found).

:func:`closed_on_truth` runs the follower's own control (agents.multi.stereo_follower
.FollowControl: law, variant, leader tracker) on the true target centre instead of pixels: what
the law does apart from the stereo perception (tests and benchmarks/bench_stereo_follow.py).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from swarm.metrics import MetricContext, metric
from swarm.sensing.sensors import Mount

__all__ = ["closed_on_truth", "rig_geometry", "target_in_rig", "true_d_phi"]


def rig_geometry(sc: Any, world: Any) -> dict[str, Any]:
    """Indices of the follower and leader groups, the target's placement, the rig's mount and d_d."""
    fol = next((g for g in sc.agents if g.runs("stereo_follower")), None)
    if fol is None:
        raise ValueError("stereo_follow metrics: no agent group runs stereo_follower")
    target = next((p for p in sc.world.planes if p.get("kind") == "carried_target"), None)
    if target is None:
        raise ValueError("stereo_follow metrics: world.planes has no carried_target")
    sensor = fol.sensors[fol.params.get("sensor", "stereo")]
    mount = sensor.get("mount", {})
    T_body_mid = Mount(look=mount.get("look", "forward"), position=tuple(mount.get("position", (0, 0, 0))),
                       rpy=tuple(mount.get("rpy", (0, 0, 0)))).transform()
    names = [g.name for g in world.groups]
    return {
        "follower": names.index(fol.group), "leader": names.index(target["group"]),
        "height": float(target["height"]), "offset": float(target["offset"]),
        "T_body_mid": T_body_mid, "d_d": float(fol.params.get("d_d", 0.5)),
    }


def _geometry(ctx: MetricContext) -> dict[str, Any]:
    geo = ctx.scratch.get("stereo_follow")
    if geo is None:
        geo = ctx.scratch["stereo_follow"] = rig_geometry(ctx.scenario, ctx.world)
    return geo


def target_in_rig(states: tuple[np.ndarray, ...], world: Any, geo: dict[str, Any]) -> np.ndarray:
    """The leader's target centre (3,) in the follower's rig mid frame (OpenCV axes)."""
    gl, gf = world.groups[geo["leader"]], world.groups[geo["follower"]]
    Tl = gl.body.pose(states[geo["leader"]][:1])[0]
    Tf = gf.body.pose(states[geo["follower"]][:1])[0] @ geo["T_body_mid"]
    c = Tl[:3, 3] + geo["offset"] * Tl[:3, 0] + np.array([0.0, 0.0, geo["height"]])
    return Tf[:3, :3].T @ (c - Tf[:3, 3])


def true_d_phi(p_mid: np.ndarray) -> tuple[float, float]:
    """eqs. (27)-(28) on a true point: d (m), phi (rad, > 0 to the right)."""
    return float(math.hypot(p_mid[0], p_mid[2])), float(math.atan2(p_mid[0], p_mid[2]))


def closed_on_truth(sc: Any) -> dict[str, np.ndarray]:
    """The scenario's leader schedule and the follower's FollowControl fed with the true target
    centre each period (no images; the fix's covariance as the stereo rig would give it). Rows
    per step: t after the step, true d (m) and phi (rad) after it, the command (v, w), the lead
    terms (L_d, L_phi)."""
    import msgspec

    from agents.multi.leader_tracker import rectified_covariance
    from agents.multi.stereo_follower import FollowControl, StereoFix, StereoFollowerParams, wheel_speeds
    from agents.multi.stereo_leader import StereoLeaderParams, leader_command
    from swarm.runtime.tick import build_world  # here: the tick imports the metrics

    world = build_world(sc)
    geo = rig_geometry(sc, world)
    gi = next(i for i, g in enumerate(sc.agents) if g.behaviour == "stereo_follower")
    li = next(i for i, g in enumerate(sc.agents) if g.behaviour == "stereo_leader")
    fp = msgspec.convert(sc.agents[gi].params, StereoFollowerParams)
    lp = msgspec.convert(sc.agents[li].params, StereoLeaderParams)
    body, rig = sc.agents[gi].body, sc.agents[gi].sensors[fp.sensor]
    control = FollowControl(fp, sc.sim.dt)
    rows = []
    for k in range(sc.sim.steps):
        p = target_in_rig(world.states, world, geo)
        d, phi = true_d_phi(p)
        cov = rectified_covariance(p, float(rig["fx"]), float(rig["baseline"]), fp.sigma_px)
        v, w, lead = control.command(StereoFix(True, p, d, phi, "", 0.0, cov))
        actions = [np.zeros(2)] * len(sc.agents)
        actions[li] = np.array(leader_command(k * sc.sim.dt, lp.segments))
        actions[gi] = np.array(wheel_speeds(v, w, body["wheel_radius"], body["axle_length"])
                               if body["kind"] == "diffdrive" else (v, w))
        world = world.step(actions, sc.sim.dt, sc.sim.substeps)
        rows.append(((k + 1) * sc.sim.dt, *true_d_phi(target_in_rig(world.states, world, geo)), v, w, *lead))
    a = np.array(rows)
    return {key: a[:, i] for i, key in enumerate(("t", "d", "phi", "v", "w", "lead_d", "lead_phi"))}


def _now(ctx: MetricContext) -> tuple[float, float]:
    geo = _geometry(ctx)
    hit = ctx.scratch.get("stereo_follow_now")
    if hit is None or hit[0] != ctx.k:
        hit = (ctx.k, true_d_phi(target_in_rig(ctx.world.states, ctx.world, geo)))
        ctx.scratch["stereo_follow_now"] = hit
    return hit[1]


def _before_step(ctx: MetricContext) -> tuple[float, float]:
    """True (d, phi) when the follower's images were taken (the world stepped back by dt)."""
    geo = _geometry(ctx)
    w, dt = ctx.world, ctx.scenario.sim.dt
    states = tuple(g.body.step(x, u, -dt) for g, x, u in zip(w.groups, w.states, w.last_actions))
    return true_d_phi(target_in_rig(states, w, geo))


@metric("stereo_follow_distance", unit="m", doc="true follower-target distance d (003 eq. 27)")
def stereo_follow_distance(ctx: MetricContext) -> float:
    return _now(ctx)[0]


@metric("stereo_follow_distance_error", unit="m", doc="true d - d_d")
def stereo_follow_distance_error(ctx: MetricContext) -> float:
    return _now(ctx)[0] - _geometry(ctx)["d_d"]


@metric("stereo_follow_angle", unit="deg", doc="true deviation phi (003 eq. 28, > 0 right)")
def stereo_follow_angle(ctx: MetricContext) -> float:
    return math.degrees(_now(ctx)[1])


@metric("stereo_follow_estimate_error", unit="m", doc="stereo estimate of d minus the true d at image time")
def stereo_follow_estimate_error(ctx: MetricContext) -> float:
    geo = _geometry(ctx)
    i = ctx.world.groups[geo["follower"]].offset
    dec = ctx.decisions[i]
    if dec is None:
        return math.nan
    est = float(dec.info.get("d", math.nan))
    if not math.isfinite(est):
        return math.nan
    return est - _before_step(ctx)[0]
