"""Figures of seed 001 (sec. V) for ``uav_adaptive`` runs: fig. 2 (3D path and the desired
path), fig. 3 (image trajectories of the five points and their desired ones), fig. 4/5 (rho_hat
and b_hat over time with the true values).

The desired path and the true rho = 1/d*, b = d* are those of the metrics (swarm/metrics/uav.py,
``UavReference``): F* is the scenario's ``goal.reference``, the target plane its landmarks.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from swarm import config
from swarm.metrics.uav import UavReference, uav_groups
from swarm.runtime.runlog import RunData
from swarm.viz.colours import distinct
from swarm.viz.plots import agent_colours, figure_for, pyplot, run_config, save


def references(run: RunData) -> list[tuple[dict, UavReference, np.ndarray]]:
    """(meta group, UavReference, target points) of every uav_adaptive group of a run, from its
    resolved config (the world built as the run built it)."""
    from swarm.runtime.tick import build_world

    sc = config.validate(run_config(run))
    points = build_world(sc).landmarks.points
    metas = {g["name"]: g for g in run.meta["groups"]}
    return [(metas[g.group], UavReference(g, points), points) for _, g in uav_groups(sc)]


def path_figure(plt, s: np.ndarray, meta: dict, ref: UavReference, points: np.ndarray,
                colour: dict | None = None, title: str = "uav"):
    """Fig. 2: the UAVs' positions and one period of the desired path."""
    fig = plt.figure(figsize=(6.5, 5.5))
    ax = fig.add_subplot(projection="3d")
    for j in range(meta["count"]):
        aid = f"{meta['name']}_{j}"
        ax.plot(s[:, j, 0], s[:, j, 1], s[:, j, 2], lw=1.2, color=(colour or {}).get(aid), label=aid)
        ax.scatter(*s[0, j, :3], marker="o", s=20, color=(colour or {}).get(aid))
    want = np.stack([ref.position(t) for t in np.linspace(0.0, ref.period, 200)])
    ax.plot(want[:, 0], want[:, 1], want[:, 2], "k--", lw=1, label="desired path")
    if len(points):
        ax.scatter(points[:, 0], points[:, 1], points[:, 2], c="r", s=12, label="target points")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(f"{title}: position of the UAV (fig. 2; o start)")
    ax.legend(loc="upper left", fontsize=7)
    return fig


def estimates_figure(plt, t: np.ndarray, rho_hat: np.ndarray, b_hat: np.ndarray, ref: UavReference,
                     title: str = "uav"):
    """Fig. 4/5: rho_hat and b_hat (columns: agents) with the true rho = 1/d* and b = d*."""
    fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    c_rho, c_b = distinct(2)
    for c in range(rho_hat.shape[1]):
        axes[0].plot(t, rho_hat[:, c], "--", color=c_rho, label="rho_hat" if c == 0 else None)
        axes[1].plot(t, b_hat[:, c], color=c_b, label="b_hat" if c == 0 else None)
    axes[0].axhline(ref.rho, color="k", lw=0.8, label=f"true rho = {ref.rho:.4g} 1/m")
    axes[1].axhline(ref.b, color="k", lw=0.8, label=f"true b = {ref.b:.4g} m")
    for ax, name in zip(axes, ("rho = 1/b [1/m]", "b = d* [m]")):
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[1].set_xlabel("t [s]")
    axes[0].set_title(f"{title}: adaptive estimates (fig. 4/5)")
    return fig


@figure_for("uav_adaptive")
def uav_figures(run: RunData, out: Path) -> list[Path]:
    plt = pyplot()
    paths = []
    t = run["t"]
    colour, title = agent_colours(run), run.meta["name"]
    for meta, ref, points in references(run):
        figs = [("uav_path3d", path_figure(plt, run.states(meta["name"]), meta, ref, points, colour, title))]
        cols = [meta["offset"] + j for j in range(meta["count"])]
        if "info_uv" in run.arrays:
            uv, uvd = run["info_uv"][:, cols[0]], run["info_uv_desired"][:, cols[0]]
            fig, ax = plt.subplots(figsize=(6.5, 5))
            point_colour = distinct(uv.shape[1])
            for i in range(uv.shape[1]):
                ax.plot(uv[:, i, 0], uv[:, i, 1], color=point_colour[i], lw=0.8, label=f"point {i + 1}")
                seen = np.flatnonzero(np.isfinite(uv[:, i, 0]))  # row 0 is the initial state: no image yet
                if len(seen):
                    ax.plot(uv[seen[0], i, 0], uv[seen[0], i, 1], "o", color=point_colour[i], ms=4)
                ax.plot(uvd[:, i, 0], uvd[:, i, 1], "--", color=point_colour[i], lw=0.8, alpha=0.7)
            ax.invert_yaxis()
            ax.set_aspect("equal", adjustable="datalim")
            ax.set_xlabel("u [px] (right)")
            ax.set_ylabel("v [px] (down)")
            ax.set_title(f"{title}: image points (solid, o start) and desired points (dashed) (fig. 3)")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
            figs.append(("uav_image", fig))
        if "info_rho_hat" in run.arrays:
            figs.append(("uav_estimates", estimates_figure(plt, t, run["info_rho_hat"][:, cols], run["info_b_hat"][:, cols], ref, title)))
        for name, fig in figs:
            paths.append(save(fig, out / f"{name}_{meta['name']}.png"))
    return paths
