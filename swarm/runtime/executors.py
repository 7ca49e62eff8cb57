"""Executors: where ``behaviour.step`` runs. They differ in nothing else (DESIGN.md).

Every executor is built from the agents' specs and seeds, and answers ``step(obs, inboxes)`` with
one :class:`~agents.base.Decision` per agent, or None for an agent that is out of the run.
``step`` is ``submit`` then ``collect``: an executor whose agents run elsewhere (processes, Ray)
hands the observations out in ``submit`` and returns at once, so the tick can do work that does
not depend on the decisions while the agents think. An
agent whose behaviour raises (or whose process dies, or whose action the tick rejects) is
reported in ``failures`` with its id and traceback; the tick then stops the run or carries on
without it, as the scenario says.
"""

from __future__ import annotations

import traceback
from dataclasses import dataclass

import numpy as np

from agents.base import AgentSpec, Decision
from agents.observations import Observation
from comms.messages import Message


class AgentStartError(ValueError):
    """An agent's behaviour could not start (its reset raised): a scenario mistake, one line."""


@dataclass(frozen=True)
class AgentFailure:
    index: int
    agent: str
    error: str


def agent_rng(seed: int, index: int) -> np.random.Generator:
    """Each agent's own generator, the same on every executor."""
    return np.random.default_rng(np.random.SeedSequence([seed, 100, index]))


class Executor:
    """Base: ``start``, ``step``, ``close``; ``failures`` collects what went wrong at a step."""

    name = ""

    def __init__(self) -> None:
        self.failures: list[AgentFailure] = []
        self.active: np.ndarray = np.zeros(0, dtype=bool)

    def start(self, specs: list[AgentSpec], seed: int) -> None:
        raise NotImplementedError

    def step(self, obs: list[Observation], inboxes: list[list[Message]]) -> list[Decision | None]:
        raise NotImplementedError

    def submit(self, obs: list[Observation], inboxes: list[list[Message]]) -> None:
        """Hand this tick's observations and inboxes to the agents (default: keep them for collect)."""
        self._submitted = (obs, inboxes)

    def collect(self) -> list[Decision | None]:
        """The decisions of the observations last submitted."""
        obs, inboxes = self._submitted
        del self._submitted
        return self.step(obs, inboxes)

    def close(self) -> None:
        pass

    def _fail(self, i: int, error: str) -> None:
        """Take agent i out of the run and report it (once)."""
        if self.active[i]:
            self.active[i] = False
            self.failures.append(AgentFailure(i, self.specs[i].id, error))

    def reject(self, i: int, error: str) -> None:
        """Take agent i out of the run for a decision the tick cannot use (an invalid action):
        reported in ``failures`` like an agent that raised."""
        self._fail(i, error)

    def _abort_start(self, what: str) -> None:
        """An agent that cannot even start is a broken scenario: close everything and raise one
        AgentStartError naming each failed agent with the last line of its error."""
        if not self.failures:
            return
        errors = "; ".join(f"{f.agent}: {f.error.strip().splitlines()[-1]}" for f in self.failures)
        failures = self.failures
        self.close()
        self.failures = failures
        raise AgentStartError(f"{what}: {errors}")

    def __enter__(self) -> "Executor":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class RemoteExecutor(Executor):
    """An executor whose agents run elsewhere (processes, Ray): ``submit`` hands the frames out
    and returns, ``collect`` reads the answers; ``step`` is the two.

    Sensing where the agents run: ``planes`` (the scenario's ``world.planes``, set before
    ``start``) is the scene the agents' processes render their images from, and ``submit`` takes
    each agent's render jobs (swarm.sensing.images), done there before its step."""

    planes: list = []

    def step(self, obs: list[Observation], inboxes: list[list[Message]], jobs: list[list] | None = None) -> list[Decision | None]:
        self.submit(obs, inboxes, jobs)
        return self.collect()

    def submit(self, obs: list[Observation], inboxes: list[list[Message]], jobs: list[list] | None = None) -> None:
        raise NotImplementedError

    def collect(self) -> list[Decision | None]:
        raise NotImplementedError


class InProcess(Executor):
    """All behaviours in the caller's process, stepped in agent order."""

    name = "inprocess"

    def start(self, specs: list[AgentSpec], seed: int) -> None:
        from swarm.registry import spec_behaviour_class

        self.specs = specs
        self.behaviours = []
        self.active = np.ones(len(specs), dtype=bool)
        for spec in specs:
            b = spec_behaviour_class(spec)()
            try:
                b.reset(spec, agent_rng(seed, spec.index))
            except Exception as e:
                raise AgentStartError(f"{spec.id} ({spec.behaviour}) cannot start: {type(e).__name__}: {e}") from e
            self.behaviours.append(b)

    def step(self, obs: list[Observation], inboxes: list[list[Message]]) -> list[Decision | None]:
        self.failures = []
        out: list[Decision | None] = []
        for i, b in enumerate(self.behaviours):
            if not self.active[i]:
                out.append(None)
                continue
            try:
                d = b.step(obs[i], inboxes[i])
                if not isinstance(d, Decision):
                    raise TypeError(f"step returned {type(d).__name__}, expected a Decision")
                out.append(d)
            except Exception:
                self.active[i] = False
                self.failures.append(AgentFailure(i, self.specs[i].id, traceback.format_exc()))
                out.append(None)
        return out

