"""Figures of the FoV-constrained homography laws (servo_fov_3step, servo_fov_5step), like the
slides' plots: the paths coloured by step, the homography entries with their subgoals, the
velocities and the image trajectories of the target points, with the step switches marked."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from swarm.runtime.runlog import RunData
from swarm.viz.colours import distinct
from swarm.viz.figures.servo.common import figures_for, first_group, image_tracks, mark_steps, plane_targets, save_as
from swarm.viz.info_units import info_unit
from swarm.viz.plots import agent_colours, goal_pose, params_of, pyplot, unit_label


@figures_for("servo_fov_3step", "servo_fov_5step")
def fov_figures(run: RunData, out: Path, behaviour: str) -> list[Path]:
    plt = pyplot()
    name, off, cnt, cfg, gcfg = first_group(run, behaviour)
    t, s, a = run["t"], run.states(name), run[f"action_{name}"]
    step_colour = distinct(5)
    colour = agent_colours(run)
    ids = run.meta["ids"]
    paths = []
    fig, ax = plt.subplots(figsize=(6, 5))
    plane_targets(ax, cfg)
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
    paths.append(save_as(fig, out, f"{behaviour}_paths.png"))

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
            mark_steps(ax, t, run["info_step"][:, i], c)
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
    paths.append(save_as(fig, out, f"{behaviour}_homography.png"))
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
    return save_as(fig, out, f"{behaviour}_image.png")

