"""``swarm plot``: the figures show the log's data (paths, link counts, info pages)."""

from __future__ import annotations

import numpy as np

from swarm import config
from swarm.runtime.runlog import RunLog, load_run
from swarm.runtime.tick import Simulation
from swarm.viz import plots

from viz_support import viz_raw


def test_plot_run_draws_the_logged_paths_goals_links_and_info(tmp_path):
    raw = viz_raw(n=3, steps=25)
    sim = Simulation(config.validate(raw), observers=[RunLog(tmp_path / "run", 1, 10)])
    edges_per_k = {}

    class Count:
        def start(self, s):
            pass

        def record(self, r):
            edges_per_k[r.k] = (len(r.graph.edges), len(r.links.dropped))

        def close(self, status):
            pass

    sim.observers.append(Count())
    sim.run()
    run = load_run(tmp_path / "run")
    fig = plots.paths_figure(run)
    lines = [ln for ln in fig.axes[0].lines if len(ln.get_xdata()) > 1 and ln.get_linestyle() == "-"]
    states = run.states("robot")
    assert len(lines) == 3
    for j, ln in enumerate(lines):
        np.testing.assert_array_equal(ln.get_xdata(), states[:, j, 0])
        np.testing.assert_array_equal(ln.get_ydata(), states[:, j, 1])
    goal = [ln for ln in fig.axes[0].lines if ln.get_marker() == "x"]
    assert len(goal) == 1 and goal[0].get_xdata()[0] == 0 and goal[0].get_ydata()[0] == 0
    k, e, d = plots.link_counts(run)
    for kk, ee, dd in zip(k[1:], e[1:], d[1:]):
        assert (ee, dd) == edges_per_k[kk]
    assert d.sum() > 0  # loss 0.3: some links dropped
    paths = plots.plot_run(tmp_path / "run")
    names = {p.name for p in paths}
    assert {"paths.png", "metrics.png", "info.png", "links.png"} <= names
    assert all(p.exists() and p.stat().st_size > 1000 for p in paths)


def test_info_pages_split_and_skip_all_nan(tmp_path):
    from swarm.runtime.runlog import RunData

    t = np.arange(5) * 0.1
    arrays = {"t": t, "k": np.arange(5)}
    for i in range(10):
        arrays[f"info_q{i}"] = np.random.default_rng(i).normal(size=(5, 2))
    arrays["info_empty"] = np.full((5, 2), np.nan)
    run = RunData(tmp_path, {"name": "x", "groups": [], "ids": ["a", "b"]}, arrays)
    assert "info_empty" not in plots.info_keys(run) and len(plots.info_keys(run)) == 10
    pages = plots.plot_info_pages(run, tmp_path, per_page=8)
    assert [p.name for p in pages] == ["info.png", "info_2.png"]
