"""A behaviour that misbehaves on purpose, for the fault tests (registered from outside `agents`).

Every agent drives straight at 0.1 m/s; agent ``victim`` misbehaves from step ``at`` on, as
``how`` says: ``raise`` (its step raises), ``exit`` (its process exits with code 7), ``hang``
(its step never returns), ``shape`` (an action of three numbers), ``nan`` / ``inf`` (a non-finite
action), ``words`` (an action that is not numbers).
"""

from __future__ import annotations

import os
import time

import msgspec
import numpy as np

from agents.base import Behaviour, Decision
from swarm.registry import register_behaviour

HOWS = ("raise", "exit", "hang", "shape", "nan", "inf", "words")


@register_behaviour
class Misbehaving(Behaviour):
    """Drives straight; agent `victim` misbehaves from step `at` on (see the module docstring)."""

    name = "test_misbehaving"

    class Params(msgspec.Struct, forbid_unknown_fields=True):
        victim: int = 1
        at: int = 3
        how: str = "raise"
        sleep: float = 0.0  # seconds every step takes (to give a test time to act mid-run)

    def step(self, obs, inbox):
        if self.params.sleep:
            time.sleep(self.params.sleep)
        action = np.array([0.1, 0.0])
        if self.spec.index == self.params.victim and obs.k >= self.params.at:
            how = self.params.how
            if how == "raise":
                raise RuntimeError("deliberate failure for the test")
            if how == "exit":
                os._exit(7)
            if how == "hang":
                time.sleep(3600)
            action = {"shape": np.array([0.1, 0.0, 0.0]), "nan": np.array([np.nan, 0.0]),
                      "inf": np.array([0.1, np.inf]), "words": "forward"}[how]
        return Decision(action=action)
