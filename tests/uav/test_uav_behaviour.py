"""The uav_adaptive behaviour in the framework (scenario uav_adaptive_tracking, seed 001 sec. V),
judged against ground truth: the world position and the true depth b = 3."""

import numpy as np
import pytest

from swarm.config import ConfigError, load
from swarm.runtime.tick import Simulation

SCENARIO = "uav_adaptive_tracking"


def run(overrides, steps):
    sc = load(SCENARIO, ["sim.dt=0.02", f"sim.steps={steps}", *overrides])
    sim = Simulation(sc)
    sim.reset()
    out = {"t": [], "err": [], "rho": [], "b": [], "events": [], "obs_keys": set()}
    try:
        for _ in range(steps):
            r = sim.step()
            out["t"].append(r.world.t)
            out["err"].append(r.metrics["uav_tracking_error"])
            d = r.decisions[0]
            out["rho"].append(d.info["rho_hat"])
            out["b"].append(d.info["b_hat"])
            out["events"].extend(e for _, e in r.events)
    finally:
        sim.close()
    return {k: np.asarray(v) if k in ("t", "err", "rho", "b") else v for k, v in out.items()}


@pytest.fixture(scope="module")
def corrected():
    return run([], 1800)  # 36 s


def time_to_band(t, x, true, band=0.05):
    """First time after which |x - true| <= band |true| for good (inf if never)."""
    bad = np.flatnonzero(np.abs(x - true) > band * abs(true))
    if len(bad) == 0:
        return float(t[0])
    return float(t[bad[-1] + 1]) if bad[-1] + 1 < len(t) else np.inf


def test_converges_to_the_circle_and_tracks_it(corrected):
    t, err = corrected["t"], corrected["err"]
    assert err[0] > 8.5  # starts at (5, 4, 12), 9 m from the circle
    assert err[t >= 12].max() < 0.2
    assert err[t >= 30].max() < 0.04


def test_estimates_reach_5_percent(corrected):
    t = corrected["t"]
    assert time_to_band(t, corrected["rho"], 1 / 3) < 10.0
    assert time_to_band(t, corrected["b"], 3.0) < 35.0
    assert any("boosted" in e for e in corrected["events"])


def test_published_gains_lose_the_target(tmp_path):
    """The faithful sec. V run: the target leaves the image within 1 s (reported, not hidden)."""
    r = run(["agents[0].params.variant=paper", "agents[0].params.k1=2.5"], 50)
    assert any("target points seen" in e for e in r["events"])


def test_violated_stability_condition_is_a_clear_error():
    with pytest.raises(ConfigError, match=r"^agents\[0\] \(group uav, uav_adaptive\): params.k4: must exceed m\^2/\(2 k3\)"):
        load(SCENARIO, ["sim.steps=2", "agents[0].params.k4=0.5"])


def test_a_missing_reference_image_is_a_clear_error():
    with pytest.raises(ConfigError, match=r"^agents\[0\] \(group uav, uav_adaptive\): needs a reference view: goal.reference "
                                          r"\(.*goal.reference: \[x, y, z, yaw\] at F\*\)$"):
        load(SCENARIO, ["sim.steps=2", "agents[0].goal.reference=null"])


def test_behaviour_sees_only_its_image_and_ins():
    sc = load(SCENARIO, ["sim.steps=2"])
    g = sc.agents[0]
    assert not g.oracle and set(g.sensors) == {"camera", "imu"}
    sim = Simulation(sc)
    sim.reset()
    obs, _ = sim.sensing.observe(sim.world, sim.sensing_rng)
    sim.close()
    assert obs[0].oracle is None and set(obs[0].readings) == {"camera", "imu"}
    assert set(type(obs[0]["imu"]).__struct_fields__) == {"R", "omega", "velocity"}


def test_executors_give_identical_trajectories():
    def states(ex):
        sc = load(SCENARIO, ["sim.steps=20", f"sim.executor={ex}", "agents[0].sensors.camera.noise_px=0.5"])
        sim = Simulation(sc)
        sim.reset()
        try:
            return np.stack([sim.step().world.states[0].copy() for _ in range(20)])
        finally:
            sim.close()

    assert np.array_equal(states("inprocess"), states("processes"))


def test_metric_and_paper_figures(tmp_path):
    from swarm.cli import main
    from swarm.runtime.runlog import load_run

    out = tmp_path / "run"
    assert main(["run", SCENARIO, "--quiet", "--out", str(out), "--set", "sim.steps=100", "--set", "sim.dt=0.02"]) == 0
    r = load_run(out)
    x = r.states("uav")[:, 0, :3]
    w = 2 * np.pi / 10.0
    want = np.linalg.norm(x[1:] - np.stack([np.cos(w * r["t"][1:]), np.sin(w * r["t"][1:]), np.full(len(x) - 1, 5.0)], -1), axis=1)
    assert np.allclose(r["metric_uav_tracking_error"][1:], want, atol=1e-6)
    assert main(["plot", str(out)]) == 0
    for name in ("uav_path3d_uav.png", "uav_image_uav.png", "uav_estimates_uav.png"):
        assert (out / "plots" / name).stat().st_size > 10_000
