"""``swarm plot RUN``: PNG figures of a run log (matplotlib, headless).

Every run gets the common figures: top view of the paths (with the goals), the metrics over
time, each logged scalar ``info`` quantity over time (8 panels a page), the communication graph
over time (edges and dropped links) and, for flying bodies, their height. A behaviour adds its own figures (the slides' plots of its
visual quantities) with ``@figure_for("behaviour_name")`` in a module of ``swarm/viz/figures``;
those modules are discovered, nothing is listed by hand. A figure function takes
``(run: RunData, out: Path)`` and returns the list of PNG paths it wrote.
"""

from __future__ import annotations

import importlib
import pkgutil
from pathlib import Path
from typing import Callable

import numpy as np

from swarm.runtime.runlog import RunData, load_run

FIGURES: dict[str, list[Callable[[RunData, Path], list[Path]]]] = {}


def figure_for(behaviour: str) -> Callable:
    def deco(fn: Callable[[RunData, Path], list[Path]]) -> Callable[[RunData, Path], list[Path]]:
        FIGURES.setdefault(behaviour, []).append(fn)
        return fn

    return deco


def _discover() -> None:
    from swarm.viz import figures

    for info in pkgutil.iter_modules(figures.__path__, prefix=figures.__name__ + "."):
        importlib.import_module(info.name)


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def behaviours_of(run: RunData) -> list[str]:
    import yaml

    from swarm.registry import layer_names

    cfg = yaml.safe_load((run.folder / "config.yaml").read_text())
    return list(dict.fromkeys(n for g in cfg["agents"] for n in layer_names(g["behaviour"])))


def _goals(run: RunData) -> dict[str, np.ndarray]:
    """Goal positions (m, 2) per group from the run's config (pose, poses or path)."""
    import yaml

    cfg = yaml.safe_load((run.folder / "config.yaml").read_text())
    out = {}
    for g in cfg["agents"]:
        goal = g.get("goal") or {}
        poses = goal.get("path") or goal.get("poses") or ([goal["pose"]] if goal.get("pose") else [])
        if poses:
            out[g["group"]] = np.asarray([p[:2] for p in poses], dtype=float)
    return out


def paths_figure(run: RunData):
    """Top view of every robot's path (x east, y north): start as a circle, end as a triangle,
    goal positions as crosses (a path goal joined by a dashed line)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 6))
    cmap = plt.get_cmap("tab10")
    goals = _goals(run)
    for gi, g in enumerate(run.meta["groups"]):
        s = run.states(g["name"])
        for j in range(g["count"]):
            c = cmap((gi * 3 + j) % 10)
            ax.plot(s[:, j, 0], s[:, j, 1], color=c, lw=1, label=f"{g['name']}_{j}" if g["count"] * len(run.meta["groups"]) <= 10 else None)
            ax.plot(s[0, j, 0], s[0, j, 1], "o", color=c, ms=4)
            ax.plot(s[-1, j, 0], s[-1, j, 1], "^", color=c, ms=6)
        if g["name"] in goals:
            G = goals[g["name"]]
            ax.plot(G[:, 0], G[:, 1], "x--" if len(G) > 1 else "x", color="k", ms=8, lw=0.6, alpha=0.7)
    ax.set_xlabel("x [m] (east)")
    ax.set_ylabel("y [m] (north)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(f"{run.meta['name']}: paths (o start, ^ end, x goal)")
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="best")
    return fig


def plot_paths(run: RunData, out: Path) -> Path:
    """Top view of every robot's path (x east, y north), start as a circle, end as a triangle."""
    plt = pyplot()
    fig = paths_figure(run)
    p = out / "paths.png"
    fig.savefig(p, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return p


def link_counts(run: RunData) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per logged row: k, number of graph edges, number of dropped links."""
    k = np.asarray(run["k"])
    counts = []
    for key in ("edges", "dropped"):
        a = run.arrays.get(key)
        kk = np.zeros(0, np.int64) if a is None or not len(a) else np.asarray(a)[:, 0]
        counts.append(np.array([np.count_nonzero(kk == x) for x in k]) if len(kk) else np.zeros(len(k), int))
    return k, counts[0], counts[1]


def plot_links(run: RunData, out: Path) -> Path | None:
    """The communication graph over time: edges of the range-limited graph and dropped links."""
    if len(run.meta["ids"]) < 2 or "k" not in run.arrays:
        return None
    plt = pyplot()
    _k, edges, dropped = link_counts(run)
    fig, ax = plt.subplots(figsize=(7, 2.6))
    ax.step(run["t"], edges, where="post", label="graph edges")
    ax.step(run["t"], dropped, where="post", label="dropped links", color="tab:red")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("count")
    ax.set_title(f"{run.meta['name']}: communication")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    p = out / "links.png"
    fig.savefig(p, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return p


def plot_altitude(run: RunData, out: Path) -> Path | None:
    """Height over time of the bodies that fly (state with a z: quadrotor, flying/free camera)."""
    flying = [g for g in run.meta["groups"] if g["body"] in ("quadrotor", "flying_camera", "free_camera")]
    if not flying:
        return None
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 2.6))
    for g in flying:
        s = run.states(g["name"])
        for j in range(g["count"]):
            ax.plot(run["t"], s[:, j, 2], lw=1, label=f"{g['name']}_{j}")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("z [m] (up)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    p = out / "altitude.png"
    fig.savefig(p, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return p


def plot_metrics(run: RunData, out: Path) -> Path | None:
    names = [k for k in run.arrays if k.startswith("metric_")]
    if not names:
        return None
    plt = pyplot()
    t = run["t"]
    fig, axes = plt.subplots(len(names), 1, figsize=(7, 2.2 * len(names)), sharex=True, squeeze=False)
    for ax, key in zip(axes[:, 0], names):
        ax.plot(t, run[key])
        ax.set_ylabel(key[len("metric_"):])
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t [s]")
    p = out / "metrics.png"
    fig.savefig(p, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return p


def info_keys(run: RunData) -> list[str]:
    """The scalar ``info`` quantities worth a panel: one number per agent, not all NaN."""
    return [k for k in run.arrays if k.startswith("info_") and run[k].ndim == 2 and np.isfinite(run[k]).any()]


def plot_info(run: RunData, out: Path, per_page: int = 8) -> Path | None:
    """Every scalar ``info`` quantity over time (see :func:`plot_info_pages`); the first page."""
    pages = plot_info_pages(run, out, per_page)
    return pages[0] if pages else None


def plot_info_pages(run: RunData, out: Path, per_page: int = 8) -> list[Path]:
    """Every scalar ``info`` quantity over time, one panel each, one line per agent; more than
    ``per_page`` quantities continue in info_2.png, info_3.png, ..."""
    keys = info_keys(run)
    plt = pyplot()
    t = run["t"]
    pages: list[Path] = []
    for page, lo in enumerate(range(0, len(keys), per_page)):
        chunk = keys[lo:lo + per_page]
        fig, axes = plt.subplots(len(chunk), 1, figsize=(7, 2.0 * len(chunk)), sharex=True, squeeze=False)
        for ax, key in zip(axes[:, 0], chunk):
            ax.plot(t, run[key], lw=0.8)
            ax.set_ylabel(key[len("info_"):])
            ax.grid(alpha=0.3)
        axes[-1, 0].set_xlabel("t [s]")
        p = out / ("info.png" if page == 0 else f"info_{page + 1}.png")
        fig.savefig(p, dpi=110, bbox_inches="tight")
        plt.close(fig)
        pages.append(p)
    return pages


def plot_run(folder: Path, out: Path | None = None) -> list[Path]:
    """Write every figure for the run in ``folder``; returns the PNG paths."""
    run = load_run(folder)
    out = out or (Path(folder) / "plots")
    out.mkdir(parents=True, exist_ok=True)
    paths = [plot_paths(run, out)]
    m = plot_metrics(run, out)
    paths += [m] if m is not None else []
    paths += plot_info_pages(run, out)
    for p in (plot_links(run, out), plot_altitude(run, out)):
        if p is not None:
            paths.append(p)
    _discover()
    for b in behaviours_of(run):
        for fn in FIGURES.get(b, []):
            paths.extend(fn(run, out))
    return paths
