"""Figures of seed 001 (sec. V) for ``uav_adaptive`` runs: fig. 2 (3D path and the desired
circle), fig. 3 (image trajectories of the five points and their desired circles), fig. 4/5
(rho_hat and b_hat over time with the true values)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from swarm.runtime.runlog import RunData
from swarm.viz.colours import distinct
from swarm.viz.plots import agent_colours, figure_for, pyplot, run_config, runs, save


def _uav_groups(run: RunData) -> list[tuple[dict, dict]]:
    metas = {g["name"]: g for g in run.meta["groups"]}
    return [(g, metas[g["group"]]) for g in run_config(run)["agents"] if runs(g, "uav_adaptive")]


@figure_for("uav_adaptive")
def uav_figures(run: RunData, out: Path) -> list[Path]:
    plt = pyplot()
    paths = []
    t = run["t"]
    colour = agent_colours(run)
    cfg_all = run_config(run)
    for cfg, meta in _uav_groups(run):
        s = run.states(meta["name"])
        path = np.asarray(cfg["goal"]["path"], float)  # pose 0: F*, poses 1..: the desired path
        pts = [p for blk in cfg_all["world"]["landmarks"] for p in blk.get("points", [])]
        b_true = float(path[0, 2] - (np.mean(np.asarray(pts)[:, 2]) if pts else 0.0))  # b = d*
        a = np.linspace(0, 2 * np.pi, 200)
        centre = path[1:, :3].mean(axis=0)
        radius = float(np.mean(np.linalg.norm(path[1:, :2] - centre[:2], axis=1)))

        fig = plt.figure(figsize=(6.5, 5.5))
        ax = fig.add_subplot(projection="3d")
        for j in range(meta["count"]):
            aid = f"{meta['name']}_{j}"
            ax.plot(s[:, j, 0], s[:, j, 1], s[:, j, 2], lw=1.2, color=colour[aid], label=aid)
            ax.scatter(*s[0, j, :3], marker="o", s=20, color=colour[aid])
        ax.plot(centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a), np.full_like(a, centre[2]),
                "k--", lw=1, label="desired circle")
        if pts:
            P = np.asarray(pts)
            ax.scatter(P[:, 0], P[:, 1], P[:, 2], c="r", s=12, label="target points")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_zlabel("z [m]")
        ax.set_title(f"{run.meta['name']}: position of the UAV (fig. 2; o start)")
        ax.legend(loc="upper left", fontsize=7)
        paths.append(save(fig, out / f"uav_path3d_{meta['name']}.png"))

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
            ax.set_title(f"{run.meta['name']}: image points (solid, o start) and desired points (dashed) (fig. 3)")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
            paths.append(save(fig, out / f"uav_image_{meta['name']}.png"))

        if "info_rho_hat" in run.arrays:
            fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
            c_rho, c_b = distinct(2)
            for c in cols:
                axes[0].plot(t, run["info_rho_hat"][:, c], "--", color=c_rho, label="rho_hat" if c == cols[0] else None)
                axes[1].plot(t, run["info_b_hat"][:, c], color=c_b, label="b_hat" if c == cols[0] else None)
            axes[0].axhline(1.0 / b_true, color="k", lw=0.8, label=f"true rho = {1.0 / b_true:.3g} 1/m")
            axes[1].axhline(b_true, color="k", lw=0.8, label=f"true b = {b_true:.3g} m")
            for ax, name in zip(axes, ("rho = 1/b [1/m]", "b = d* [m]")):
                ax.set_ylabel(name)
                ax.grid(alpha=0.3)
                ax.legend(fontsize=8)
            axes[1].set_xlabel("t [s]")
            axes[0].set_title(f"{run.meta['name']}: adaptive estimates (fig. 4/5)")
            paths.append(save(fig, out / f"uav_estimates_{meta['name']}.png"))
    return paths
