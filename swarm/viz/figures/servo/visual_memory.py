"""Figures of long-term navigation from a visual memory (visual_memory_nav): the taught route and
the autonomous path, the current and desired epipoles, the image error and the velocities, with
the key-image switches marked."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from swarm.runtime.runlog import RunData
from swarm.viz.colours import distinct
from swarm.viz.figures.servo.common import figures_for, first_group, mark_steps, save_as
from swarm.viz.plots import pyplot


@figures_for("visual_memory_nav")
def visual_memory_figures(run: RunData, out: Path, behaviour: str) -> list[Path]:
    plt = pyplot()
    name, off, cnt, cfg, gcfg = first_group(run, behaviour)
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
    p1 = save_as(fig, out, "visual_memory_nav_paths.png")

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
            mark_steps(ax, t, run["info_key"][:, i])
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
    return [p1, save_as(fig, out, "visual_memory_nav_epipoles.png")]

