"""Conformance kit for behaviours: run it on your own behaviour's scenario.

``check_behaviour(scenario, steps)`` runs the scenario for a few ticks in-process, recording every
agent's (observation, inbox), then replays those inputs into fresh instances and checks that each
behaviour

- is deterministic: the same spec, seed and inputs give the same decisions, to the bit, even
  when numpy's global random state differs (all randomness must come from the rng of ``reset``);
- is pure on its inputs: it does not modify the observation or the messages it is given;
- speaks in records: its decisions, messages and info survive the byte codec unchanged (what
  crosses process boundaries on the ``processes`` and ``ray`` executors);
- declares strict parameters: ``Params`` rejects an unknown key;
- with a batched step (``step_batch``, agents/base.py): each agent's row of the run's batched
  step is, to the bit, the decision its own ``step`` gives on the same inputs.

It raises :class:`BehaviourCheckError` naming the agent, the step and the rule broken.

Example::

    from swarm.check import check_behaviour
    check_behaviour("heading_consensus", steps=10)
"""

from __future__ import annotations

from typing import Any

import msgspec
import numpy as np

from agents.base import Decision
from comms.messages import decode, encode
from swarm import config
from swarm.registry import behaviour, spec_behaviour_class
from swarm.runtime.executors import InProcess, agent_rng


class BehaviourCheckError(AssertionError):
    """A behaviour broke one of the rules of agents/base.py."""


class _Recorder(InProcess):
    """Keeps every agent's observation and inbox of every step, as bytes (one record per agent)."""

    def step(self, obs, inboxes):
        self.log.append(([encode(o) for o in obs], [encode(box) for box in inboxes]))
        out = super().step(obs, inboxes)
        rows = {}
        for b in getattr(out, "batches", ()):  # decisions of batched groups, as the run made them
            for i in (np.flatnonzero(b.live) + b.lo).tolist():
                rows[i] = encode(out[i])
        self.batch_rows.append(rows)
        return out


def _same(a: Any, b: Any) -> bool:
    return encode(a) == encode(b)


def check_behaviour(scenario: str | config.Scenario, steps: int = 10, overrides: tuple[str, ...] = ()) -> int:
    """Check every behaviour of ``scenario`` over ``steps`` ticks; returns the decisions checked.

    The determinism check reseeds numpy's global RNG between the two replicas (a behaviour that
    draws from it, not from its own generator, then decides differently); the caller's global RNG
    state is restored on return."""
    state = np.random.get_state()
    try:
        return _check_behaviour(scenario, steps, overrides)
    finally:
        np.random.set_state(state)


def _check_behaviour(scenario: str | config.Scenario, steps: int, overrides: tuple[str, ...]) -> int:
    from swarm.runtime.tick import Simulation

    sc = config.load(scenario, overrides) if isinstance(scenario, str) else scenario
    ex = _Recorder()
    ex.log, ex.batch_rows = [], []
    sim = Simulation(sc, executor=ex)
    sim.reset()
    try:
        for _ in range(steps):
            sim.step()
    finally:
        sim.close()
    for f in ex.failures:
        raise BehaviourCheckError(f"{f.agent}: raised during the run: {f.error}")
    checked = 0
    for spec in sim.specs:
        cls = spec_behaviour_class(spec)
        layers = [(behaviour(r.name), spec.params.get(r.name, {})) for r in spec.layers] or [(cls, spec.params)]
        for c, params in layers:
            try:
                msgspec.convert({**params, "__no_such_param__": 1}, c.Params)
            except msgspec.ValidationError:
                pass
            else:
                raise BehaviourCheckError(f"{c.name}: Params accepts unknown keys (use forbid_unknown_fields=True)")
        a, b = cls(), cls()
        a.reset(spec, agent_rng(sc.seed, spec.index))
        np.random.seed(12345)
        b.reset(decode(encode(spec)), agent_rng(sc.seed, spec.index))
        for k, (obs_bytes, inbox_bytes) in enumerate(ex.log):
            i = spec.index
            obs_a, inbox_a = decode(obs_bytes[i]), decode(inbox_bytes[i])
            obs_b, inbox_b = decode(obs_bytes[i]), decode(inbox_bytes[i])
            np.random.seed(k)
            da = a.step(obs_a, inbox_a)
            np.random.seed(k + 999)
            db = b.step(obs_b, inbox_b)
            where = f"{spec.id} ({spec.behaviour}) at step {k}"
            if not isinstance(da, Decision):
                raise BehaviourCheckError(f"{where}: step returned {type(da).__name__}, expected a Decision")
            if not _same(da, db):
                raise BehaviourCheckError(f"{where}: not deterministic (same inputs and seed gave different decisions; "
                                          "draw randomness only from the rng given to reset)")
            if encode(obs_a) != obs_bytes[i] or encode(inbox_a) != inbox_bytes[i]:
                raise BehaviourCheckError(f"{where}: modified its observation or inbox in place")
            made = ex.batch_rows[k].get(i)
            if made is not None and made != encode(da):
                raise BehaviourCheckError(f"{where}: its batched step (step_batch) gave another decision than its step "
                                          "on the same inputs")
            back = decode(encode(da))
            if encode(back) != encode(da):
                raise BehaviourCheckError(f"{where}: its decision does not survive the byte codec unchanged")
            checked += 1
    return checked
