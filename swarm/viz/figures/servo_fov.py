"""Figures of the servo_b laws, like the slides' plots: the path, the law's visual quantities
(homography entries and subgoals, epipoles and image error, image-point trajectories, Lyapunov
value), the velocities, with the switching instants as vertical lines."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from swarm.runtime.runlog import RunData
from swarm.viz.colours import distinct
from swarm.viz.figures._servo import behaviour_groups, figures_for, image_tracks, mark_switches, switch_times
from swarm.viz.info_units import info_unit
from swarm.viz.plots import agent_colours, goal_pose, params_of, pyplot, save, unit_label


def _group(run: RunData, behaviour: str) -> tuple[str, int, int, dict, dict]:
    """(group name, offset, count, run config, group config) of the first group running it."""
    cfg, groups = behaviour_groups(run, behaviour)
    if not groups:
        raise KeyError(behaviour)
    gcfg, m = groups[0]
    return m["name"], m["offset"], m["count"], cfg, gcfg


def _switches(ax, t: np.ndarray, step: np.ndarray, colour="k") -> None:
    """Vertical lines where the law's step (or key index) changes (not from the initial NaN)."""
    mark_switches(ax, switch_times(t, step, after_nan=False), color=colour, alpha=0.7)


def _plane_targets(ax, cfg: dict) -> None:
    first = True
    for lm in cfg["world"]["landmarks"]:
        if lm["kind"] == "plane":
            o, u = np.asarray(lm["origin"]), np.asarray(lm["u_axis"], float)
            e = o + u / np.linalg.norm(u) * lm["size"][0]
            ax.plot([o[0], e[0]], [o[1], e[1]], "-", color="0.3", lw=4, label="target plane" if first else None)
            first = False


def _save(fig, out: Path, name: str) -> Path:
    return save(fig, out / name)


@figures_for("servo_fov_3step", "servo_fov_5step")
def _fov(run: RunData, out: Path, behaviour: str) -> list[Path]:
    plt = pyplot()
    name, off, cnt, cfg, gcfg = _group(run, behaviour)
    t, s, a = run["t"], run.states(name), run[f"action_{name}"]
    step_colour = distinct(5)
    colour = agent_colours(run)
    ids = run.meta["ids"]
    paths = []
    fig, ax = plt.subplots(figsize=(6, 5))
    _plane_targets(ax, cfg)
    shown: set[int] = set()
    for j in range(cnt):
        step = run["info_step"][:, off + j]
        for k in range(1, 6):
            m = step == k
            if m.any():
                ax.plot(s[m, j, 0], s[m, j, 1], ".", ms=1.5, color=step_colour[k - 1], label=None if k in shown else f"step {k}")
                shown.add(k)
        ax.plot(s[0, j, 0], s[0, j, 1], "^", color="k", ms=7)
        ax.annotate(f"{j}", s[0, j, :2], textcoords="offset points", xytext=(4, 4))
    goals = np.asarray([goal_pose(gcfg, j) for j in range(cnt)], float)
    ax.plot(goals[:, 0], goals[:, 1], "*", color="gold", ms=14, mec="k", ls="none", label="goal")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m] (east)")
    ax.set_ylabel("y [m] (north)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    ax.set_title(f"{behaviour}: paths (colour = step), initial positions ^")
    paths.append(_save(fig, out, f"{behaviour}_paths.png"))

    fig, axes = plt.subplots(3, 2, figsize=(11, 8), sharex=True)
    for j in range(cnt):
        i = off + j
        c = colour[ids[i]]
        for ax, key in zip(axes.flat[:4], ("h11", "h13", "h31", "h33")):
            ax.plot(t, run[f"info_{key}"][:, i], color=c, lw=1, label=ids[i])
            ax.set_ylabel(unit_label(key, info_unit(key, [behaviour])))
        if "info_h13_goal" in run.arrays:
            axes[0, 1].plot(t, run["info_h13_goal"][:, i], "--", color=c, lw=0.8)
            axes[1, 1].plot(t, run["info_h33_goal"][:, i], "--", color=c, lw=0.8)
        axes[2, 0].plot(t, a[:, j, 0], color=c, lw=1, label=ids[i])
        axes[2, 1].plot(t, a[:, j, 1], color=c, lw=1, label=ids[i])
        for ax in axes.flat:
            _switches(ax, t, run["info_step"][:, i], c)
    if "info_h13_goal" in run.arrays:
        axes[0, 1].set_title("h13 (dashed: subgoal h13^G)", fontsize=9)
        axes[1, 1].set_title("h33 (dashed: subgoal h33^G)", fontsize=9)
    axes[2, 0].set_ylabel("v [m/s]")
    axes[2, 1].set_ylabel("w [rad/s]")
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    axes[2, 0].set_xlabel("t [s]")
    axes[2, 1].set_xlabel("t [s]")
    fig.suptitle(f"{behaviour}: homography entries and velocities (dotted: step switches)")
    paths.append(_save(fig, out, f"{behaviour}_homography.png"))
    paths.append(_image_tracks(run, out, behaviour, off, cnt, gcfg))
    return paths


def _image_tracks(run: RunData, out: Path, behaviour: str, off: int, cnt: int, gcfg: dict) -> Path:
    plt = pyplot()
    cam = gcfg["sensors"][params_of(gcfg, behaviour).get("camera", "camera")]
    uv = run["info_uv"]
    fig, axes = plt.subplots(1, cnt, figsize=(4.2 * cnt, 3.4), squeeze=False)
    for j in range(cnt):
        ax = axes[0, j]
        image_tracks(ax, uv[:, off + j], cam)
        ax.set_title(f"{run.meta['ids'][off + j]}: target points in the image", fontsize=9)
    fig.suptitle(f"{behaviour}: image trajectories (o start, x end; frame = image border)")
    return _save(fig, out, f"{behaviour}_image.png")


@figures_for("visual_memory_nav")
def fig_visual_memory(run: RunData, out: Path, behaviour: str) -> list[Path]:
    plt = pyplot()
    name, off, cnt, cfg, gcfg = _group(run, behaviour)
    keys = np.asarray(gcfg["goal"]["path"], float)
    t, s, a = run["t"], run.states(name), run[f"action_{name}"]
    fig, ax = plt.subplots(figsize=(6, 6))
    ax.plot(keys[:, 0], keys[:, 1], "s--", color="tab:gray", ms=5, lw=0.8, label="taught route (key poses)")
    ax.quiver(keys[:, 0], keys[:, 1], np.cos(keys[:, 2]), np.sin(keys[:, 2]), color="tab:gray", scale=25, width=0.004)
    for j in range(cnt):
        ax.plot(s[:, j, 0], s[:, j, 1], "-", color="tab:blue", lw=1.2, label="autonomous run" if j == 0 else None)
        ax.plot(s[0, j, 0], s[0, j, 1], "^", color="k")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_xlabel("x [m] (east)")
    ax.set_ylabel("y [m] (north)")
    ax.set_title("visual_memory_nav: route and path (^ start)")
    p1 = _save(fig, out, "visual_memory_nav_paths.png")

    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    c = dict(zip(("e_c", "e_c_d", "eps", "v", "w", "w_bar"), distinct(6)))
    for j in range(cnt):
        i = off + j
        first = j == 0
        axes[0].plot(t, run["info_e_c"][:, i], lw=1, color=c["e_c"], label="e_c (current epipole)" if first else None)
        axes[0].plot(t, run["info_e_c_d"][:, i], "--", lw=1, color=c["e_c_d"], label="e_c^d (desired)" if first else None)
        axes[1].plot(t, run["info_eps"][:, i], lw=1, color=c["eps"], label="eps" if first else None)
        axes[2].plot(t, a[:, j, 0], lw=1, color=c["v"], label="v" if first else None)
        axes[3].plot(t, a[:, j, 1], lw=1, color=c["w"], label="w" if first else None)
        axes[3].plot(t, run["info_w_bar"][:, i], ":", lw=1, color=c["w_bar"], label="w_bar (nominal)" if first else None)
        for ax in axes:
            _switches(ax, t, run["info_key"][:, i])
    axes[0].set_ylabel("epipole x [px]")
    axes[0].legend(fontsize=7)
    axes[1].set_ylabel("image error eps [px]")
    axes[2].set_ylabel("v [m/s]")
    axes[3].set_ylabel("w [rad/s]")
    axes[3].legend(fontsize=7)
    axes[3].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle("visual_memory_nav: epipole, image error and velocities (dotted: key image switches)")
    return [p1, _save(fig, out, "visual_memory_nav_epipoles.png")]


@figures_for("ibvs", "pbvs")
def _six_dof(run: RunData, out: Path, behaviour: str) -> list[Path]:
    plt = pyplot()
    name, off, cnt, cfg, gcfg = _group(run, behaviour)
    t, s = run["t"], run.states(name)
    col = distinct(9)  # path, V, six twist components, image tracks
    fig = plt.figure(figsize=(12, 7))
    ax3 = fig.add_subplot(2, 2, 1, projection="3d")
    for j in range(cnt):
        ax3.plot(s[:, j, 0], s[:, j, 1], s[:, j, 2], lw=1.2, color=col[0], label="camera path" if j == 0 else None)
        ax3.scatter(*s[0, j, :3], marker="^", color="k", label="start" if j == 0 else None)
    g = goal_pose(gcfg, 0)
    ax3.scatter(g[0], g[1], g[2], marker="*", s=80, color="gold", edgecolor="k", label="goal")
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel("z [m]")
    ax3.legend(fontsize=7)
    ax3.set_title("camera path (^ start, * goal)", fontsize=9)
    axV = fig.add_subplot(2, 2, 2)
    for j in range(cnt):
        axV.semilogy(t, np.maximum(run["info_V"][:, off + j], 1e-16), lw=1, color=col[1])
    axV.set_ylabel(unit_label("Lyapunov V = |e|^2 / 2", info_unit("V", [behaviour])))
    axV.set_xlabel("t [s]")
    axV.grid(alpha=0.3)
    axT = fig.add_subplot(2, 2, 4)
    tw = run["info_twist"][:, off]
    for k, lab in enumerate(("vx [m/s]", "vy [m/s]", "vz [m/s]", "wx [rad/s]", "wy [rad/s]", "wz [rad/s]")):
        axT.plot(t, tw[:, k], lw=1, ls="-" if k < 3 else "--", color=col[2 + k], label=lab)
    axT.legend(fontsize=7, ncol=2)
    axT.set_xlabel("t [s]")
    axT.set_ylabel("camera twist [m/s, rad/s]")
    axT.grid(alpha=0.3)
    axI = fig.add_subplot(2, 2, 3)
    cam = gcfg["sensors"][params_of(gcfg, behaviour).get("camera", "camera")]
    image_tracks(axI, run["info_uv"][:, off], cam, lw=0.7, colour=col[8])
    axI.set_title("image trajectories of the target points (o start, x end)", fontsize=9)
    fig.suptitle(f"{run.meta['name']}: {behaviour} (path, Lyapunov value, image points, twist)")
    return [_save(fig, out, f"{behaviour}_servo.png")]
