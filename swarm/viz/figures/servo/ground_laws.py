"""Figures of the ground-robot servo laws (epipolar, homography, epipoles + homography, 1D TT),
like the deck's: the law's visual quantities with their desired trajectories, the velocities, the
path to the goal and the controller's mode, with the switching times marked."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from swarm.runtime.runlog import RunData
from swarm.viz.colours import distinct
from swarm.viz.figures.servo.common import behaviour_groups, figures_for, mark_switches, switch_times
from swarm.viz.plots import goal_pose, pyplot, save

# visual quantities per law: (panel title, y label with unit, [(info key, desired key or None, label)])
PANELS: dict[str, list[tuple[str, str, list[tuple[str, str | None, str]]]]] = {
    "servo_epipolar": [
        ("epipoles (current / target)", "epipole x [px]", [("e23", "e23_d", "e_23"), ("e32", "e32_d", "e_32")]),
        ("initial-view epipoles (step 2)", "epipole x [px]", [("e12", "e12_d", "e_12"), ("e13", None, "e_13")]),
    ],
    "servo_homography": [
        ("h13", "h13 [px]", [("h13", "h13_d", "h13")]),
        ("h33, h11", "h33, h11 [-]", [("h33", "h33_d", "h33"), ("h11", None, "h11")]),
    ],
    "servo_epipole_homography": [
        ("epipoles", "epipole x [px]", [("e23", "e23_d", "e_23"), ("e32", "e32_d", "e_32")]),
        ("homography", "h13 / 100 [px]; h33, delta [-]", [("h13", "h13_d", "h13 / 100"), ("h33", "h33_d", "h33"),
                                                          ("delta", None, "delta")]),
    ],
    "servo_trifocal": [
        ("outputs xi1, xi2", "xi [-]", [("xi1", "xi1_d", "xi1"), ("xi2", "xi2_d", "xi2")]),
        ("tensor elements (normalised; T121 = 1 with normalise: T121)", "T_ijk [-]",
         [(f"T{i}{j}{k}", None, f"T{i}{j}{k}") for i in (1, 2) for j in (1, 2) for k in (1, 2) if (i, j, k) != (1, 2, 1)]),
    ],
}
SCALE = {("servo_epipole_homography", "h13"): 0.01, ("servo_epipole_homography", "h13_d"): 0.01}


@figures_for(*PANELS)
def servo_figure(run: RunData, out: Path, behaviour: str) -> list[Path]:
    from agents.servo.modes import MODE_NAMES

    plt = pyplot()
    paths = []
    t = run["t"]
    for gcfg, g in behaviour_groups(run, behaviour)[1]:
        for j in range(g["count"]):
            i = g["offset"] + j
            fig, axes = plt.subplots(2, 3, figsize=(15, 7.5))
            key = lambda k: run.arrays.get(f"info_{k}")  # noqa: E731
            mode = key("mode")
            sw = switch_times(t, mode[:, i]) if mode is not None else np.zeros(0)
            n_series = sum(len(series) for _, _, series in PANELS[behaviour])
            colours = iter(distinct(n_series + 4))  # the panels' series, then path, v, w, mode
            for ax, (title, ylabel, series) in zip(axes[0, :2], PANELS[behaviour]):
                drawn = 0
                for k, kd, label in series:
                    a = key(k)
                    c = next(colours)
                    if a is None or not np.isfinite(a[:, i]).any():
                        continue  # not measured in this run (e.g. a later step of the law)
                    drawn += 1
                    s = SCALE.get((behaviour, k), 1.0)
                    ax.plot(t, a[:, i] * s, lw=1.2, label=label, color=c)
                    if kd is not None and key(kd) is not None:
                        ax.plot(t, key(kd)[:, i] * SCALE.get((behaviour, kd), 1.0), "--", color=c, lw=0.9)
                ax.set_title(title + ("  (dashed: desired)" if drawn else ": not reached in this run"))
                ax.set_ylabel(ylabel)
                if drawn:
                    ax.legend(fontsize=7, ncol=2)
            c_path, c_v, c_w, c_mode = (next(colours) for _ in range(4))
            ax = axes[0, 2]
            s = run.states(g["name"])[:, j]
            ax.plot(s[:, 0], s[:, 1], "-", color=c_path, lw=1.2, label="path")
            ax.plot(s[0, 0], s[0, 1], "o", color=c_path, ms=5, label="start")
            goal = goal_pose(gcfg, j)
            if goal:
                ax.plot(goal[0], goal[1], "r*", ms=12, label="goal")
                L = 0.3
                ax.arrow(goal[0], goal[1], L * np.cos(goal[2]), L * np.sin(goal[2]), color="r", width=0.01)
            step = max(1, len(s) // 15)
            ax.quiver(s[::step, 0], s[::step, 1], np.cos(s[::step, 2]), np.sin(s[::step, 2]), scale=25, width=0.004, color=c_path)
            ax.set_aspect("equal", adjustable="datalim")
            ax.set_title("path (arrows: heading)")
            ax.set_xlabel("x [m] (east)")
            ax.set_ylabel("y [m] (north)")
            ax.legend(fontsize=7)
            act = run[f"action_{g['name']}"][:, j]
            axes[1, 0].plot(t, act[:, 0], color=c_v, label="v")
            axes[1, 0].set_title("linear velocity")
            axes[1, 0].set_ylabel("v [m/s]")
            axes[1, 1].plot(t, act[:, 1], color=c_w, label="w")
            axes[1, 1].set_title("angular velocity")
            axes[1, 1].set_ylabel("w [rad/s]")
            ax = axes[1, 2]
            if mode is not None:
                ax.step(t, mode[:, i], where="post", color=c_mode)
                used = sorted({int(m) for m in mode[:, i] if np.isfinite(m)})
                ax.set_yticks(used, [MODE_NAMES.get(m, str(m)) for m in used], fontsize=7)
            ax.set_title("controller mode")
            ax.set_ylabel("mode (named)")
            for a in axes[1, :2].tolist() + axes[0, :2].tolist() + [axes[1, 2]]:
                mark_switches(a, sw, color="grey")
                a.set_xlabel("t [s]")
                a.grid(alpha=0.3)
            axes[0, 2].grid(alpha=0.3)
            fig.suptitle(f"{run.meta['name']}: {behaviour}, {run.meta['ids'][i]} (dotted: switches)")
            fig.tight_layout()
            paths.append(save(fig, out / f"{behaviour}_{run.meta['ids'][i]}.png", dpi=100))
    return paths
