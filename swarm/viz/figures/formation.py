"""Figures of the flying-camera formation (000_591438af36df7527.txt, last "Multi robot control with
flying camera (H)" slide): top view of the paths with the desired formation aligned on the final
positions, v and w of every robot over time, and the homography entries over time."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from swarm.metrics.formation import rigid_align_2d
from swarm.runtime.runlog import RunData
from swarm.viz.colours import distinct
from swarm.viz.plots import agent_colours, figure_for, legend_outside, pyplot, run_config, runs, save


def _formation(run: RunData) -> tuple[str, np.ndarray, str | None]:
    cfg = run_config(run)
    cam = None
    for g in cfg["agents"]:
        if runs(g, "flying_camera_formation"):
            cam = g["group"]
        for s in g["sensors"].values():
            if s.get("kind") == "formation_markers" and s.get("goal_formation"):
                group, form = s["group"], np.asarray(s["goal_formation"], float)
    return group, form, cam


def _arrow(ax, pose, colour, length=0.12, **kw):
    ax.arrow(pose[0], pose[1], length * np.cos(pose[2]), length * np.sin(pose[2]), color=colour,
             head_width=0.05, length_includes_head=True, **kw)


@figure_for("flying_camera_formation")
def formation_figures(run: RunData, out: Path) -> list[Path]:
    plt = pyplot()
    group, form, cam = _formation(run)
    s = run.states(group)
    n = min(len(form), s.shape[1])
    t = run["t"]
    colour = agent_colours(run)
    paths = []

    fig, ax = plt.subplots(figsize=(6.5, 6.5))
    for j in range(n):
        c = colour[f"{group}_{j}"]
        moved = np.ptp(s[:, j, :2], axis=0).max() > 1e-9  # a robot that has not moved yet: its start names it
        ax.plot(s[:, j, 0], s[:, j, 1], color=c, lw=1.2, label=f"{group}_{j}" if moved else None)
        ax.plot(s[0, j, 0], s[0, j, 1], "o", color=c, ms=4, label=None if moved else f"{group}_{j}")
        _arrow(ax, s[-1, j], c)
    R, tr, ang = rigid_align_2d(form[:n, :2], s[-1, :n, :2])
    fa = form[:n, :2] @ R.T + tr
    ax.plot(*np.vstack([fa, fa[:1]]).T, "k--", lw=0.8, label="desired formation (rigidly aligned)")
    for j in range(n):
        _arrow(ax, (*fa[j], form[j, 2] + ang), "k", length=0.1, alpha=0.5)
    if cam is not None:  # the camera over the ground: its track when it moves, its position always
        c = run.states(cam)[:, 0, :2]
        moved = np.ptp(c, axis=0).max() > 1e-6
        if moved:
            ax.plot(c[:, 0], c[:, 1], color="0.4", lw=1.5, ls=":", label="camera (ground track)")
        ax.plot(c[-1, 0], c[-1, 1], "s", color="0.4", ms=7, mfc="none", ls="none",
                label="camera (ground position, end)" if moved else "camera (ground position)")
    ax.set_xlabel("x [m] (east)")
    ax.set_ylabel("y [m] (north)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    legend_outside(ax)
    ax.set_title(f"{run.meta['name']}: top view, robot paths (o start, arrow end)")
    paths.append(save(fig, out / "formation_top_view.png"))

    a = run[f"action_{group}"]
    fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    for j in range(n):
        aid = f"{group}_{j}"
        axes[0].plot(t, a[:, j, 0], color=colour[aid], lw=1, label=aid)
        axes[1].plot(t, a[:, j, 1], color=colour[aid], lw=1, label=aid)
    axes[0].set_ylabel("v [m/s]")
    axes[1].set_ylabel("w [rad/s]")
    axes[1].set_xlabel("t [s]")
    axes[0].set_title(f"{run.meta['name']}: linear and angular velocity of each robot")
    legend_outside(axes[0])
    for x in axes:
        x.grid(alpha=0.3)
    paths.append(save(fig, out / "formation_velocities.png"))

    if "info_H" in run.arrays and cam is not None:
        off = next(g["offset"] for g in run.meta["groups"] if g["name"] == cam)
        H = run["info_H"][:, off]
        col = iter(distinct(8))
        fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
        for idx, name in ((0, "h11"), (1, "h12"), (3, "h21"), (4, "h22")):
            axes[0].plot(t, H[:, idx], label=name, color=next(col))
        for idx, name in ((2, "h13"), (5, "h23")):
            axes[1].plot(t, H[:, idx], label=name, color=next(col))
        axes[2].plot(t, run["info_s"][:, off], label="s", color=next(col))
        axes[2].plot(t, 1.0 + run["info_residual"][:, off], label="1 + fit residual", color=next(col))
        axes[2].axhline(1.0, color="k", lw=0.5)
        axes[0].set_title(f"{run.meta['name']}: homography entries (p' = H p, current -> desired image)")
        axes[0].set_ylabel("rotation and scale [-]")
        axes[1].set_ylabel("translation [-] (image plane)")
        axes[2].set_ylabel("scale, fit [-]")
        for x in axes:
            x.grid(alpha=0.3)
            x.legend(fontsize=7, loc="best")
        axes[2].set_xlabel("t [s]")
        paths.append(save(fig, out / "formation_homography.png"))
    return paths
