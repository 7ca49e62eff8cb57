"""The env over a world that halts invalid bodies, with behaviours that may fail beside the learner
(issue 26): PettingZoo's own suite at full length on every scenario the env accepts (the heavy
vision ones at test_env.py's length), and the UAV
env under policies that break the scenario's law or the body."""

from __future__ import annotations

from functools import partial

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test, seed_test
from pettingzoo.utils.conversions import parallel_to_aec

import swarm.env as E
from swarm_factories import HEAVY_SCENARIOS
from test_env import env_scenarios, no_warnings  # noqa: F401 (autouse: no warning from swarm or the suite)

UAV = "uav_adaptive_tracking"
SUITE = {
    "parallel_api_test": lambda name: parallel_api_test(E.parallel_env(name), num_cycles=150),
    "api_test": lambda name: api_test(parallel_to_aec(E.parallel_env(name)), num_cycles=150),
    "seed_test": lambda name: seed_test(partial(E.env, name), num_cycles=60),
}


@pytest.mark.slow
@pytest.mark.parametrize("call", sorted(SUITE))
@pytest.mark.parametrize("name", [n for n in env_scenarios() if n not in HEAVY_SCENARIOS])
def test_pettingzoo_suite_full_length(name, call):
    """The three calls of issue 26 at 150/60 cycles on every discovered scenario but the heavy
    vision ones (rendered cameras: 10-30 s a call; test_env.py runs the same calls on them, at
    fewer cycles). uav_adaptive_tracking raised AgentFailed out of step before: the law's eq (22)
    went singular under random actions."""
    SUITE[call](name)


def _episode(policy, max_cycles=None, seed=0):
    e = E.parallel_env(UAV, max_cycles=max_cycles)
    obs, infos = e.reset(seed=seed)
    rng = np.random.default_rng(seed)
    e.action_space("uav_0").seed(seed)
    trace = {"z": [float(e.sim.world.positions()[0, 2])], "infos": [infos["uav_0"]], "expert": [], "steps": 0}
    while e.agents:
        assert e.observation_space("uav_0").contains(obs["uav_0"])
        trace["expert"].append(e.expert_action("uav_0"))
        obs, rew, terms, truncs, infos = e.step({"uav_0": policy(e, rng)})
        trace["steps"] += 1
        trace["z"].append(float(e.sim.world.positions()[0, 2]))
        trace["infos"].append(infos["uav_0"])
        assert np.isfinite(rew["uav_0"])
    trace.update(terms=terms["uav_0"], truncs=truncs["uav_0"], world=e.sim.world, cycles=e.max_cycles)
    e.close()
    return trace


def test_uav_random_actions_full_episode():
    """Random actions until the env ends the episode: no exception, the body never below the
    ground, and the end is a termination naming why (a flip) or the time limit."""
    for seed in range(3):
        t = _episode(lambda e, rng: e.action_space("uav_0").sample(), seed=seed)
        assert min(t["z"]) >= 0.0
        last = t["infos"][-1]
        if t["terms"]:
            assert last["terminated"].startswith("body halted: ") and 0 in t["world"].faults
        else:
            assert t["truncs"] and t["steps"] == t["cycles"]


def test_learner_keeps_its_body_when_the_scenario_law_fails():
    """The reproduction of issue 26: the learner climbs, the law beside it computes a negative
    thrust (eq 22 singular) and fails; the episode goes on to the time limit, the failure is in
    infos and the expert has no action from then on."""
    t = _episode(lambda e, rng: np.array([200.0, 0, 0, 0], np.float32), max_cycles=120)
    assert t["truncs"] and not t["terms"] and t["steps"] == 120
    failed = [i for i, inf in enumerate(t["infos"]) if "behaviour_error" in inf]
    assert failed and failed[0] < 60 and failed == list(range(failed[0], 121))
    assert "eq (22) is singular" in t["infos"][failed[0]]["behaviour_error"]
    assert all(a is None for a in t["expert"][failed[0]:]) and all(a is not None for a in t["expert"][:failed[0]])
    assert t["z"][-1] > t["z"][0] + 5  # the learner's climb went on: the body is its own


def test_cut_thrust_lands_on_the_ground_and_terminates():
    """Thrust rate -1000 N/s: the UAV falls 12 m and is halted on the ground (z = 0, at rest),
    terminated with the reason; never below the ground."""
    t = _episode(lambda e, rng: np.array([-1000.0, 0, 0, 0], np.float32))
    assert t["terms"] and "below the ground" in t["infos"][-1]["terminated"]
    x = t["world"].states[0][0]
    assert x[2] == 0.0 and np.all(x[3:6] == 0) and min(t["z"]) == 0.0
    assert 1.4 < t["steps"] * 0.01 < 1.7  # free fall from 12 m: sqrt(2 * 12 / 10) = 1.55 s


def test_omitted_or_none_action_lets_the_behaviour_act():
    a = E.parallel_env(UAV, max_cycles=30)
    b = E.parallel_env(UAV, max_cycles=30)
    a.reset(seed=0)
    b.reset(seed=0)
    for _ in range(30):
        a.step({"uav_0": a.expert_action("uav_0")})
        b.step({"uav_0": None})
    assert np.allclose(a.sim.world.states[0], b.sim.world.states[0], atol=1e-4)  # float32 expert vs float64
    a.close()
    b.close()
