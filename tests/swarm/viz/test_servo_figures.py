"""The servo figures (the swarm/viz/figures/servo package) through their shared helpers (common.py):
each servo behaviour has its one figure function, switches are marked where the mode changes,
and a short run of each family is drawn."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.image import imread

from swarm import config
from swarm.runtime.runlog import RunLog, load_run
from swarm.runtime.tick import Simulation
from swarm.viz import plots
from swarm.viz.figures.servo.common import behaviour_groups, figures_for, switch_times

GROUND = ["servo_epipolar", "servo_homography", "servo_epipole_homography", "servo_trifocal"]
OTHER_LAWS = ["servo_fov_3step", "servo_fov_5step", "visual_memory_nav", "ibvs", "pbvs"]


def test_every_servo_behaviour_has_exactly_one_figure_function():
    plots._discover()
    for b in GROUND + OTHER_LAWS:
        assert len(plots.FIGURES.get(b, [])) == 1, b


def test_figures_for_registers_one_function_per_behaviour_with_its_name(monkeypatch):
    monkeypatch.setattr(plots, "FIGURES", {})
    seen = []

    @figures_for("a", "b")
    def fig(run, out, behaviour):
        seen.append((run, out, behaviour))
        return []

    for b in ("a", "b"):
        (fn,) = plots.FIGURES[b]
        fn("RUN", "OUT")
    assert seen == [("RUN", "OUT", "a"), ("RUN", "OUT", "b")]


def test_switch_times_with_and_without_the_change_from_nan():
    t = np.arange(6.0)
    mode = np.array([np.nan, 0, 0, 1, 1, 2])
    assert switch_times(t, mode).tolist() == [1.0, 3.0, 5.0]
    assert switch_times(t, mode, after_nan=False).tolist() == [3.0, 5.0]
    assert switch_times(t, np.zeros(6)).size == 0


@pytest.mark.slow
@pytest.mark.parametrize("scenario,steps,names", [
    ("servo_homography", 40, ["servo_homography_robot_0.png"]),
    ("servo_fov_3step", 40, ["servo_fov_3step_paths.png", "servo_fov_3step_homography.png", "servo_fov_3step_image.png"]),
    ("ibvs", 30, ["ibvs_servo.png"]),
])
def test_a_short_run_of_each_family_is_drawn(tmp_path, scenario, steps, names):
    sc = config.load(scenario, [f"sim.steps={steps}"])
    folder = tmp_path / "run"
    sim = Simulation(sc, observers=[RunLog(folder, 1, 20)])
    sim.run()
    sim.close("completed")
    run = load_run(folder)
    cfg, groups = behaviour_groups(run, scenario)
    assert cfg["name"] == sc.name and groups and all(g["behaviour"] == scenario for g, _ in groups)
    plots._discover()
    (fn,) = plots.FIGURES[scenario]
    paths = fn(run, tmp_path)
    assert [p.name for p in paths] == names
    for p in paths:
        img = imread(p)
        assert img.shape[0] > 200 and img.shape[1] > 300
        assert img[..., :3].std() > 0.05  # something was drawn on the white page
