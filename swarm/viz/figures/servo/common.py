"""What the servo figures share (ground_laws, fov, visual_memory, six_dof in this package).

* :func:`figures_for`: one figure function registered for several behaviours, called with the
  behaviour's name (instead of one ``@figure_for`` wrapper per behaviour).
* :func:`behaviour_groups`: the run's agent groups that run a behaviour, with their config.
* :func:`switch_times` / :func:`mark_switches`: the instants where a logged mode (law step, key
  image, controller mode) changes, drawn as dotted vertical lines.
* :func:`image_tracks`: image-plane trajectories of the tracked points inside the image border.
* :func:`first_group`, :func:`mark_steps`, :func:`plane_targets`, :func:`save_as`: the first group
  running a behaviour, a law's step switches, the planar targets in a top view, a figure saved by name.

No ``@figure_for`` here: discovery imports this module and finds nothing to register.
"""

from __future__ import annotations

from functools import partial
from pathlib import Path
from typing import Callable

import numpy as np

from swarm.runtime.runlog import RunData
from swarm.viz.plots import figure_for, run_config, runs, save


def figures_for(*behaviours: str) -> Callable:
    """Register ``fn(run, out, behaviour)`` as the figure function of each behaviour."""

    def deco(fn: Callable[[RunData, Path, str], list[Path]]) -> Callable[[RunData, Path, str], list[Path]]:
        for b in behaviours:
            figure_for(b)(partial(fn, behaviour=b))
        return fn

    return deco


def behaviour_groups(run: RunData, behaviour: str) -> tuple[dict, list[tuple[dict, dict]]]:
    """(the run's config, [(group config, meta group {name, offset, count, ...})]) of the
    groups that run ``behaviour`` (alone or as a layer), in the config's order."""
    cfg = run_config(run)
    return cfg, [(g, m) for g, m in zip(cfg["agents"], run.meta["groups"]) if runs(g, behaviour)]


def switch_times(t: np.ndarray, mode: np.ndarray, after_nan: bool = True) -> np.ndarray:
    """Times t[i] where ``mode`` changes (NaN counts as a value of its own); ``after_nan=False``
    leaves out the changes from NaN (the first logged value after the initial row)."""
    m = np.nan_to_num(mode, nan=-1.0)
    idx = np.flatnonzero(np.diff(m) != 0) + 1
    if not after_nan:
        idx = idx[m[idx - 1] >= 0]
    return t[idx]


def mark_switches(ax, times: np.ndarray, **style) -> None:
    """Dotted vertical lines at ``times`` (matplotlib ``axvline`` style on top of the default)."""
    for ts in times:
        ax.axvline(ts, **{"lw": 0.6, "ls": ":", **style})


def image_tracks(ax, tr: np.ndarray, cam: dict, lw: float = 0.6, margin: float = 40, colour="tab:blue") -> None:
    """Trajectories ``tr`` (n, points, 2) in pixels, NaN where unseen, in ``colour``: o the first
    sighting, x the last, the image border ``cam`` (width, height) as a frame, v axis down."""
    from matplotlib.patches import Rectangle

    for f in range(tr.shape[1]):
        ax.plot(tr[:, f, 0], tr[:, f, 1], "-", lw=lw, color=colour)
        ok = np.flatnonzero(np.isfinite(tr[:, f, 0]))
        if len(ok):
            ax.plot(*tr[ok[0], f], "o", ms=2.5, color="tab:gray")
            ax.plot(*tr[ok[-1], f], "x", ms=4, color="tab:red")
    ax.add_patch(Rectangle((0, 0), cam["width"], cam["height"], fill=False, color="k"))
    ax.set_xlim(-margin, cam["width"] + margin)
    ax.set_ylim(cam["height"] + margin, -margin)
    ax.set_aspect("equal")
    ax.set_xlabel("u [px] (right)")
    ax.set_ylabel("v [px] (down)")


def first_group(run: RunData, behaviour: str) -> tuple[str, int, int, dict, dict]:
    """(group name, offset, count, run config, group config) of the first group running it."""
    cfg, groups = behaviour_groups(run, behaviour)
    if not groups:
        raise KeyError(behaviour)
    gcfg, m = groups[0]
    return m["name"], m["offset"], m["count"], cfg, gcfg


def mark_steps(ax, t: np.ndarray, step: np.ndarray, colour="k") -> None:
    """Vertical lines where the law's step (or key index) changes (not from the initial NaN)."""
    mark_switches(ax, switch_times(t, step, after_nan=False), color=colour, alpha=0.7)


def plane_targets(ax, cfg: dict) -> None:
    first = True
    for lm in cfg["world"]["landmarks"]:
        if lm["kind"] == "plane":
            o, u = np.asarray(lm["origin"]), np.asarray(lm["u_axis"], float)
            e = o + u / np.linalg.norm(u) * lm["size"][0]
            ax.plot([o[0], e[0]], [o[1], e[1]], "-", color="0.3", lw=4, label="target plane" if first else None)
            first = False


def save_as(fig, out: Path, name: str) -> Path:
    return save(fig, out / name)
