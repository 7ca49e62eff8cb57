"""Figures of the association behaviours.

``map_merging``: the merged map held by the anchor robot after 5 and after 20 localization
iterations, in the common (anchor) frame, over the true landmarks and robot positions (the
slides' "merged map after 5 iterations / after 20 iterations", 000_591438af36df7527.txt).
``data_association``: per robot over time, the protocol phase (0 discover .. 3 done; a robot
that meets a neighbour later drops back when the new links change its components), its
association peers and its features with a final label.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from swarm.runtime.runlog import RunData
from swarm.viz.plots import agent_colours, figure_for, legend_outside, params_of, pyplot, run_config, runs, save


def _truth_in_anchor(run: RunData, anchor: int, k_row: int) -> tuple[np.ndarray, np.ndarray]:
    from swarm.config import validate
    from swarm.runtime.tick import build_world

    world = build_world(validate(run_config(run)))
    g = run.meta["groups"][0]["name"]
    P = run.states(g)[k_row]
    a = P[anchor]
    c, s = np.cos(a[2]), np.sin(a[2])
    Rt = np.array([[c, s], [-s, c]])
    robots = (P[:, :2] - a[:2]) @ Rt.T
    lm = (world.landmarks.points[:, :2] - a[:2]) @ Rt.T
    return robots, lm


@figure_for("map_merging")
def merged_map_figure(run: RunData, out: Path, iterations: tuple[int, ...] = (5, 20)) -> list[Path]:
    gcfg = next(g for g in run_config(run)["agents"] if runs(g, "map_merging"))
    anchor = int(params_of(gcfg, "map_merging").get("anchor", 0))
    it = run["info_mm_iter"][:, anchor]
    plt = pyplot()
    fig, axes = plt.subplots(1, len(iterations), figsize=(6 * len(iterations), 5.5), squeeze=False)
    for ax, n in zip(axes[0], iterations):
        rows = np.flatnonzero(it == n)
        if not len(rows):
            ax.set_title(f"no iteration {n} in this run")
            continue
        r = int(rows[0])
        robots, lm = _truth_in_anchor(run, anchor, r)
        pts = run["info_mm_map"][r, anchor]
        poses = run["info_mm_pose"][r]
        informed = run["info_mm_informed"][r] > 0
        ax.plot(lm[:, 0], lm[:, 1], "+", color="0.6", ms=5, label="true landmarks")
        ok = ~np.isnan(pts[:, 0])
        ax.plot(pts[ok, 0], pts[ok, 1], "o", mfc="none", color="tab:blue", ms=5, label="merged map")
        ax.plot(robots[:, 0], robots[:, 1], "ks", ms=6, label="true robots")
        ax.plot(poses[informed, 0], poses[informed, 1], "r^", ms=7, label="estimated robots")
        ax.set_title(f"({'ab'[list(iterations).index(n)]}) merged map after {n} iterations ({ok.sum()} landmarks)")
        ax.set_xlabel("x [m] (anchor frame)")
        ax.set_ylabel("y [m] (anchor frame)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    fig.suptitle(f"{run.meta['name']}: the anchor robot's merged map")
    return [save(fig, out / "merged_map.png")]


@figure_for("data_association")
def association_phases(run: RunData, out: Path) -> list[Path]:
    plt = pyplot()
    t = run["t"]
    colour = agent_colours(run)
    groups = {g["group"] for g in run_config(run)["agents"] if runs(g, "data_association")}
    mine = [i for i, aid in enumerate(run.meta["ids"]) if aid.rsplit("_", 1)[0] in groups]
    prefix = "info_" if "info_peers" in run.arrays else "info_data_association_"  # alone, or a layer
    fig, axes = plt.subplots(3, 1, figsize=(7, 6.5), sharex=True)
    for key, ax in ((prefix + "phase", axes[0]), (prefix + "peers", axes[1]), (prefix + "final", axes[2])):
        a = run[key]
        for i in mine:
            aid = run.meta["ids"][i]
            if np.isfinite(a[:, i]).any():
                ax.plot(t, a[:, i], lw=0.8, color=colour[aid], label=aid)
    axes[0].set_ylabel("phase [-] (0 discover .. 3 done)")
    axes[1].set_ylabel("association peers [-]")
    axes[2].set_ylabel("features with a final label [-]")
    axes[2].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    legend_outside(axes[0])
    fig.suptitle(f"{run.meta['name']}: association protocol per robot")
    return [save(fig, out / "association_phases.png")]
