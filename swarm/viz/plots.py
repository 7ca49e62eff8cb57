"""``swarm plot RUN``: PNG figures of a run log (matplotlib, headless).

Every run gets the common figures: top view of the paths (with the goals), the metrics over
time, each logged scalar ``info`` quantity over time (8 panels a page), the communication graph
over time (edges and dropped links) and, for flying bodies, their height. A behaviour adds its own
figures (the slides' plots of its visual quantities) with ``@figure_for("behaviour_name")`` in a
module of ``swarm/viz/figures``; those modules are discovered, nothing is listed by hand. A figure
function takes ``(run: RunData, out: Path)`` and returns the list of PNG paths it wrote, each
written by :func:`save`.

Every figure has a title, axis labels with units in brackets (``[-]``: a number without unit;
units of info keys: swarm/viz/info_units.py), a legend where an axes has more than one series,
and colours that do not repeat within the figure (:func:`swarm.viz.colours.distinct`); the
figure test of tests/swarm/viz checks these on every shipped scenario's figures. :func:`keeping`
hands the Figure objects out instead of closing them (for such checks).
"""

from __future__ import annotations

import contextlib
import importlib
import math
import pkgutil
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np

from swarm.runtime.runlog import RunData, load_run
from swarm.viz.colours import distinct
from swarm.viz.info_units import info_unit

FIGURES: dict[str, list[Callable[[RunData, Path], list[Path]]]] = {}
_kept: list[tuple[Path, Any]] | None = None
_write = True


def figure_for(behaviour: str) -> Callable:
    def deco(fn: Callable[[RunData, Path], list[Path]]) -> Callable[[RunData, Path], list[Path]]:
        FIGURES.setdefault(behaviour, []).append(fn)
        return fn

    return deco


def _discover() -> None:
    from swarm.viz import figures

    for info in pkgutil.walk_packages(figures.__path__, prefix=figures.__name__ + "."):
        importlib.import_module(info.name)


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig: Any, path: Path, dpi: int = 110) -> Path:
    """Write ``fig`` as a PNG at ``path`` and close it; inside :func:`keeping` the figure is
    kept open for inspection (and written only if asked)."""
    if _kept is not None:
        _kept.append((Path(path), fig))
        if not _write:
            return Path(path)
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    if _kept is None:
        pyplot().close(fig)
    return Path(path)


@contextlib.contextmanager
def keeping(write: bool = True) -> Iterator[list[tuple[Path, Any]]]:
    """Collect every figure :func:`save` gets, as (path, Figure), open; ``write=False`` skips
    the PNG files. The figures are closed on leaving."""
    global _kept, _write
    previous = (_kept, _write)
    _kept, _write = [], write
    try:
        yield _kept
    finally:
        plt = pyplot()
        for _, fig in _kept:
            plt.close(fig)
        _kept, _write = previous


def run_config(run: RunData) -> dict:
    """The run's resolved scenario (config.yaml) as builtins."""
    import yaml

    return yaml.safe_load((run.folder / "config.yaml").read_text())


def runs(gcfg: dict, behaviour: str) -> bool:
    """Whether a group (config dict) runs ``behaviour``, alone or as a layer."""
    from swarm.registry import layer_names

    return behaviour in layer_names(gcfg["behaviour"])


def params_of(gcfg: dict, behaviour: str) -> dict:
    """The params of ``behaviour`` in a group that runs it, alone or as a layer."""
    return gcfg["params"] if gcfg["behaviour"] == behaviour else gcfg["params"].get(behaviour, {})


def goal_pose(gcfg: dict, j: int) -> list[float] | None:
    """Agent j's goal pose in a group (config dict): the pose of its last goal view
    (config.Goal.final_pose), or None without a goal."""
    from swarm.config import Goal, convert

    return convert(gcfg["goal"], Goal, ["goal"]).final_pose(j) if gcfg.get("goal") else None


def behaviours_of(run: RunData) -> list[str]:
    from swarm.registry import layer_names

    names = []
    for g in run_config(run)["agents"]:
        if isinstance(g["behaviour"], str):
            names.append(g["behaviour"])  # a named composite has figures of its own, besides its layers'
        names.extend(layer_names(g["behaviour"]))
    return list(dict.fromkeys(names))


def unit_label(name: str, unit: str | None) -> str:
    """``name [unit]``; no unit is ``[-]``."""
    return f"{name} [{unit or '-'}]"


AGENTS_DRAWN_MAX = 24  # a run of more agents draws every k-th agent's lines (the title says so)


def drawn_agents(run: RunData) -> tuple[set[int], str]:
    """The agents (indices) whose lines the per-agent figures draw: all, or every k-th of a large
    swarm (at most :data:`AGENTS_DRAWN_MAX`); and what the title says of it ("" for all)."""
    n = len(run.meta["ids"])
    if n <= AGENTS_DRAWN_MAX:
        return set(range(n)), ""
    k = math.ceil(n / AGENTS_DRAWN_MAX)
    return set(range(0, n, k)), f" (every {k}th of {n} agents)"


def agent_colours(run: RunData) -> dict[str, tuple[float, float, float]]:
    """One colour per agent id of the run, none repeated (in a large swarm: per drawn agent, see
    :func:`drawn_agents`; the others grey)."""
    ids = list(run.meta["ids"])
    shown, _ = drawn_agents(run)
    if len(shown) == len(ids):
        return dict(zip(ids, distinct(len(ids))))
    out = dict.fromkeys(ids, (0.6, 0.6, 0.6))
    out.update(zip([ids[i] for i in sorted(shown)], distinct(len(shown))))
    return out


def legend_outside(ax: Any, **kw: Any) -> None:
    """A legend right of ``ax`` (in columns of at most 20 entries), so it hides no data."""
    n = len(ax.get_legend_handles_labels()[0])
    if n:
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0,
                  ncol=max(1, math.ceil(n / 20)), **kw)


def figure_legend(fig: Any, axes: Any) -> None:
    """One legend right of the figure for the labelled series of all ``axes`` (each label once),
    for panels that share their series (one line per agent on every panel)."""
    entries: dict[str, Any] = {}
    for ax in np.ravel(axes):
        for h, label in zip(*ax.get_legend_handles_labels()):
            entries.setdefault(label, h)
    if entries:
        fig.legend(list(entries.values()), list(entries), fontsize=7, loc="upper left", bbox_to_anchor=(0.99, 0.95),
                   ncol=max(1, math.ceil(len(entries) / 20)))


def _goals(run: RunData) -> dict[str, np.ndarray]:
    """Goal positions (m, 2) per group from the run's config (config.Goal.group_poses)."""
    from swarm.config import Goal, convert

    out = {}
    for g in run_config(run)["agents"]:
        if g.get("goal"):
            poses = convert(g["goal"], Goal, ["goal"]).group_poses()
            if poses:
                out[g["group"]] = np.asarray([p[:2] for p in poses], dtype=float)
    return out


def paths_figure(run: RunData):
    """Top view of every robot's path (x east, y north), one colour each: start as a circle, end
    as a triangle (on the path's line, so a robot that stays put still shows in the legend's
    style), goal positions as black crosses (a path goal joined by a dashed line)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 6))
    colour = agent_colours(run)
    goals = _goals(run)
    shown, note = drawn_agents(run)
    offset = 0
    for g in run.meta["groups"]:
        s = run.states(g["name"])
        offset += g["count"]
        for j in range(g["count"]):
            if offset - g["count"] + j not in shown:
                continue
            aid = f"{g['name']}_{j}"
            c = colour[aid]
            ax.plot(s[:, j, 0], s[:, j, 1], "-^", color=c, lw=1, ms=6, markevery=[len(s) - 1], label=aid)
            ax.plot(s[0, j, 0], s[0, j, 1], "o", color=c, ms=4)
    first = True
    for name, G in goals.items():
        ax.plot(G[:, 0], G[:, 1], "x--" if len(G) > 1 else "x", color="k", ms=8, lw=0.6, alpha=0.7,
                label="goals" if first else None)
        first = False
    ax.set_xlabel("x [m] (east)")
    ax.set_ylabel("y [m] (north)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(f"{run.meta['name']}: paths (o start, ^ end{', x goal' if goals else ''}){note}")
    ax.grid(alpha=0.3)
    legend_outside(ax)
    return fig


def plot_paths(run: RunData, out: Path) -> Path:
    """Top view of every robot's path (x east, y north), start as a circle, end as a triangle."""
    return save(paths_figure(run), out / "paths.png")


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
    c_edges, c_dropped = distinct(4)[0], distinct(4)[3]
    ax.step(run["t"], edges, where="post", label="graph edges", color=c_edges)
    ax.step(run["t"], dropped, where="post", label="dropped links", color=c_dropped)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("links [-]")
    ax.set_title(f"{run.meta['name']}: communication graph (edges in range, messages lost)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return save(fig, out / "links.png")


def plot_altitude(run: RunData, out: Path) -> Path | None:
    """Height over time of the bodies that fly (state with a z: quadrotor, flying/free camera)."""
    flying = [g for g in run.meta["groups"] if g["body"] in ("quadrotor", "flying_camera", "free_camera")]
    if not flying:
        return None
    plt = pyplot()
    colour = agent_colours(run)
    fig, ax = plt.subplots(figsize=(7, 2.6))
    for g in flying:
        s = run.states(g["name"])
        for j in range(g["count"]):
            aid = f"{g['name']}_{j}"
            ax.plot(run["t"], s[:, j, 2], lw=1, color=colour[aid], label=aid)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("z [m] (up)")
    ax.set_title(f"{run.meta['name']}: height of the flying bodies")
    ax.grid(alpha=0.3)
    legend_outside(ax)
    return save(fig, out / "altitude.png")


def plot_metrics(run: RunData, out: Path) -> Path | None:
    """Each metric of the run over time, one panel each, with its unit."""
    from swarm.metrics import METRICS

    names = [k for k in run.arrays if k.startswith("metric_")]
    if not names:
        return None
    plt = pyplot()
    t = run["t"]
    fig, axes = plt.subplots(len(names), 1, figsize=(7, 2.2 * len(names) + 0.4), sharex=True, squeeze=False)
    for ax, key, c in zip(axes[:, 0], names, distinct(len(names))):
        metric = key[len("metric_"):]
        ax.plot(t, run[key], color=c)
        ax.set_ylabel(unit_label(metric, METRICS[metric].unit if metric in METRICS else "?"), fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle(f"{run.meta['name']}: metrics over time")
    return save(fig, out / "metrics.png")


def info_keys(run: RunData) -> list[str]:
    """The scalar ``info`` quantities worth a panel: one number per agent, not all NaN."""
    return [k for k in run.arrays if k.startswith("info_") and run[k].ndim == 2 and np.isfinite(run[k]).any()]


def plot_info(run: RunData, out: Path, per_page: int = 8) -> Path | None:
    """Every scalar ``info`` quantity over time (see :func:`plot_info_pages`); the first page."""
    pages = plot_info_pages(run, out, per_page)
    return pages[0] if pages else None


def plot_info_pages(run: RunData, out: Path, per_page: int = 8) -> list[Path]:
    """Every scalar ``info`` quantity over time, one panel each, one line per agent that logs it
    (its colour the same on every panel, named in the legend); more than ``per_page``
    quantities continue in info_2.png, info_3.png, ..."""
    keys = info_keys(run)
    plt = pyplot()
    t = run["t"]
    ids = list(run.meta["ids"])
    colour = agent_colours(run)
    shown, note = drawn_agents(run)
    behaviours = behaviours_of(run) if (run.folder / "config.yaml").exists() else []
    pages: list[Path] = []
    n_pages = math.ceil(len(keys) / per_page)
    for page, lo in enumerate(range(0, len(keys), per_page)):
        chunk = keys[lo:lo + per_page]
        fig, axes = plt.subplots(len(chunk), 1, figsize=(7, 2.0 * len(chunk) + 0.5), sharex=True, squeeze=False)
        for ax, key in zip(axes[:, 0], chunk):
            a = run[key]
            for i, aid in enumerate(ids[: a.shape[1]]):
                if i in shown and np.isfinite(a[:, i]).any():
                    ax.plot(t, a[:, i], lw=0.8, color=colour[aid], label=aid)
            name = key[len("info_"):]
            ax.set_ylabel(unit_label(name, info_unit(name, behaviours)), fontsize=8)
            ax.grid(alpha=0.3)
        axes[-1, 0].set_xlabel("t [s]")
        figure_legend(fig, axes)
        fig.suptitle(f"{run.meta['name']}: logged info per agent{note}" + (f" (page {page + 1} of {n_pages})" if n_pages > 1 else ""))
        pages.append(save(fig, out / ("info.png" if page == 0 else f"info_{page + 1}.png")))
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
