"""The uav_adaptive behaviour in the framework (scenario uav_adaptive_tracking, seed 001 sec. V),
judged against ground truth: the world position and the true depth b = 3. A fast subset of
benchmarks/bench_uav.py (dt = 0.02 s instead of the scenario's 0.01 s, shorter runs)."""

import numpy as np
import pytest

from agents.events import FEW_TARGET_POINTS, GAINS_BOOSTED
from agents.servo.uav_adaptive import VARIANTS, UavAdaptiveTracking, resolve
from swarm.config import ConfigError, load
from swarm.runtime.tick import AgentFailed, Simulation

SCENARIO = "uav_adaptive_tracking"
PAPER = ["agents[0].params.variant=paper"]
ON_CIRCLE = ["agents[0].init.poses=[[1.0, 0.0, 5.0, 0.0]]"]


def run(overrides, steps, dt=0.02):
    sc = load(SCENARIO, [f"sim.dt={dt}", f"sim.steps={steps}", *overrides])
    sim = Simulation(sc)
    sim.reset()
    out = {"t": [], "err": [], "rho": [], "b": [], "z": [], "events": [], "end": "completed"}
    try:
        for _ in range(steps):
            r = sim.step()
            out["t"].append(r.world.t)
            out["err"].append(r.metrics["uav_tracking_error"])
            out["z"].append(r.world.positions()[0, 2])
            d = r.decisions[0]
            out["rho"].append(d.info["rho_hat"] if d else np.nan)
            out["b"].append(d.info["b_hat"] if d else np.nan)
            out["events"].extend(e for _, e in r.events)
    except AgentFailed as e:
        out["end"] = str(e)
        out["t"].append(sim.world.t)
        out["z"].append(sim.world.positions()[0, 2])
    finally:
        sim.close()
    return {k: np.asarray(v) if k in ("t", "err", "rho", "b", "z") else v for k, v in out.items()}


@pytest.fixture(scope="module")
def noisy():
    """The default variant from the sec. V start with 1 px white noise on every image."""
    return run(["agents[0].sensors.camera.noise_px=1.0"], 2500)  # 50 s


@pytest.mark.slow
def test_default_with_1px_noise_converges_to_the_circle_and_tracks_it(noisy):
    t, err = noisy["t"], noisy["err"]
    assert noisy["end"] == "completed" and err[0] > 8.5  # starts at (5, 4, 12), 9 m from the circle
    assert err[t >= 15].max() < 0.3
    assert err[t >= 40].max() < 0.05  # the acceptance bound of issue 20 (at 80 s in the benchmark)


@pytest.mark.slow
def test_default_with_1px_noise_identifies_rho_and_b(noisy):
    t = noisy["t"]
    assert np.abs(noisy["rho"][t >= 20] * 3 - 1).max() < 0.02
    assert np.abs(noisy["b"][t >= 45] / 3 - 1).max() < 0.02
    assert any(GAINS_BOOSTED.matches(e) for e in noisy["events"])


def test_paper_variant_from_the_sec_V_start_flips_within_a_second():
    """As printed (k1 = 2.5, eq 26 with +T'/T, the printed X), 9 m from the circle: the target
    leaves the image and the world halts the flipped vehicle; it never passes the ground."""
    r = run(PAPER, 100, dt=0.01)
    assert r["end"].startswith("agent uav_0 halted at step") and "flipped" in r["end"]
    assert r["t"][-1] < 1.0 and r["z"].min() > 5.0
    assert any(FEW_TARGET_POINTS.matches(e) for e in r["events"])


@pytest.mark.slow
def test_paper_variant_on_the_circle_tracks_and_finds_rho_but_not_b():
    """Where the paper's claims hold: started on the circle the printed law tracks (with the
    standing error of b~ = 1) and rho_hat converges, b_hat stays at 4 (tau_b ~ 4.6e4 s)."""
    r = run(PAPER + ON_CIRCLE, 1500)  # 30 s
    t = r["t"]
    assert r["end"] == "completed"
    assert 0.05 < r["err"][t >= 20].min() and r["err"][t >= 20].max() < 0.12
    assert abs(r["rho"][-1] * 3 - 1) < 0.01
    assert abs(r["b"][-1] - 4.0) < 0.002


def test_variants_preset_every_setting_and_fields_override():
    paper = resolve(UavAdaptiveTracking.Params(variant="paper"))
    assert (paper["k1"], paper["k2"], paper["k3"], paper["k4"]) == (2.5, 1.2, 2.0, 2.5)  # sec. V
    assert (paper["gamma1"], paper["gamma2"]) == (1 / 400, 1 / 80) and paper["eq26_sign"] == 1
    assert resolve(UavAdaptiveTracking.Params(variant="paper", k1=1.0))["k1"] == 1.0
    assert set(VARIANTS["paper"]) == set(VARIANTS["default"])
    assert set(VARIANTS["paper"]) <= set(UavAdaptiveTracking.Params.__struct_fields__)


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
