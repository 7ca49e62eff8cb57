"""`swarm plot` draws the slides' figures for a formation run: top view, v and w, homography."""

from __future__ import annotations

import numpy as np
import pytest
from formation_case import SHAPES, raw

from swarm import config
from swarm.runtime import RunLog, Simulation, load_run
from swarm.viz.plots import plot_run


@pytest.mark.slow
def test_plot_writes_the_three_formation_figures_from_the_logged_quantities(tmp_path):
    sim = Simulation(config.validate(raw(SHAPES["square"], steps=30)), observers=[RunLog(tmp_path, flush_every=10)])
    sim.run()
    run = load_run(tmp_path)
    H = run["info_H"][1:, 0]  # the camera's H every step (row 0 is the initial state)
    assert H.shape == (30, 9) and np.all(np.isfinite(H)) and np.allclose(H[:, 6:], [0, 0, 1])
    assert np.all(np.isfinite(run["info_v"][2:, 1:]))  # each robot logs the v it applied
    names = {p.name for p in plot_run(tmp_path)}
    for name in ("formation_top_view.png", "formation_velocities.png", "formation_homography.png"):
        assert name in names
        data = (tmp_path / "plots" / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
