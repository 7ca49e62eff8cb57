"""The tick: one loop, readable on one screen (DESIGN.md, "The tick").

::

    graph_k   = CommGraph.from_positions(world.positions(), range)   # switches as robots move
    obs_k     = sensing.observe(world)                               # own sensors, with noise
    inbox_k   = router.deliver(k)                                    # sent earlier, one hop only
    decisions = executor.step(obs_k, inbox_k)                        # wherever behaviours run
    links     = router.send(k, graph_k, outboxes)                    # loss and latency, seeded
    world     = world.step(actions, dt)                              # integrate the bodies
    observers.record(k, world, graph_k, decisions)                   # log, metrics, viewer

:class:`Simulation` builds everything from a validated scenario and runs that loop; ``step`` is
``finish(decide())``: ``decide`` runs the first four lines, ``finish`` the last three (the
PettingZoo env puts its learners' actions in between). ``decide`` builds graph_k while the agents
think (``executor.submit`` ... ``executor.collect``): it depends on world_k only, so the values are
those of the loop above. Seeds: one
scenario seed gives independent streams for the initial poses, the sensors' noise, the link
model and each agent, so the same scenario and seed give the same trajectories, to the bit, on
every executor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Callable, Protocol

import numpy as np

from agents.base import AgentSpec, Decision
from comms.graph import CommGraph
from comms.router import LinkModel, LinkReport, Router
from swarm.config import ConfigError, Scenario
from swarm.metrics import METRICS, MetricContext
from swarm.registry import layer_refs
from swarm.sensing.observe import Sensing
from swarm.sensing.sensors import make_sensor
from swarm.world.bodies import make_body
from swarm.world.landmarks import make_landmarks
from swarm.world.state import Group, World
from swarm.runtime.events import AGENT_FAILED, BODY_HALTED
from swarm.runtime.executors import Decisions, Executor, RemoteExecutor, events_of, outboxes_of
from swarm.runtime.factory import make_executor

STREAM_INIT, STREAM_SENSING, STREAM_LINKS, STREAM_GOALS = 1, 2, 3, 4


def stream(seed: int, which: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([seed, which]))


class Observer(Protocol):
    def start(self, sim: "Simulation") -> None: ...
    def record(self, step: "StepResult") -> None: ...
    def close(self, status: str) -> None: ...


@dataclass
class StepResult:
    """What one tick produced; observers read it."""

    k: int
    world: World
    graph: CommGraph
    decisions: list[Decision | None]
    actions: list[np.ndarray]
    links: LinkReport
    truths: list[dict[str, Any]]
    events: list[tuple[str, str]] = field(default_factory=list)
    metrics: dict[str, float] = field(default_factory=dict)
    observations: list[Any] | None = None


@dataclass
class Pending:
    """A tick half done: what every agent perceived and decided, before the world moves."""

    k: int
    graph: CommGraph
    obs: list[Any]
    inbox: list[list[Any]]
    truths: list[dict[str, Any]]
    decisions: list[Decision | None]
    events: list[tuple[str, str]]


class AgentFailed(RuntimeError):
    """The run stopped because an agent failed (``sim.on_agent_failure: stop``)."""


PLACEMENT_DRAWS = 1000  # draws per robot before a random placement with min_separation gives up


def _initial_poses(g, pose_dim: int, rng: np.random.Generator) -> np.ndarray:
    """The group's initial poses: given, or drawn uniformly in [low, high], each at least
    ``min_separation`` (planar distance) from those drawn before it. Placed robots are kept in a
    grid of cells of that size, so a draw is checked against the 3 x 3 cells around it: linear in
    the number of robots, with the same accept/reject decisions as checking every robot."""
    if g.init.poses is not None:
        return np.asarray(g.init.poses, dtype=float)
    lo, hi = np.asarray(g.init.random.low), np.asarray(g.init.random.high)
    sep = g.init.random.min_separation
    poses: list[np.ndarray] = []
    cells: dict[tuple[int, int], list[np.ndarray]] = {}
    for j in range(g.count):
        for _attempt in range(PLACEMENT_DRAWS):
            p = lo + (hi - lo) * rng.random(pose_dim)
            if sep <= 0:
                break
            cx, cy = int(np.floor(p[0] / sep)), int(np.floor(p[1] / sep))
            near = (q for dx in (-1, 0, 1) for dy in (-1, 0, 1) for q in cells.get((cx + dx, cy + dy), ()))
            if all(np.linalg.norm(p[:2] - q[:2]) >= sep for q in near):
                break
        else:
            raise ConfigError(f"group {g.group}: init.random cannot place robot {j} of {g.count} at least "
                              f"min_separation = {sep:g} m from the others in {PLACEMENT_DRAWS} draws; "
                              "widen low/high, or lower count or min_separation")
        poses.append(p)
        if sep > 0:
            cells.setdefault((cx, cy), []).append(p)
    return np.asarray(poses)


def build_world(sc: Scenario) -> World:
    """The initial world of a scenario (poses and landmarks from their own seeded streams)."""
    rng = stream(sc.seed, STREAM_INIT)
    groups, states, offset = [], [], 0
    for g in sc.agents:
        body = make_body(g.body["kind"], {k: v for k, v in g.body.items() if k != "kind"})
        groups.append(Group(g.group, body, g.count, offset))
        states.append(body.initial_state(_initial_poses(g, body.pose_dim, rng)))
        offset += g.count
    landmarks = make_landmarks(sc.world.landmarks, sc.world.descriptor_dim, rng)
    last = tuple(gr.body.stop_action(gr.count) for gr in groups)
    return World(groups=tuple(groups), states=tuple(states), landmarks=landmarks, planes=tuple(sc.world.planes),
                 last_actions=last)


def action_problem(action: Any, body) -> str | None:
    """What is wrong with an action for ``body`` (one line), or None when the body can take it:
    ``body.action_dim`` finite numbers, as a flat sequence or array."""
    want = f"a {body.kind} takes {body.action_dim} finite numbers ({', '.join(body.action_names)})"
    try:
        a = np.asarray(action, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        return f"returned an action that is not numbers ({type(action).__name__}); {want}"
    if a.shape != (body.action_dim,):
        return f"returned an action of shape {np.shape(action)}; {want}"
    if not all(map(math.isfinite, a.tolist())):
        return f"returned a non-finite action {np.array2string(a, precision=3, threshold=8)}; {want}"
    return None


def goal_matrix(body, pose: list[float]) -> np.ndarray:
    return body.pose(body.initial_state(np.asarray([pose], dtype=float)))[0]


def outage_masks(sc: Any, ids: list[str]) -> list[tuple[float, float, np.ndarray]]:
    """(start, end, agents whose links are down) of every ``comms.outages`` entry; a name that is
    neither an agent id nor a group is a ConfigError naming it."""
    groups = {g.group: [f"{g.group}_{j}" for j in range(g.count)] for g in sc.agents}
    index = {a: i for i, a in enumerate(ids)}
    out = []
    for n, o in enumerate(sc.comms.outages):
        mask = np.zeros(len(ids), dtype=bool)
        for name in o.agents:
            members = groups.get(name, [name] if name in index else None)
            if members is None:
                raise ConfigError(f"comms.outages[{n}].agents: {name!r} is neither an agent id nor a group "
                                  f"(groups: {', '.join(groups)})")
            mask[[index[a] for a in members]] = True
        out.append((float(o.start), float(o.end), mask))
    return out


class Simulation:
    """A scenario, ready to run: world, sensing, router, executor and observers."""

    def __init__(self, scenario: Scenario, executor: Executor | None = None, observers: list[Observer] | None = None,
                 learners: frozenset[int] = frozenset(), ray_address: str | None = None):
        self.scenario = scenario
        self.executor = executor
        # the Ray cluster the ``ray`` executor joins (None: a local Ray for the run)
        self.ray_address = ray_address
        self.observers = list(observers or [])
        # agents whose actions come from outside (the PettingZoo env's learners): their behaviour
        # may fail without taking their body out of the run (``behaviour_errors`` says why)
        self.learners = frozenset(learners)
        self.k = 0
        self.started = False

    # -- set-up ----------------------------------------------------------------------------
    def reset(self) -> list[AgentSpec]:
        sc = self.scenario
        self.world = build_world(sc)
        if self.executor is None:
            opts = {"timeout": sc.sim.agent_timeout} if sc.sim.executor != "inprocess" else {}
            if sc.sim.executor == "ray":
                opts["agents_per_actor"] = sc.sim.agents_per_actor
                opts["address"] = self.ray_address
            self.executor = make_executor(sc.sim.executor, **opts)
        # on the parallel executors images are rendered where the agents run (the same bytes)
        self.deferred = isinstance(self.executor, RemoteExecutor) and sc.sim.render_in == "agents"
        self.sensing = Sensing(
            [{name: make_sensor(name, p) for name, p in g.sensors.items()} for g in sc.agents],
            [g.oracle for g in sc.agents], deferred=self.deferred, dt=sc.sim.dt,
        )
        self.sensing_rng = stream(sc.seed, STREAM_SENSING)
        self.ids = self.world.ids
        self.link = LinkModel(sc.comms.range, sc.comms.loss, sc.comms.latency)
        self.router = Router(self.ids, self.link, stream(sc.seed, STREAM_LINKS))
        self.outages = outage_masks(sc, self.ids)
        self.specs = self._specs()
        if isinstance(self.executor, RemoteExecutor):
            self.executor.planes = list(sc.world.planes)
        self.executor.start(self.specs, sc.seed)
        self.active = np.ones(len(self.ids), dtype=bool)
        self.behaviour_errors: dict[int, str] = {}
        self.actions = [a for g, u in zip(self.world.groups, self.world.last_actions) for a in u]
        self.scratch: dict[str, Any] = {}
        self.k = 0
        self.started = True
        for o in self.observers:
            o.start(self)
        return self.specs

    def goal_world(self) -> World:
        """The world as the goal images see it: every group with per-agent ``goal.poses`` stands
        at them (a formation's desired image shows the robots in formation); others as at start."""
        states = []
        for g, grp, x in zip(self.scenario.agents, self.world.groups, self.world.states):
            if g.goal is not None and g.goal.poses:
                x = grp.body.initial_state(np.asarray(g.goal.poses, dtype=float))
            states.append(x)
        return replace(self.world, states=tuple(states))

    def _specs(self) -> list[AgentSpec]:
        sc = self.scenario
        goal_rng = stream(sc.seed, STREAM_GOALS)
        goal_world = self.goal_world()
        specs = []
        for gi, (g, grp) in enumerate(zip(sc.agents, self.world.groups)):
            body = grp.body.record()
            sensors = {name: sensor.record() for name, sensor in self.sensing.sensors[gi].items()}
            stacked = isinstance(g.behaviour, list)
            layers = layer_refs(g.behaviour) if stacked else []
            name = "+".join(g.behaviour) if stacked else g.behaviour
            for j in range(g.count):
                views: list[dict[str, Any]] = []
                reference = None
                if g.goal is not None:
                    poses = g.goal.view_poses(j)
                    ref = [g.goal.reference] if g.goal.reference is not None else []
                    if poses or ref:  # one batch, the reference first: one order of the noise draws
                        T = np.stack([goal_matrix(grp.body, p) for p in ref + poses])
                        views = self.sensing.views_at(goal_world, gi, T, goal_rng)
                        if ref:
                            reference, views = views[0], views[1:]
                specs.append(AgentSpec(
                    id=f"{g.group}_{j}", index=grp.offset + j, group=g.group, behaviour=name, dt=sc.sim.dt,
                    body=body, sensors=sensors, params=dict(g.params), goal_views=views, reference_view=reference,
                    oracle=g.oracle, layers=layers,
                ))
        return specs

    # -- the tick --------------------------------------------------------------------------
    def graph(self) -> CommGraph:
        g = CommGraph.from_positions(self.world.positions(), self.link.range, self.active)
        cut = [mask for start, end, mask in self.outages if start <= self.world.t < end]
        if cut and len(g.edges):
            down = np.logical_or.reduce(cut)
            g = CommGraph.from_edges(g.n, g.edges[~(down[g.edges[:, 0]] | down[g.edges[:, 1]])], g.range)
        return g

    def step(self) -> StepResult:
        """One tick (see the module docstring)."""
        return self.finish(self.decide())

    def decide(self) -> "Pending":
        """First half of a tick: graph, observations, inboxes and every agent's decision.

        The graph of step k depends on world_k alone and no agent reads it, so it is built while
        the agents think (between ``submit`` and ``collect``): the same values as building it
        first, with the coordinator's work overlapped with the agents' on the parallel executors.
        """
        obs, truths = self.sensing.observe(self.world, self.sensing_rng)
        inbox = self.router.deliver(self.k)
        if self.deferred:
            self.executor.submit(obs, inbox, self.sensing.jobs(len(obs)))
        else:
            self.executor.submit(obs, inbox)
        graph = self.graph()
        decisions = self.executor.collect()
        self._reject_invalid_actions(decisions)
        events = self._handle_failures()
        return Pending(self.k, graph, obs, inbox, truths, decisions, events)

    def finish(self, p: "Pending", actions: dict[int, np.ndarray] | None = None) -> StepResult:
        """Second half: send the outboxes, move the world (``actions`` replace the decisions'
        actions of the agents they name: the PettingZoo env's learners), metrics, observers.
        A body the world halts (it left its valid region, World.faults) stops its agent: an event,
        and the run stops after recording it under ``on_agent_failure: stop`` (learners excepted)."""
        sc, k = self.scenario, p.k
        decisions = p.decisions
        links = self.router.send(k, p.graph, *outboxes_of(decisions))
        self.actions, stacked = self._actions(decisions, actions or {})
        before = self.world.faults
        self.world = self.world.step(self.actions, sc.sim.dt, sc.sim.substeps, stacked)
        halted = [i for i in self.world.faults if i not in before]
        for i in halted:  # the body left its valid region: the agent stops with it
            self.active[i] = False
            self.executor.active[i] = False
        events = list(p.events) + [(self.ids[i], BODY_HALTED.text(reason=self.world.faults[i])) for i in halted]
        events += [(self.ids[i], e) for i, e in events_of(decisions)]
        result = StepResult(k, self.world, p.graph, decisions, self.actions, links, p.truths, events, observations=p.obs)
        result.metrics = self.metrics(result)
        self.k += 1
        for o in self.observers:
            o.record(result)
        stops = [i for i in halted if i not in self.learners]
        if stops and sc.sim.on_agent_failure == "stop":
            raise AgentFailed(f"agent {', '.join(self.ids[i] for i in stops)} halted at step {k}: {self.world.faults[stops[0]]}")
        return result

    def metrics(self, r: StepResult) -> dict[str, float]:
        """The scenario's metrics after this tick (computed from ground truth)."""
        ctx = MetricContext(r.k, r.world, r.graph, r.decisions, r.truths, self.scenario, r.links, self.scratch, self.active)
        return {name: float(METRICS[name].fn(ctx)) for name in self.scenario.metrics}

    def _actions(self, decisions: list[Decision | None], given: dict[int, np.ndarray]
                 ) -> tuple[list[np.ndarray], tuple[np.ndarray | None, ...]]:
        """Every agent's action (a stop for an agent without a decision; ``given`` first), and
        per group the same rows as one array where a batched group gave them so (else None)."""
        out: list[np.ndarray] = []
        stacked: list[np.ndarray | None] = []
        batches = {b.lo: b for b in decisions.batches} if isinstance(decisions, Decisions) else {}
        for g in self.world.groups:
            stop = g.body.stop_action(1)[0]
            b = batches.get(g.offset)
            if b is not None and b.hi == g.offset + g.count:  # a batched group: its rows as they are
                try:
                    u = np.asarray(b.decision.action, dtype=float)
                except (TypeError, ValueError):
                    u = None
                if u is None or u.shape != (g.count, g.body.action_dim):  # rejected: every row stops
                    u = np.repeat(stop[None], g.count, axis=0)
                mine = [i for i in given if g.offset <= i < b.hi and self.active[i]]
                if mine or not b.live.all():
                    u = u.copy()
                    u[~b.live] = stop
                    for i in mine:
                        u[i - g.offset] = self._given_action(i, given[i], g.body)
                out.extend(u)
                stacked.append(u)
                continue
            stacked.append(None)
            for i in range(g.offset, g.offset + g.count):
                d = decisions[i]
                if i in given and self.active[i]:
                    a = np.asarray(given[i], dtype=float).reshape(-1)
                elif d is None:
                    out.append(stop)
                    continue
                else:
                    a = np.asarray(d.action, dtype=float).reshape(-1)
                if a.shape != (g.body.action_dim,):
                    raise ValueError(f"agent {self.ids[i]} returned an action of shape {a.shape}; "
                                     f"a {g.body.kind} takes {g.body.action_dim} numbers {g.body.action_names}")
                out.append(a)
        return out, tuple(stacked)

    def _given_action(self, i: int, action: Any, body) -> np.ndarray:
        a = np.asarray(action, dtype=float).reshape(-1)
        if a.shape != (body.action_dim,):
            raise ValueError(f"agent {self.ids[i]} returned an action of shape {a.shape}; "
                             f"a {body.kind} takes {body.action_dim} numbers {body.action_names}")
        return a

    def _reject_invalid_actions(self, decisions: list[Decision | None]) -> None:
        """An action the agent's body cannot take (not numbers, the wrong shape, NaN or inf) is
        that agent's failure, like a raise in its step: the executor takes it out of the run and
        ``sim.on_agent_failure`` decides the rest (its decision, outbox included, is dropped).
        A batched group's actions are checked at once; only rows that are not finite (or a batch
        of the wrong shape) are looked at one by one."""
        batches = {b.lo: b for b in decisions.batches} if isinstance(decisions, Decisions) else {}
        for g in self.world.groups:
            b = batches.get(g.offset)
            if b is not None and b.hi == g.offset + g.count:
                try:
                    a = np.asarray(b.decision.action, dtype=float)
                    shaped = a.shape == (g.count, g.body.action_dim)
                    if shaped and np.isfinite(a).all():  # the usual case: nothing to look at
                        continue
                    ok = np.isfinite(a).all(axis=1) if shaped else np.zeros(g.count, bool)
                except (TypeError, ValueError):
                    ok = np.zeros(g.count, bool)
                suspects = np.flatnonzero(b.live & ~ok) + g.offset
            else:
                suspects = range(g.offset, g.offset + g.count)
            for i in suspects:
                i = int(i)
                d = decisions[i]
                if d is not None:
                    problem = action_problem(d.action, g.body)
                    if problem is not None:
                        self.executor.reject(i, problem)
                        decisions[i] = None

    def _handle_failures(self) -> list[tuple[str, str]]:
        events, stops = [], []
        for f in self.executor.failures:
            events.append((f.agent, AGENT_FAILED.text(error=f.error.strip())))
            if f.index in self.learners:  # the learner keeps its body: only its behaviour is out
                self.behaviour_errors[f.index] = f.error.strip().splitlines()[-1]
                continue
            self.active[f.index] = False
            stops.append(f)
        if stops and self.scenario.sim.on_agent_failure == "stop":
            for o in self.observers:
                rec = getattr(o, "event", None)
                if rec is not None:
                    for a, e in events:
                        rec(self.k, a, e)
            names = ", ".join(f.agent for f in stops)
            last = stops[0].error.strip().splitlines()[-1]
            raise AgentFailed(f"agent {names} failed at step {self.k}: {last}")
        return events

    def run(self, steps: int | None = None, progress: Callable[[int], None] | None = None) -> str:
        """Run to the end (or ``steps`` ticks); returns the final status for the observers."""
        if not self.started:
            self.reset()
        n = steps if steps is not None else self.scenario.sim.steps
        status = "interrupted"
        try:
            for _ in range(n):
                self.step()
                if progress is not None:
                    progress(self.k)
            status = "completed"
        except AgentFailed:
            status = "agent_failed"
            raise
        except KeyboardInterrupt:
            status = "interrupted"
            raise
        except Exception:
            status = "error"
            raise
        finally:
            self.close(status)
        return status

    def close(self, status: str = "closed") -> None:
        """Stop the agents, then close every observer (each one even if another raised; the
        first error is raised after: a run log that could not write its last chunk)."""
        if self.executor is not None:
            self.executor.close()
        observers, self.observers = self.observers, []
        error = None
        for o in observers:
            try:
                o.close(status)
            except Exception as e:  # noqa: BLE001 - raised below, after the others closed
                error = error or e
        if error is not None:
            raise error
