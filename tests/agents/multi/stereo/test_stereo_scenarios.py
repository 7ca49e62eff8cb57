"""Closed-loop runs of the two scenarios from rendered images, against ground truth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.events import TARGET_ACQUIRED, kind
from stereo_world import scenario
from swarm.runtime import RunLog, Simulation, load_run

STEPS = 45  # 13.5 s: the transient from d = 1 m is over by about 3 s (8 s without the feed-forward)
T0 = 9.0


def run_to(folder, sc):
    sim = Simulation(sc, observers=[RunLog(folder, flush_every=20)])
    sim.reset()
    sim.run()
    return load_run(folder)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["stereo_follow_circle", "stereo_follow_sine"])
@pytest.mark.parametrize("controller", ["lyapunov", "fuzzy"])
def test_follower_holds_the_distance_from_pixels(tmp_path, name, controller):
    """Issue 20's acceptance on the first 13.5 s of each run (the full runs are in
    benchmarks/bench_stereo_follow.py): with the project variant's feed-forward, |d - d_d| <= 10 mm
    once the transient from d = 1 m is over (about 3 s), and the stereo d within +-10 mm of the
    truth at image time. What remains is the perception's bias: seen obliquely behind the turning
    leader (28 deg on the circle) the blob centroid puts the target about 5 mm short, and the
    follower holds its estimate at d_d (on true measurements the error is under 0.1 mm)."""
    sc = scenario(name, f"sim.steps={STEPS}", f"agents[1].params.controller={controller}")
    run = run_to(tmp_path / controller, sc)
    d = run["metric_stereo_follow_distance"][1:]  # row 0 is the initial state
    phi = run["metric_stereo_follow_angle"][1:]
    t = run["t"][1:]
    assert len(d) == STEPS
    late = t >= T0
    assert np.max(np.abs(d[late] - 0.5)) <= 0.010
    assert np.max(np.abs(phi[late])) < 2.0
    est = run["metric_stereo_follow_estimate_error"][1:]
    assert np.nanmax(np.abs(est)) <= 0.010  # the stereo d against the truth at image time
    assert [kind(e["event"]) for e in run.events] == [TARGET_ACQUIRED]
    assert np.all(run["info_found"][1:, 1] == 1.0)
    assert np.all(run["info_lead_d"][1:, 1][late] > 0.15)  # the leader's 0.2 m/s, seen from the follower


@pytest.mark.slow
def test_the_paper_variant_from_pixels_trails_the_leader(tmp_path):
    """The paper variant (eq. 46 as printed, Hough centres): well behind d_d after the transient,
    about the 110 mm of the law on true measurements, give or take the Hough centres' error."""
    sc = scenario("stereo_follow_circle", f"sim.steps={STEPS}", "agents[1].params.variant=paper")
    run = run_to(tmp_path / "paper", sc)
    late = run["t"][1:] >= T0
    err = run["metric_stereo_follow_distance"][1:][late] - 0.5
    assert np.all(err > 0.05) and np.mean(err) > 0.08
    assert np.all(run["info_lead_d"][1:, 1] == 0.0)


def test_sine_scenario_runs_and_turns_the_other_way():
    sc = scenario("stereo_follow_sine", "sim.steps=10")
    sim = Simulation(sc)
    sim.reset()
    r = None
    for _ in range(10):
        r = sim.step()
    sim.close()
    assert r.decisions[1].info["found"] == 1.0
    assert r.decisions[0].info["w"] == pytest.approx(math.radians(5))


def test_both_executors_give_identical_runs(tmp_path):
    """Images and readings cross process boundaries through comms.messages encode/decode."""
    runs = []
    for ex in ("inprocess", "processes"):
        sc = scenario("stereo_follow_circle", "sim.steps=6", f"sim.executor={ex}")
        runs.append(run_to(tmp_path / ex, sc))
    a, b = runs
    for key in ("state_leader", "state_follower", "action_follower", "info_d", "info_phi_deg",
                "metric_stereo_follow_distance"):
        assert a[key].tobytes() == b[key].tobytes(), key


@pytest.mark.slow
def test_the_figures_name_the_variant_and_draw_the_feedforward(tmp_path):
    from matplotlib.image import imread

    from swarm.viz.figures.stereo_follow import _follower, stereo_follow_figures

    run = run_to(tmp_path / "run", scenario("stereo_follow_sine", "sim.steps=6", "agents[1].params.controller=fuzzy"))
    i, d_d, label = _follower(run)
    assert (i, d_d) == (1, 0.5)
    assert label == "fuzzy, project variant: feed-forward kalman, blob centres"
    paths = stereo_follow_figures(run, tmp_path)
    assert [p.name for p in paths] == ["stereo_follow.png", "stereo_follow_paths.png"]
    assert all(imread(p).shape[0] > 300 for p in paths)
