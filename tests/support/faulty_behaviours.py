"""Behaviours that fail on purpose, for the executor tests (registered from outside `agents`)."""

from __future__ import annotations

import os
import time

import msgspec
import numpy as np

from agents.base import Behaviour, Decision
from swarm.registry import register_behaviour


@register_behaviour
class Faulty(Behaviour):
    """Drives straight; agent `victim` fails at step `at` by raising, exiting or hanging, or
    cannot start (``how: reset``: its reset raises, as on an image it cannot use)."""

    name = "test_faulty"

    class Params(msgspec.Struct, forbid_unknown_fields=True):
        victim: int = 1
        at: int = 3
        how: str = "raise"
        sleep: float = 0.0

    def reset(self, spec, rng):
        super().reset(spec, rng)
        if self.params.how == "reset" and spec.index == self.params.victim:
            raise ValueError("deliberate failure at reset for the test")

    def step(self, obs, inbox):
        if self.params.sleep:
            time.sleep(self.params.sleep)
        if self.spec.index == self.params.victim and obs.k == self.params.at:
            if self.params.how == "raise":
                raise RuntimeError("deliberate failure for the test")
            if self.params.how == "exit":
                os._exit(7)
        return Decision(action=np.array([0.1, 0.0]))
