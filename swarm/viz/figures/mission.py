"""The mission on one page (scenarios/mission.yaml): the three stages' errors against time with
the team's phase shaded, and each robot's phase.

Panels: association precision and recall (rendered depth as truth), heading spread, formation
shape and orientation errors, then the phase of every robot (0 associate, 1 align, 2 form). The
shading is the phase most robots are in at each step.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from swarm.runtime.runlog import RunData
from swarm.viz.colours import distinct
from swarm.viz.plots import figure_for, legend_outside, pyplot, run_config, save

PHASES = ("associate", "align", "form")
SHADE = ("#f2e6c9", "#d9e8f5", "#dcefd9")


def _mission_group(run: RunData) -> dict | None:
    names = {g["group"] for g in run_config(run)["agents"] if g["behaviour"] == "mission_robot"}
    return next((m for m in run.meta["groups"] if m["name"] in names), None)


def _shade(ax, t: np.ndarray, team: np.ndarray) -> None:
    """Background spans of the team's phase (NaN: no decision yet)."""
    ok = np.isfinite(team)
    if not ok.any():
        return
    ph = np.where(ok, team, -1).astype(int)
    edges = np.flatnonzero(np.diff(ph)) + 1
    for a, b in zip(np.r_[0, edges], np.r_[edges, len(ph)]):
        if ph[a] >= 0:
            ax.axvspan(t[a], t[min(b, len(t) - 1)], color=SHADE[ph[a]], lw=0, zorder=0)


@figure_for("mission_robot")
def mission_figure(run: RunData, out: Path) -> list[Path]:
    meta = _mission_group(run)
    if meta is None or "info_phase" not in run.arrays:
        return []
    plt = pyplot()
    t = run["t"]
    cols = slice(meta["offset"], meta["offset"] + meta["count"])
    phase = np.asarray(run["info_phase"][:, cols], float)
    team = np.full(len(t), np.nan)
    seen = np.isfinite(phase).any(axis=1)
    team[seen] = np.round(np.nanmedian(phase[seen], axis=1))

    def series(name: str) -> np.ndarray | None:
        key = f"metric_{name}"
        return np.asarray(run[key], float) if key in run.arrays else None

    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    c = distinct(5 + meta["count"])  # one colour per series of the page: five errors, then the robots
    panels = [
        (axes[0], [("assoc_precision_3d", "precision", c[0]), ("assoc_recall_3d", "recall", c[1])], "association [-]",
         "1. association against the rendered depth"),
        (axes[1], [("heading_spread", "heading spread", c[2])], "spread [deg]", "2. attitude consensus"),
        (axes[2], [("formation_shape_error", "shape error [%]", c[3]), ("formation_orientation_error", "orientation error [deg]", c[4])],
         "error [% | deg]", "3. formation under the flying camera"),
    ]
    for ax, lines, ylabel, title in panels:
        _shade(ax, t, team)
        for name, label, colour in lines:
            y = series(name)
            if y is not None:
                ax.plot(t, y, color=colour, lw=1.2, label=label)
        ax.set_ylabel(ylabel)
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
        if len(lines) > 1:
            ax.legend(fontsize=7, loc="upper right")
    if series("heading_spread") is not None and np.nanmax(series("heading_spread")) > 0:
        axes[1].set_yscale("symlog", linthresh=1.0)
    ax = axes[3]
    _shade(ax, t, team)
    for j in range(meta["count"]):
        aid = f"{meta['name']}_{j}"
        ax.step(t, phase[:, j] + 0.04 * (j - meta["count"] / 2), where="post", color=c[5 + j], lw=1.0, label=aid)
    ax.set_yticks(range(len(PHASES)), PHASES)
    ax.set_ylabel("phase")
    ax.set_xlabel("t [s]")
    ax.set_title("phase of each robot (shaded: the team's)", fontsize=9)
    legend_outside(ax)
    fig.suptitle(f"{run.meta['name']}: associate, align, form")
    return [save(fig, out / "mission.png")]
