"""Executors: where ``behaviour.step`` runs. They differ in nothing else (DESIGN.md).

Every executor is built from the agents' specs and seeds, and answers ``step(obs, inboxes)`` with
one :class:`~agents.base.Decision` per agent, or None for an agent that is out of the run.
``step`` is ``submit`` then ``collect``: an executor whose agents run elsewhere (processes, Ray)
hands the observations out in ``submit`` and returns at once, so the tick can do work that does
not depend on the decisions while the agents think. An
agent whose behaviour raises (or whose process dies, or whose action the tick rejects) is
reported in ``failures`` with its id and traceback; the tick then stops the run or carries on
without it, as the scenario says.

Batched groups (inprocess): a group whose behaviour has ``step_batch`` (agents/base.py) is
stepped in one call over all its agents, from its stacked observations and columnar inbox;
``step`` then returns :class:`Decisions`, which keeps that group's :class:`~agents.batch.BatchDecision`
and makes each agent's Decision only when it is read (the tick reads the batch itself: actions,
outbox columns, events). A batched step that raises is replaced, for that tick, by the agents'
own steps, so a failure names its agent; ``InProcess(batched=False)`` steps every agent alone
(the reference the batched path equals, to the bit).
"""

from __future__ import annotations

import traceback
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from agents.base import AgentSpec, Decision
from agents.batch import BatchDecision
from agents.observations import Observation
from comms.columns import MessageColumns, columnar_inbox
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


@dataclass
class Batch:
    """One batched group's decisions: agents lo..hi-1, ``live[j]`` whether row j's decision
    stands (False: the agent was out of the run, or the tick rejected its action)."""

    lo: int
    hi: int
    decision: BatchDecision
    live: np.ndarray


_LAZY = object()


class Decisions(Sequence):
    """Every agent's decision at one step (a Decision, or None for an agent out of the run); the
    rows of batched groups stay in their :class:`Batch` until read."""

    def __init__(self, n: int, ids: Sequence[str]) -> None:
        self._items: list[Any] = [None] * n
        self.ids = ids
        self.batches: list[Batch] = []
        self.singles: set[int] = set()  # agents outside every batch that were given a decision

    def __len__(self) -> int:
        return len(self._items)

    def add_batch(self, batch: Batch) -> None:
        self.batches.append(batch)
        live = np.flatnonzero(batch.live) + batch.lo
        for i in live.tolist():
            self._items[i] = _LAZY

    def _batch_of(self, i: int) -> Batch:
        return next(b for b in self.batches if b.lo <= i < b.hi)

    def __getitem__(self, i):  # type: ignore[override]
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        i = range(len(self._items))[i]
        d = self._items[i]
        if d is _LAZY:
            b = self._batch_of(i)
            d = self._items[i] = b.decision.decision(i - b.lo, self.ids)
        return d

    def __setitem__(self, i: int, d: Decision | None) -> None:
        """Set agent i's decision (None: drop it, e.g. an action the tick rejected)."""
        single = True
        for b in self.batches:
            if b.lo <= i < b.hi:
                b.live[i - b.lo] = d is not None and b.live[i - b.lo]
                single = False
        if single and d is not None:
            self.singles.add(i)
        self._items[i] = d


def _alone(decisions: Decisions) -> list[tuple[int, Decision]]:
    """(index, decision) of the agents outside every batch that have one, in agent order."""
    items = decisions._items
    return [(i, items[i]) for i in sorted(decisions.singles) if items[i] is not None]


def outboxes_of(decisions: Sequence[Decision | None]) -> tuple[list[list[Message]], list[MessageColumns]]:
    """Per-agent outboxes (message objects) and the batched groups' message columns (senders as
    agent indices, rows of dropped decisions removed), for the router."""
    if not isinstance(decisions, Decisions):
        return [d.outbox if d is not None else [] for d in decisions], []
    boxes: list[Any] = [()] * len(decisions)
    for i, d in _alone(decisions):
        boxes[i] = d.outbox
    columns = []
    for b in decisions.batches:
        everyone = b.lo == 0 and bool(b.live.all())  # rows are agent indices already, none dropped
        for block in b.decision.outbox:
            if everyone:
                columns.append(block)
                continue
            keep = b.live[block.senders]
            columns.append(block.take(keep, senders=block.senders[keep] + b.lo))
    return boxes, columns


def events_of(decisions: Sequence[Decision | None]) -> list[tuple[int, str]]:
    """(agent index, event) of every decision, in agent order, each agent's in its order."""
    if not isinstance(decisions, Decisions):
        return [(i, e) for i, d in enumerate(decisions) if d is not None for e in d.events]
    out = [(i, e) for i, d in _alone(decisions) for e in d.events]
    for b in decisions.batches:
        out.extend((b.lo + j, e) for j, e in b.decision.events if b.live[j])
    out.sort(key=lambda ie: ie[0])  # stable: each agent's events keep their order
    return out


class InProcess(Executor):
    """All behaviours in the caller's process, stepped in agent order; a group whose behaviour
    has ``step_batch`` in one call (``batched=False``: every agent alone)."""

    name = "inprocess"

    def __init__(self, batched: bool = True) -> None:
        super().__init__()
        self.batched = batched
        self.batch_errors: list[str] = []

    def start(self, specs: list[AgentSpec], seed: int) -> None:
        from swarm.registry import spec_behaviour_class

        self.specs = specs
        self.ids = [s.id for s in specs]
        self.index = {a: i for i, a in enumerate(self.ids)}
        self.behaviours = []
        self.active = np.ones(len(specs), dtype=bool)
        for spec in specs:
            b = spec_behaviour_class(spec)()
            try:
                b.reset(spec, agent_rng(seed, spec.index))
            except Exception as e:
                raise AgentStartError(f"{spec.id} ({spec.behaviour}) cannot start: {type(e).__name__}: {e}") from e
            self.behaviours.append(b)
        self.groups = self._batch_groups() if self.batched else []
        grouped = np.zeros(len(specs), bool)
        for lo, hi in self.groups:
            grouped[lo:hi] = True
        self.alone = np.flatnonzero(~grouped).tolist()

    def _batch_groups(self) -> list[tuple[int, int]]:
        """(lo, hi) of each run of agents of one scenario group whose behaviour has step_batch."""
        out: list[tuple[int, int]] = []
        lo = 0
        for i in range(1, len(self.specs) + 1):
            if i == len(self.specs) or self.specs[i].group != self.specs[lo].group:
                if type(self.behaviours[lo]).step_batch is not None:
                    out.append((lo, i))
                lo = i
        return out

    def step(self, obs: list[Observation], inboxes: list[list[Message]]) -> list[Decision | None]:
        self.failures = []
        out = Decisions(len(self.behaviours), self.ids)
        alone = self.alone
        for lo, hi in self.groups:
            batch = self._step_batch(lo, hi, obs, inboxes)
            if batch is None:
                alone = sorted(alone + list(range(lo, hi)))
            elif batch.live.any():
                out.add_batch(batch)
        for i in alone:
            if not self.active[i]:
                continue
            b = self.behaviours[i]
            try:
                d = b.step(obs[i], inboxes[i])
                if not isinstance(d, Decision):
                    raise TypeError(f"step returned {type(d).__name__}, expected a Decision")
                out[i] = d
            except Exception:
                self.active[i] = False
                self.failures.append(AgentFailure(i, self.specs[i].id, traceback.format_exc()))
        return out

    def _step_batch(self, lo: int, hi: int, obs: Sequence[Observation], inboxes: Sequence[list[Message]]) -> Batch | None:
        """Agents lo..hi-1 in one batched step, or None (no stacked observations, or it raised:
        the traceback is kept in ``batch_errors``) to step them one by one."""
        stacked = obs.stacked(lo, hi) if hasattr(obs, "stacked") else None
        if stacked is None:
            return None
        agents = self.behaviours[lo:hi]
        try:
            d = type(agents[0]).step_batch(agents, stacked, columnar_inbox(inboxes, lo, hi, self.ids, self.index))
            if not isinstance(d, BatchDecision):
                raise TypeError(f"step_batch returned {type(d).__name__}, expected a BatchDecision")
            if len(d.action) != hi - lo:
                raise ValueError(f"step_batch returned {len(d.action)} actions for {hi - lo} agents")
        except Exception:
            self.batch_errors.append(traceback.format_exc())
            return None
        return Batch(lo, hi, d, self.active[lo:hi].copy())

