"""Figures of a stereo leader/follower run, after 003_15bc755234cb4f6e.txt figs. 20-23 / 29-32:
distance and its error, the angle phi, the control actions, and the trajectories."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from swarm.runtime.runlog import RunData
from swarm.viz.colours import distinct
from swarm.viz.plots import agent_colours, figure_for, params_of, pyplot, run_config, runs, save

ESTIMATE, TRUTH, V, W, LEAD = distinct(5)


def _follower(run: RunData) -> tuple[int, float, str]:
    offset = 0
    for g in run_config(run)["agents"]:
        if runs(g, "stereo_follower"):
            p = params_of(g, "stereo_follower")
            ctrl = (f"{p.get('controller', 'lyapunov')}, {p.get('variant', 'project')} variant: "
                    f"feed-forward {p.get('feedforward')}, {p.get('centre')} centres")
            return offset, float(p.get("d_d", 0.5)), ctrl
        offset += int(g.get("count", 1))
    raise ValueError("no stereo_follower group in the run")


def _col(run: RunData, key: str, i: int) -> np.ndarray | None:
    a = run.arrays.get(key)
    return None if a is None else np.asarray(a)[:, i]


@figure_for("stereo_follower")
def stereo_follow_figures(run: RunData, out: Path) -> list[Path]:
    """stereo_follow.png: d (stereo and true) with d_d, d - d_d, phi, (v, w) and the leader
    feed-forward L_d; and the paths."""
    plt = pyplot()
    i, d_d, ctrl = _follower(run)
    t = np.asarray(run["t"])  # world time after each step: the truth metrics
    t_img = t - float(run.meta["dt"])  # the follower's estimates are from the images before the step
    fig, ax = plt.subplots(4, 1, figsize=(8, 10), sharex=True)
    d_est = _col(run, "info_d", i)  # in every panel: the stereo estimate and the truth, in the same two colours
    if d_est is not None:
        ax[0].plot(t_img, d_est, ".", ms=2, color=ESTIMATE, label="stereo estimate")
    if "metric_stereo_follow_distance" in run.arrays:
        ax[0].plot(t, run["metric_stereo_follow_distance"], lw=1, color=TRUTH, label="true")
        ax[1].plot(t, 1000 * run["metric_stereo_follow_distance_error"], lw=1, color=TRUTH, label="true")
    if d_est is not None:
        ax[1].plot(t_img, 1000 * (d_est - d_d), ".", ms=2, color=ESTIMATE, label="stereo estimate")
    ax[0].axhline(d_d, color="k", ls="--", lw=0.8, label="d_d")
    ax[0].set_ylabel("d [m]")
    ax[1].set_ylabel("d - d_d [mm]")
    phi = _col(run, "info_phi_deg", i)
    if phi is not None:
        ax[2].plot(t_img, phi, ".", ms=2, color=ESTIMATE, label="stereo estimate")
    if "metric_stereo_follow_angle" in run.arrays:
        ax[2].plot(t, run["metric_stereo_follow_angle"], lw=1, color=TRUTH, label="true")
    ax[2].set_ylabel("phi [deg] (> 0 right)")
    for key, lab, scale, colour in (("info_v", "v [mm/s]", 1000.0, V), ("info_w", "w [deg/s]", 180.0 / np.pi, W),
                                    ("info_lead_d", "feed-forward L_d [mm/s]", 1000.0, LEAD)):
        c = _col(run, key, i)
        if c is not None:
            ax[3].step(t_img, scale * c, where="post", lw=1, color=colour, label=lab)
    ax[3].set_ylabel("control [mm/s, deg/s]")
    ax[3].set_xlabel("t [s]")
    found = _col(run, "info_found", i)
    if found is not None:
        lost = t_img[np.asarray(found) < 0.5]
        for a in ax:
            for tl in lost:
                a.axvline(tl, color="r", alpha=0.15, lw=1)
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=7, loc="best")
    ax[0].set_title(f"{run.meta['name']} ({ctrl}): red lines = target lost")
    p1 = save(fig, out / "stereo_follow.png", dpi=100)

    fig, ax = plt.subplots(figsize=(6, 6))
    colour = agent_colours(run)
    for g in run.meta["groups"]:
        s = run.states(g["name"])
        c = colour[f"{g['name']}_0"]
        ax.plot(s[:, 0, 0], s[:, 0, 1], lw=1, color=c, label=g["name"])
        ax.plot(s[0, 0, 0], s[0, 0, 1], "o", ms=4, color=c)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m] (east)")
    ax.set_ylabel("y [m] (north)")
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title(f"{run.meta['name']}: trajectories of the leader and the follower (o start)")
    p2 = save(fig, out / "stereo_follow_paths.png", dpi=100)
    return [p1, p2]
