"""The PettingZoo env on every scenario that exposes it: PettingZoo's own test suite, no warnings."""

from __future__ import annotations

import types
import warnings
from functools import partial

import numpy as np
import pytest
from pettingzoo.test import api_test, max_cycles_test, parallel_api_test, parallel_seed_test, render_test, seed_test

import swarm.env as E
from swarm import config
from swarm.registry import scenario_files
from swarm_factories import by_weight

CYCLES = 6


def env_scenarios() -> list[str]:
    out = []
    for name in sorted(scenario_files()):
        try:
            sc = config.load(name)
        except config.ConfigError:
            continue  # the discovery test reports it
        if not sc.env.unavailable:
            out.append(name)
    return out


@pytest.fixture(autouse=True)
def no_warnings():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        yield
    ours = [w for w in caught if "swarm" in str(w.filename) or "pettingzoo/test" in str(w.filename)]
    assert not ours, [str(w.message) for w in ours]


@pytest.mark.parametrize("name", by_weight(env_scenarios()))
def test_pettingzoo_suite(name):
    par = partial(E.parallel_env, name, max_cycles=CYCLES)
    aec = partial(E.env, name, max_cycles=CYCLES)
    parallel_api_test(par(), num_cycles=CYCLES)
    parallel_seed_test(par, num_cycles=CYCLES)
    api_test(aec(), num_cycles=CYCLES)
    seed_test(aec, num_cycles=CYCLES)
    max_cycles_test(types.SimpleNamespace(parallel_env=partial(E.parallel_env, name), env=partial(E.env, name)))
    e = par(render_mode="rgb_array")
    e.reset(seed=1)
    img = e.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3 and img.std() > 0
    e.close()


def test_render_test_and_human_mode_listed():
    render_test(lambda render_mode=None: E.env(max_cycles=CYCLES, render_mode=render_mode))


def test_spaces_are_the_same_objects_and_observations_match_dtype():
    e = E.parallel_env(max_cycles=5)
    obs, _ = e.reset(seed=0)
    for a in e.agents:
        assert e.observation_space(a) is e.observation_space(a) and e.action_space(a) is e.action_space(a)
        assert obs[a].dtype == e.observation_space(a).dtype and e.observation_space(a).contains(obs[a])
    _, _, terms, truncs, _ = e.step({a: e.action_space(a).sample() for a in e.agents})
    assert all(type(v) is bool for v in list(terms.values()) + list(truncs.values()))


def test_observation_holds_own_heading_and_neighbours_messages_only():
    e = E.parallel_env(max_cycles=5, set=["agents[0].sensors.compass.noise=0"])
    obs, _ = e.reset(seed=0)
    lay = e._layouts["robot_0"]
    (compass,) = [b for b in lay.blocks if b.name == "compass"]
    (inbox,) = [b for b in lay.blocks if b.name == "inbox_HeadingMsg"]
    h0 = e.sim.world.states[0][:, 2].copy()
    nbrs = e.sim.graph().neighbours(0)
    assert np.isclose(obs["robot_0"][compass.start], h0[0], atol=1e-6)
    assert obs["robot_0"][inbox.start:inbox.stop].sum() == 0  # nothing received before the first send
    obs, *_ = e.step({a: e.expert_action(a) for a in e.agents})
    rows = obs["robot_0"][inbox.start:inbox.stop].reshape(-1, 2)
    got = rows[rows[:, 0] == 1, 1]
    assert len(nbrs) >= 1
    assert np.allclose(got, h0[nbrs][: len(rows)], atol=1e-6)  # the neighbours' headings of step 0, by sender


def test_expert_policy_reduces_spread_and_random_does_not_as_much():
    def episode(policy):
        e = E.parallel_env(max_cycles=60)
        e.reset(seed=3)
        ret = 0.0
        while e.agents:
            acts = {a: policy(e, a) for a in e.agents}
            _, r, *_ = e.step(acts)
            ret += r[next(iter(r))]
        e.close()
        return ret

    expert = episode(lambda e, a: e.unwrapped.expert_action(a))
    rnd = episode(lambda e, a: e.action_space(a).sample())
    assert expert > rnd


def test_learners_select_agents_and_bad_names_are_errors():
    e = E.parallel_env(learners=["robot_0", "robot_3"], max_cycles=3)
    assert e.possible_agents == ["robot_0", "robot_3"]
    with pytest.raises(ValueError, match="learners: 'nobody'"):
        E.parallel_env(learners=["nobody"])
    with pytest.raises(config.ConfigError, match="comms.loss"):
        E.parallel_env(comms__loss=2.0)


def test_reset_seed_reproduces_noise_and_links():
    def roll(seed):
        e = E.parallel_env(max_cycles=10, comms__loss=0.3, set=["agents[0].sensors.compass.noise=0.05"])
        obs, _ = e.reset(seed=seed)
        out = [obs["robot_0"]]
        while e.agents:
            obs, *_ = e.step({a: e.expert_action(a) for a in e.agents})
            out.append(obs.get("robot_0", out[-1]))
        return np.stack(out)

    assert np.array_equal(roll(5), roll(5)) and not np.array_equal(roll(5), roll(6))


def test_supersuit_vectorised_rollout():
    ss = pytest.importorskip("supersuit")
    e = E.parallel_env(max_cycles=8)
    vec = ss.pettingzoo_env_to_vec_env_v1(e)
    vec = ss.concat_vec_envs_v1(vec, 2, num_cpus=0, base_class="gymnasium")
    obs, _ = vec.reset(seed=0)
    assert obs.shape == (2 * len(e.possible_agents), e.observation_space("robot_0").shape[0])
    for _ in range(10):
        obs, rew, term, trunc, _ = vec.step(np.stack([vec.action_space.sample() for _ in range(obs.shape[0])]))
    assert obs.dtype == np.float32 and np.all(np.isfinite(rew))
    vec.close()


@pytest.mark.slow
def test_example_rollout_prints_both_returns_and_expert_wins():
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[3]
    r = subprocess.run([sys.executable, str(root / "examples" / "pettingzoo_rollout.py"), "--cycles", "40"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    ret = {line.split()[1]: float(line.rsplit(" ", 1)[1]) for line in r.stdout.splitlines()}
    assert set(ret) == {"random", "expert"} and ret["expert"] > ret["random"]


def test_a_scenario_that_cannot_be_an_env_says_so():
    with pytest.raises(ValueError, match="map_merging.*cannot be a PettingZoo env: the robots stay where they are"):
        E.parallel_env("map_merging")


@pytest.mark.parametrize("name", by_weight(env_scenarios()))
def test_module_docstring_documents_each_scenarios_observation_table(name):
    from swarm.env.observation import scenario_tables

    assert scenario_tables(name) in E.__doc__, f"regenerate: python -m swarm.env.observation {name}"
