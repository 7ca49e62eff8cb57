"""The swarm scenarios as a PettingZoo ParallelEnv (written directly, not converted from AEC).

=================  ==========================================================================
agents             ``<group>_<index>`` of the learners (``learners``: agent ids or group
                   names; default: the scenario's ``env.learners``, else its first group
                   whose agents observe anything)
actions            Box(body limits), float32: (v, w) for a unicycle, wheel speeds for a
                   differential drive, (thrust, torques) for a quadrotor, ... (the body's units)
observations       Box float32 from the agent's own sensors and inbox only; the layout per
                   scenario is in swarm/env/observation.py (``scenario_tables``)
rewards            team reward ``env.reward_scale * metric`` of the scenario's ``env.reward``
                   metric (e.g. -heading_spread), 0 when the scenario names none
terminations       when the reward metric falls below ``env.terminate_below``; a learner whose
                   body leaves its valid region (below the ground, a flipped quadrotor: the
                   world halts it) is terminated, ``infos[agent]["terminated"]`` says why
truncations        after ``max_cycles`` steps (default: the scenario's ``sim.steps``); every
                   learner when another agent fails (its behaviour or its body) and the
                   scenario says ``sim.on_agent_failure: stop`` (``infos[agent]["truncated"]``)
infos              ``metrics`` (the scenario's metrics, None when undefined), and the keys above
render_mode        "rgb_array": top-down HxWx3 uint8; "human": the live viser view on 127.0.0.1
=================  ==========================================================================

The learners' behaviours keep running: they still handle their agent's messages (what the robot
says to its neighbours), and their action for the current observation is the expert action,
``env.unwrapped.expert_action(agent)``. Only the learners' actions come from the policy; every
other agent (a leader, a flying camera) acts by its scenario behaviour. An agent left out of
``actions`` (or given None) acts by its behaviour.

The learner owns its body: when the behaviour beside it fails (the policy drove the robot where
the scenario's law cannot compute), the episode goes on, ``infos[agent]["behaviour_error"]``
holds the error's last line from then on, the agent sends no more messages and
``expert_action`` returns None. ``step`` never raises because a behaviour failed.

Overrides: keyword arguments set scenario fields, with ``__`` for dots
(``comms__loss=0.2``, ``agents__0__count=4``), or pass ``set=["comms.loss=0.2"]``.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from swarm import config
from swarm.env.observation import goal_image
from swarm.runtime.events import BODY_HALTED


def _override_list(overrides: dict[str, Any]) -> list[str]:
    sets = list(overrides.pop("set", []) or [])
    for key, value in overrides.items():
        path = ".".join(f"[{p}]" if p.isdigit() else p for p in key.split("__")).replace(".[", "[")
        sets.append(f"{path}={value!r}" if isinstance(value, str) else f"{path}={value}")
    return sets


class SwarmParallelEnv(ParallelEnv):
    """A scenario as a PettingZoo ParallelEnv; see the module docstring."""

    metadata = {"name": "swarm_v0", "render_modes": ["rgb_array", "human"], "is_parallelizable": True, "render_fps": 10}

    def __init__(self, scenario: str = "heading_consensus", learners: list[str] | None = None,
                 max_cycles: int | None = None, render_mode: str | None = None, **overrides: Any) -> None:
        super().__init__()
        if render_mode not in (None, "rgb_array", "human"):
            raise ValueError(f"render_mode: expected None, 'rgb_array' or 'human', got {render_mode!r}")
        self.render_mode = render_mode
        self.scenario = config.load(scenario, _override_list(dict(overrides)))
        sc = self.scenario
        if sc.env.unavailable:
            raise ValueError(f"scenario {sc.name!r} cannot be a PettingZoo env: {sc.env.unavailable}")
        if sc.env.reward is not None and sc.env.reward not in sc.metrics:
            raise config.ConfigError(f"env.reward: {sc.env.reward!r} is not among the scenario's metrics {sc.metrics}")
        ids, groups = [], {}
        for g in sc.agents:
            for j in range(g.count):
                ids.append(f"{g.group}_{j}")
                groups[ids[-1]] = g
        from swarm.env.observation import layouts_for

        layouts = layouts_for(sc)
        default = [next((g.group for g in sc.agents if layouts[g.group].size > 0), sc.agents[0].group)]
        wanted = learners if learners is not None else (sc.env.learners or default)
        chosen = []
        for w in wanted:
            if w in groups:
                chosen.append(w)
            elif any(g.group == w for g in sc.agents):
                chosen.extend(a for a in ids if groups[a].group == w)
            else:
                raise ValueError(f"learners: {w!r} is neither an agent id nor a group of {sc.name!r} "
                                 f"(groups: {[g.group for g in sc.agents]})")
        self.possible_agents = [a for a in ids if a in set(chosen)]
        if not self.possible_agents:
            raise ValueError(f"learners: scenario {sc.name!r} has no agent for the policy to control")
        empty = [a for a in self.possible_agents if layouts[groups[a].group].size == 0]
        if empty:
            raise ValueError(f"learners: {empty[0]} has no sensor and receives no numeric message: nothing to observe")
        self._index = {a: ids.index(a) for a in ids}
        self.max_cycles = max_cycles if max_cycles is not None else sc.sim.steps
        if self.max_cycles < 1:
            raise ValueError(f"max_cycles: expected an integer >= 1, got {max_cycles!r}")
        from swarm.world.bodies import make_body

        self._layouts, self._obs_spaces, self._act_spaces = {}, {}, {}
        for g in sc.agents:
            lay = layouts[g.group]
            body = make_body(g.body["kind"], {k: v for k, v in g.body.items() if k != "kind"})
            obs_space = spaces.Box(lay.low, lay.high, dtype=np.float32)
            act_space = spaces.Box(body.action_low.astype(np.float32), body.action_high.astype(np.float32), dtype=np.float32)
            for j in range(g.count):
                a = f"{g.group}_{j}"
                self._layouts[a] = lay
                self._obs_spaces[a] = obs_space
                self._act_spaces[a] = act_space
        self.agents: list[str] = []
        self.sim = None
        self._viewer = None
        self._next_seed = sc.seed

    # -- spaces ----------------------------------------------------------------------------
    def observation_space(self, agent: str) -> spaces.Box:
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self._act_spaces[agent]

    # -- episode ---------------------------------------------------------------------------
    def reset(self, seed: int | None = None, options: dict | None = None):
        from swarm.runtime.tick import Simulation

        if self.sim is not None:
            self.sim.close()
        if seed is None:
            seed = self._next_seed
        self._next_seed = int(np.random.default_rng(seed).integers(2**31))
        sc = copy.deepcopy(self.scenario)
        sc.seed = int(seed)
        sc.sim.on_agent_failure = "continue"  # the env decides what a failure ends (see _outcomes)
        observers = []
        if self.render_mode == "human":
            from swarm.viz.live import LiveViewer

            # a viewer observes one simulation: the previous one closed with its simulation
            self._viewer = LiveViewer(host="127.0.0.1", port=8080)
            observers.append(self._viewer)
        self.sim = Simulation(sc, observers=observers, learners=frozenset(self._index[a] for a in self.possible_agents))
        self.sim.reset()
        self.cycles = 0
        self.agents = list(self.possible_agents)
        self._out: dict[int, str] = {}  # agents out of the run (not learners), with why
        self._last_graph = self.sim.graph()
        self._pending = self.sim.decide()
        return self._observations(), {a: self._errors(a) for a in self.agents}

    def _errors(self, agent: str) -> dict[str, str]:
        err = self.sim.behaviour_errors.get(self._index[agent])
        return {"behaviour_error": err} if err is not None else {}

    def _observations(self) -> dict[str, np.ndarray]:
        p = self._pending
        out = {}
        for a in self.agents:
            i = self._index[a]
            out[a] = self._layouts[a].encode(p.obs[i], p.inbox[i], goal_image(self.sim.specs[i]))
        return out

    def step(self, actions: dict[str, np.ndarray | None]):
        given = {}
        for a, act in actions.items():
            if a not in self._index or a not in self.agents:
                raise ValueError(f"actions: {a!r} is not a live agent of this env (agents: {self.agents})")
            if act is not None:
                given[self._index[a]] = np.clip(np.asarray(act, dtype=np.float64).reshape(-1),
                                                self._act_spaces[a].low, self._act_spaces[a].high)
        result = self.sim.finish(self._pending, given)
        self._last_graph = result.graph
        self.cycles += 1
        opts = self.scenario.env
        value = result.metrics.get(opts.reward) if opts.reward else None
        reward = float(opts.reward_scale * value) if value is not None and np.isfinite(value) else 0.0
        done = bool(opts.terminate_below is not None and value is not None and value < opts.terminate_below)
        self._pending = self.sim.decide()
        live = self.agents
        stopped = self._outcomes(result.events + self._pending.events)
        faults = self.sim.world.faults
        rewards = {a: reward for a in live}
        terminations = {a: bool(done or self._index[a] in faults) for a in live}
        truncations = {a: bool(self.cycles >= self.max_cycles or stopped) for a in live}
        observations = self._observations()
        metrics = {k: (v if np.isfinite(v) else None) for k, v in result.metrics.items()}
        infos = {a: {"metrics": dict(metrics), **self._errors(a)} for a in live}
        for a in live:
            if self._index[a] in faults:
                infos[a]["terminated"] = BODY_HALTED.text(reason=faults[self._index[a]])
            elif stopped:
                infos[a]["truncated"] = stopped
        self.agents = [a for a in live if not (terminations[a] or truncations[a])]
        return observations, rewards, terminations, truncations, infos

    def _outcomes(self, events: list[tuple[str, str]]) -> str:
        """Note the agents (not learners) newly out of the run; the reason when that ends the
        episode (the scenario's ``on_agent_failure: stop``), else ''."""
        why = {agent: text.splitlines()[-1] for agent, text in events}
        new = [i for i in np.flatnonzero(~self.sim.active) if i not in self.sim.learners and i not in self._out]
        for i in new:
            self._out[int(i)] = why.get(self.sim.ids[i], "out of the run")
        if new and self.scenario.sim.on_agent_failure == "stop":
            return "; ".join(f"{self.sim.ids[i]}: {self._out[int(i)]}" for i in new)
        return ""

    def expert_action(self, agent: str) -> np.ndarray | None:
        """The scenario behaviour's action for the agent's current observation (float32), or
        None when it has none (its behaviour failed: ``infos[agent]["behaviour_error"]``)."""
        d = self._pending.decisions[self._index[agent]]
        if d is None:
            return None
        space = self._act_spaces[agent]
        a = np.nan_to_num(np.asarray(d.action, dtype=np.float64))  # NaN reads as 0, as the body reads it
        return np.clip(a, space.low, space.high).astype(np.float32)

    def render(self):
        if self.render_mode is None:
            import gymnasium

            gymnasium.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        if self.render_mode == "rgb_array":
            from swarm.env.topdown import topdown

            return topdown(self.sim.world, self._last_graph, self.scenario.world.bounds)
        return None  # "human": the live viewer follows the tick by itself

    def state(self) -> np.ndarray:
        """Global state (for centralised critics): every agent's body state, concatenated."""
        return np.concatenate([x.ravel() for x in self.sim.world.states]).astype(np.float32)

    def close(self) -> None:
        if self.sim is not None:
            self.sim.close()
            self.sim = None
        self._viewer = None  # closed with its simulation
