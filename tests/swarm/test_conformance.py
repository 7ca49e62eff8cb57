"""The conformance kit catches broken behaviours, and every shipped scenario passes it."""

from __future__ import annotations

import numpy as np
import pytest

from agents.base import Behaviour, Decision
from swarm_factories import by_weight, composed_raw, consensus_raw
from swarm import config
from swarm.check import BehaviourCheckError, check_behaviour
from swarm.registry import register_behaviour, scenario_files


@register_behaviour
class UsesGlobalRandom(Behaviour):
    name = "test_global_random"

    def step(self, obs, inbox):
        return Decision(action=np.array([0.1, np.random.uniform(-1, 1)]))


@register_behaviour
class MutatesObservation(Behaviour):
    name = "test_mutates_obs"

    def step(self, obs, inbox):
        obs["compass"].heading = 0.0
        return Decision(action=np.zeros(2))


def _scenario(behaviour):
    raw = consensus_raw(n=2, steps=3)
    raw["agents"][0]["behaviour"] = behaviour
    raw["agents"][0]["params"] = {}
    return config.validate(raw)


@pytest.mark.parametrize("name,match", [("test_global_random", "not deterministic"), ("test_mutates_obs", "modified its observation")])
def test_kit_catches_broken_behaviours(name, match):
    with pytest.raises(BehaviourCheckError, match=match):
        check_behaviour(_scenario(name), steps=3)


def test_heading_consensus_passes():
    assert check_behaviour("heading_consensus", steps=5) == 5 * 12


@pytest.mark.parametrize("name", by_weight(sorted(scenario_files())))
def test_every_shipped_scenario_passes_the_kit(name):
    assert check_behaviour(name, steps=3) > 0


def test_a_composition_passes_the_kit_and_a_broken_layer_is_caught():
    assert check_behaviour(config.validate(composed_raw(steps=12)), steps=12) == 4 * 12
    raw = consensus_raw(n=2, steps=3)
    raw["agents"][0].update(behaviour=["heading_consensus", "test_global_random"], params={})
    with pytest.raises(BehaviourCheckError, match="not deterministic"):
        check_behaviour(config.validate(raw), steps=3)
