"""Strict scenario schema, loading, ``--set`` overrides and one-line error messages.

A scenario file (YAML, read with ``yaml.safe_load``; no code is ever evaluated)::

    name: heading_consensus          # equals the file name
    description: one line for `swarm list`
    source: 000_591438af36df7527.txt, "Multi robot control based on epipoles"   # what it reproduces
    runtime_s: 4                     # typical wall time on 2 cores, for `swarm list`
    seed: 0
    sim: {dt: 0.1, steps: 300, substeps: 1, executor: inprocess, on_agent_failure: stop}
    world: {landmarks: [{kind: box, count: 100}], descriptor_dim: 32, planes: [], bounds: [-5, 5, -5, 5]}
    comms: {range: 3.0, loss: 0.0, latency: 0}
    agents:                          # groups; agent ids are <group>_<index>
      - group: robot
        count: 8
        body: {kind: unicycle, v_max: 1.0}
        sensors: {compass: {noise: 0.0}}
        behaviour: heading_consensus
        params: {K: 0.5}
        init: {random: {low: [-3, -3, -3.14], high: [3, 3, 3.14]}}   # or poses: [[x, y, th], ...]
        goal: {pose: [0, 0, 0]}      # or poses: per agent, or path: [...] (goal images of each);
                                     # goal images show groups with `poses` at their goals;
                                     # reference: [...] adds one reference image apart from them
    metrics: [heading_spread, connectivity]
    goal: {heading_spread: "<= 1 deg"}   # success, as conditions on the metrics (swarm.verdict)
    record: {every: 1, flush_every: 50}
    view: {speed: 1, hide: [trails]}  # the live viewer's options (swarm/view_options.py)
    env: {reward: heading_spread, reward_scale: -1, max_neighbours: 8}   # PettingZoo (swarm.env)

Every block is validated: an unknown, missing or mistyped key is a :class:`ConfigError` whose
message names the path, e.g. ``agents[0].sensors.camera.fx: expected a number > 0, got 'abc'``.
The body, sensor and behaviour parameters are validated against the ``Params`` struct of their
own model, so each new model brings its own schema.
"""

from __future__ import annotations

import difflib
import math
import re
from pathlib import Path
from typing import Annotated, Any, Literal

import msgspec
import yaml

from agents.geometry import NonNeg, Pos, PosInt, Prob
from swarm.errors import ConfigError
from swarm.view_options import ViewOptions
from swarm.world.landmarks import LandmarkSet
from swarm.yaml_input import InputError, load_yaml_text, non_finite, read_yaml_file, short

NonNegInt = Annotated[int, msgspec.Meta(ge=0)]
Name = Annotated[str, msgspec.Meta(pattern=r"^[A-Za-z][A-Za-z0-9_]*$")]

# Limits on what one scenario may ask for (each named in its error message).
MAX_AGENTS = 100_000           # robots in all groups together
MAX_LANDMARK_FLOATS = 64_000_000  # landmarks x descriptor_dim (256 MB of float32 descriptors)


class Strict(msgspec.Struct, forbid_unknown_fields=True, omit_defaults=False):
    pass


class Sim(Strict):
    dt: Pos = 0.1
    steps: PosInt = 200
    substeps: PosInt = 1
    executor: Literal["inprocess", "processes", "ray"] = "inprocess"
    on_agent_failure: Literal["stop", "continue"] = "stop"
    agent_timeout: Pos = 120.0
    agents_per_actor: NonNegInt = 0
    render_in: Literal["agents", "coordinator"] = "agents"  # parallel executors: where images are rendered


class WorldCfg(Strict):
    landmarks: list[LandmarkSet] = []
    descriptor_dim: Annotated[int, msgspec.Meta(gt=0, le=1024)] = 32
    planes: list[dict[str, Any]] = []
    bounds: tuple[float, float, float, float] = (-5.0, 5.0, -5.0, 5.0)


class Outage(Strict):
    """Every link of ``agents`` (agent ids or group names) down from ``start`` to ``end`` (s,
    simulated time, start inclusive, end exclusive): a jammed radio, a robot behind a wall."""

    agents: list[str]
    start: NonNeg
    end: Pos

    def __post_init__(self) -> None:
        if self.end <= self.start:
            raise ValueError(f"end must exceed start, got start {self.start} and end {self.end}")
        if not self.agents:
            raise ValueError("agents: expected at least one agent id or group name")


class Comms(Strict):
    range: Pos = 1e9
    loss: Prob = 0.0
    latency: NonNegInt = 0
    outages: list[Outage] = []


class RandomInit(Strict):
    low: list[float]
    high: list[float]
    min_separation: NonNeg = 0.0

    def __post_init__(self) -> None:
        if any(lo > hi for lo, hi in zip(self.low, self.high)):
            raise ValueError(f"low must not exceed high, got low {self.low} and high {self.high}")


class Init(Strict):
    poses: list[list[float]] | None = None
    random: RandomInit | None = None


class Goal(Strict):
    """Where a group's goal images are taken: one of ``pose`` (every agent's), ``poses`` (one per
    agent) or ``path`` (a sequence of views, every agent's), and optionally ``reference`` (one
    view apart from them: AgentSpec.reference_view). The one resolution of these fields is
    :meth:`view_poses`."""

    pose: list[float] | None = None
    poses: list[list[float]] | None = None
    path: list[list[float]] | None = None
    reference: list[float] | None = None

    def __post_init__(self) -> None:
        given = [k for k in ("pose", "poses", "path") if getattr(self, k) is not None]
        if len(given) > 1:
            raise ValueError(f"{' and '.join(given)} exclude each other: give one of them")
        if self.path is not None and not self.path:
            raise ValueError("path: expected at least one pose")

    @property
    def kind(self) -> str | None:
        """Which field gives the goal views: "pose", "poses", "path" or None."""
        return next((k for k in ("pose", "poses", "path") if getattr(self, k) is not None), None)

    def view_poses(self, j: int) -> list[list[float]]:
        """The poses of agent j's goal views, in order (empty without a goal view)."""
        if self.path is not None:
            return self.path
        if self.poses is not None:
            return [self.poses[j]]
        return [self.pose] if self.pose is not None else []

    def group_poses(self) -> list[list[float]]:
        """Every goal pose of the group, each once (the path, the agents' poses, or the pose)."""
        return self.path or self.poses or ([self.pose] if self.pose is not None else [])

    def final_pose(self, j: int) -> list[float] | None:
        """Agent j's goal: the pose of its last goal view (the end of a path)."""
        views = self.view_poses(j)
        return views[-1] if views else None


class AgentGroup(Strict):
    group: Name
    behaviour: str | list[str]   # a list composes layers on each robot (agents.compose)
    count: Annotated[int, msgspec.Meta(gt=0, le=MAX_AGENTS)] = 1
    body: dict[str, Any] = msgspec.field(default_factory=lambda: {"kind": "unicycle"})
    sensors: dict[str, dict[str, Any]] = {}
    params: dict[str, Any] = {}
    init: Init = msgspec.field(default_factory=Init)
    goal: Goal | None = None
    oracle: bool = False

    def layers(self) -> list[str]:
        """Names of the behaviours the group runs: its layers, or its one behaviour."""
        from swarm.registry import layer_names

        return layer_names(self.behaviour)

    def runs(self, name: str) -> bool:
        """Whether the group runs behaviour ``name``, alone or as a layer of a composition."""
        return name in self.layers()

    def params_of(self, name: str) -> dict[str, Any]:
        """The (validated) params of the behaviour ``name`` the group runs, alone or as a layer."""
        return self.params if self.behaviour == name else self.params.get(name, {})


class RecordOptions(Strict):
    every: PosInt = 1
    flush_every: PosInt = 50
    info: bool = True


class EnvOptions(Strict):
    """How the scenario looks as a PettingZoo environment (swarm.env)."""

    reward: str | None = None
    reward_scale: float = -1.0
    terminate_below: float | None = None
    max_features: PosInt = 32
    max_neighbours: PosInt = 8
    learners: list[str] | None = None
    unavailable: str | None = None


class Scenario(Strict):
    name: Name
    agents: list[AgentGroup]
    description: str = ""          # one line for `swarm list`, for a newcomer
    source: str = ""               # the source document and section the scenario reproduces
    runtime_s: Pos | None = None  # typical wall time of `swarm run NAME` on 2 cores (s), for `swarm list`
    seed: NonNegInt = 0
    sim: Sim = msgspec.field(default_factory=Sim)
    world: WorldCfg = msgspec.field(default_factory=WorldCfg)
    comms: Comms = msgspec.field(default_factory=Comms)
    metrics: list[str] = []
    goal: dict[str, str | float | list[str | float]] = {}
    record: RecordOptions = msgspec.field(default_factory=RecordOptions)
    view: ViewOptions = msgspec.field(default_factory=ViewOptions)
    env: EnvOptions = msgspec.field(default_factory=EnvOptions)


# ----------------------------------------------------------------------------------------------
# error messages

_TYPE_WORDS = {
    "`float`": "a number", "`int`": "an integer", "`str`": "a string", "`bool`": "true or false",
    "`array`": "a list", "`object`": "a mapping", "`null`": "null",
}


def _lookup(raw: Any, path: list[str | int]) -> Any:
    cur = raw
    for p in path:
        try:
            cur = cur[p]
        except (KeyError, IndexError, TypeError):
            return None
    return cur


def _fmt_path(parts: list[str | int]) -> str:
    out = ""
    for p in parts:
        if isinstance(p, str) and len(p) > 40:
            p = p[:37] + "..."  # a user's 100 kB key is not echoed whole
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


def _parse_path(s: str) -> list[str | int]:
    parts: list[str | int] = []
    for name, idx in re.findall(r"\.?([^.\[\]]+)|\[(\d+)\]", s.lstrip("$")):
        parts.append(int(idx) if idx else name)
    return parts


def did_you_mean(word: str, known: Any) -> str:
    """ "; did you mean 'x'?" for the closest of ``known``, or "" when none is close."""
    close = difflib.get_close_matches(str(word), [str(k) for k in known], n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


def _fields_at(typ: Any, parts: list[str | int]) -> list[str]:
    """The field names of the struct found at ``parts`` below ``typ`` (for "did you mean")."""
    info = msgspec.inspect.type_info(typ)

    def struct_in(t: Any) -> Any:
        if isinstance(t, msgspec.inspect.UnionType):
            return next((s for s in map(struct_in, t.types) if s is not None), None)
        return t if isinstance(t, msgspec.inspect.StructType) else None

    for p in parts:
        if isinstance(info, msgspec.inspect.UnionType):
            info = struct_in(info) or info
        if isinstance(info, msgspec.inspect.StructType) and isinstance(p, str):
            info = next((f.type for f in info.fields if f.encode_name == p), None)
        elif isinstance(info, (msgspec.inspect.ListType, msgspec.inspect.TupleType)) and isinstance(p, int):
            info = getattr(info, "item_type", None)
        elif isinstance(info, msgspec.inspect.DictType):
            info = info.value_type
        else:
            return []
    info = struct_in(info)
    return [f.encode_name for f in info.fields] if info is not None else []


def _explain(err: msgspec.ValidationError, raw: Any, prefix: list[str | int], typ: Any = None) -> ConfigError:
    text = str(err)
    m = re.match(r"^(.*?)(?: - at `(\$[^`]*)`)?$", text, re.S)
    msg, at = (m.group(1), m.group(2)) if m else (text, None)
    parts = _parse_path(at) if at else []
    m2 = re.match(r"Object contains unknown field `([^`]+)`", msg)
    if m2:
        hint = did_you_mean(m2.group(1), _fields_at(typ, parts)) if typ is not None else ""
        return ConfigError(f"{_fmt_path(prefix + parts + [m2.group(1)])}: unknown key (check the spelling){hint}")
    m3 = re.match(r"Object missing required field `([^`]+)`", msg)
    if m3:
        return ConfigError(f"{_fmt_path(prefix + parts + [m3.group(1)])}: missing required key")
    value = _lookup(raw, parts)
    if not msg.startswith(("Expected", "Invalid")):  # a model's own check (__post_init__): its words
        return ConfigError(f"{_fmt_path(prefix + parts) or 'scenario'}: {msg}")
    if msg.lower().startswith("invalid"):
        return ConfigError(f"{_fmt_path(prefix + parts) or 'scenario'}: {msg[0].lower() + msg[1:]}")
    msg = re.sub(r", got `[^`]*`$", "", msg)
    for k, v in _TYPE_WORDS.items():
        msg = msg.replace(k, v)
    msg = msg[0].lower() + msg[1:] if msg else msg
    where = _fmt_path(prefix + parts) or "scenario"
    return ConfigError(f"{where}: {msg}, got {short(value)}")


def convert(raw: Any, typ: type, prefix: list[str | int] | None = None) -> Any:
    """msgspec.convert with errors rewritten as one-line ConfigErrors naming the path."""
    try:
        return msgspec.convert(raw, typ)
    except msgspec.ValidationError as e:
        raise _explain(e, raw, prefix or [], typ) from None
    except (ValueError, TypeError) as e:  # raised by a struct's __post_init__
        raise ConfigError(f"{_fmt_path(prefix or []) or 'scenario'}: {e}") from None


# ----------------------------------------------------------------------------------------------
# loading


def read_yaml(path: Path) -> Any:
    """Read a scenario file safely (swarm.yaml_input: a regular UTF-8 file within the size,
    nesting and alias limits, safe YAML without duplicate keys); errors name the file, line and
    column."""
    try:
        return read_yaml_file(path)
    except InputError as e:
        raise ConfigError(str(e)) from None


def resolve_path(name_or_path: str) -> Path:
    """A scenario name (from the scenarios folder) or a path to a YAML file."""
    from swarm.registry import scenario_files

    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        if not p.exists():
            raise ConfigError(f"{p}: no such scenario file")
        return p
    files = scenario_files()
    if name_or_path not in files:
        raise ConfigError(f"unknown scenario {short(name_or_path)}{did_you_mean(name_or_path, files)} "
                          f"(`swarm list` shows the {len(files)} known ones)")
    return files[name_or_path]


def parse_override(text: str) -> tuple[list[str | int], Any]:
    """``key.sub[0].x=value`` -> (path, value); the value is read as YAML (numbers, lists, ...)."""
    if "=" not in text:
        raise ConfigError(f"--set {short(text)}: expected key=value")
    key, value = text.split("=", 1)
    path = _parse_path(key.strip())
    if not path:
        raise ConfigError(f"--set {short(text)}: empty key")
    if not value.strip():
        return path, ""
    try:
        val = load_yaml_text(value, f"--set {key.strip()}")
    except InputError as e:
        if "invalid YAML" not in str(e):
            raise ConfigError(str(e)) from None
        val = value  # not YAML: the text itself
    if isinstance(val, str) and _YAML11_FLOAT.match(value.strip()):
        val = float(val)  # YAML 1.1 reads 1e-9 (no dot) as a string; a quoted "1e-9" stays a string
    return path, val


_YAML11_FLOAT = re.compile(r"^[-+]?(?:\d+\.?\d*|\.\d+)[eE][-+]?\d+$")


def apply_override(raw: dict, path: list[str | int], value: Any) -> None:
    cur: Any = raw
    for i, p in enumerate(path[:-1]):
        nxt = path[i + 1]
        if isinstance(p, int):
            if not isinstance(cur, list) or p >= len(cur):
                raise ConfigError(f"--set {_fmt_path(path)}: {_fmt_path(path[:i])} has no item [{p}]")
            cur = cur[p]
        else:
            if not isinstance(cur, dict):
                raise ConfigError(f"--set {_fmt_path(path)}: {_fmt_path(path[:i]) or 'scenario'} is not a mapping")
            if cur.get(p) is None:
                cur[p] = [] if isinstance(nxt, int) else {}
            cur = cur[p]
    last = path[-1]
    if isinstance(last, int):
        if not isinstance(cur, list) or last >= len(cur):
            raise ConfigError(f"--set {_fmt_path(path)}: no item [{last}]")
    elif not isinstance(cur, dict):
        raise ConfigError(f"--set {_fmt_path(path)}: {_fmt_path(path[:-1])} is not a mapping")
    cur[last] = value


def load_raw(name_or_path: str, overrides: list[str] | tuple[str, ...] = ()) -> tuple[dict, Path]:
    path = resolve_path(name_or_path)
    raw = read_yaml(path)
    if not isinstance(raw, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level, got {type(raw).__name__}")
    for o in overrides:
        p, v = parse_override(o)
        apply_override(raw, p, v)
    return raw, path


def validate(raw: dict) -> Scenario:
    """Validate the whole scenario, including each body's, sensor's and behaviour's parameters."""
    from swarm.registry import behaviours, plugin_modules
    from swarm.requirements import check_group
    from swarm.sensing.scene import PlaneSpec
    from swarm.sensing.sensors import SENSORS
    from swarm.world.bodies import BODIES

    plugin_modules()
    bad = non_finite(raw)
    if bad is not None:
        raise ConfigError(f"{_fmt_path(_parse_path(bad[0])) or 'scenario'}: expected a finite number, got {bad[1]}")
    sc: Scenario = convert(raw, Scenario)
    total = sum(g.count for g in sc.agents)
    if total > MAX_AGENTS:
        raise ConfigError(f"agents: {total:,} robots in all; at most {MAX_AGENTS:,}")
    floats = sum(b.count if b.kind != "points" else len(b.points) for b in sc.world.landmarks) * sc.world.descriptor_dim
    if floats > MAX_LANDMARK_FLOATS:
        raise ConfigError(f"world.landmarks: {floats:,} descriptor values (landmarks x descriptor_dim); "
                          f"at most {MAX_LANDMARK_FLOATS:,}")
    for pi, plane in enumerate(sc.world.planes):
        sc.world.planes[pi] = msgspec.to_builtins(convert(plane, PlaneSpec, ["world", "planes", pi]))
    if not sc.agents:
        raise ConfigError("agents: expected at least one agent group")
    known = behaviours()
    seen: set[str] = set()
    for gi, g in enumerate(sc.agents):
        at: list[str | int] = ["agents", gi]
        if g.group in seen:
            raise ConfigError(f"{_fmt_path(at + ['group'])}: group name {short(g.group)} is used twice")
        seen.add(g.group)
        kind = g.body.get("kind")
        if kind not in BODIES:
            raise ConfigError(f"{_fmt_path(at + ['body', 'kind'])}: expected one of {sorted(BODIES)}, got {short(kind)}")
        body_params = {k: v for k, v in g.body.items() if k != "kind"}
        g.body = {"kind": kind, **msgspec.to_builtins(convert(body_params, BODIES[kind].Params, at + ["body"]))}
        for sname, sraw in g.sensors.items():
            if not isinstance(sraw, dict):
                raise ConfigError(f"{_fmt_path(at + ['sensors', sname])}: expected a mapping, got {short(sraw)}")
            skind = sraw.get("kind", sname)
            if skind not in SENSORS:
                raise ConfigError(f"{_fmt_path(at + ['sensors', sname, 'kind'])}: expected one of {sorted(SENSORS)}, got {short(skind)}")
            g.sensors[sname] = msgspec.to_builtins(convert({**sraw, "kind": skind}, SENSORS[skind].Params, at + ["sensors", sname]))
            missing = SENSORS[skind].scenario_error(g.sensors[sname], sc.world)
            if missing is not None:
                raise ConfigError(f"{_fmt_path(at + ['sensors', sname, missing[0]])}: {missing[1]}")
        g.params = _behaviour_params(g, known, at)
        pd = BODIES[kind].pose_dim
        if g.init.poses is not None:
            if len(g.init.poses) != g.count:
                raise ConfigError(f"{_fmt_path(at + ['init', 'poses'])}: expected {g.count} poses (count), got {len(g.init.poses)}")
            for j, p in enumerate(g.init.poses):
                if len(p) != pd:
                    raise ConfigError(f"{_fmt_path(at + ['init', 'poses', j])}: expected {pd} numbers for a {kind} pose, got {len(p)}")
        elif g.init.random is not None:
            for key in ("low", "high"):
                if len(getattr(g.init.random, key)) != pd:
                    raise ConfigError(f"{_fmt_path(at + ['init', 'random', key])}: expected {pd} numbers for a {kind} pose")
        else:
            raise ConfigError(f"{_fmt_path(at + ['init'])}: expected `poses` or `random`")
        if g.goal is not None:
            for key in ("pose", "poses", "path", "reference"):
                val = getattr(g.goal, key)
                if val is None:
                    continue
                rows = [val] if key in ("pose", "reference") else val
                if key == "poses" and len(rows) != g.count:
                    raise ConfigError(f"{_fmt_path(at + ['goal', 'poses'])}: expected {g.count} poses (count), got {len(rows)}")
                for j, p in enumerate(rows):
                    if len(p) != pd:
                        raise ConfigError(f"{_fmt_path(at + ['goal', key])}: expected {pd} numbers per {kind} pose, got {len(p)}")
        check_group(gi, g)
    from swarm.metrics import METRICS

    for mi, m in enumerate(sc.metrics):
        if m not in METRICS:
            raise ConfigError(f"metrics[{mi}]: expected one of {sorted(METRICS)}, got {short(m)}")
    goal_conditions(sc)
    if sc.view.select is not None:  # agent ids are <group>_<index>
        group, _, j = sc.view.select.rpartition("_")
        counts = {g.group: g.count for g in sc.agents}
        if not (j.isdigit() and str(int(j)) == j and int(j) < counts.get(group, 0)):
            first, last = sc.agents[0], sc.agents[-1]
            raise ConfigError(f"view.select: no agent {sc.view.select!r}; agents are {first.group}_0 .. {last.group}_{last.count - 1}")
    if sc.env.reward is not None and sc.env.reward not in METRICS:
        raise ConfigError(f"env.reward: expected a metric name, one of {sorted(METRICS)}, got {short(sc.env.reward)}")
    if not math.isfinite(sc.sim.dt * sc.sim.steps):
        raise ConfigError("sim: dt * steps must be finite")
    return sc


def goal_conditions(sc: Scenario) -> list:
    """The scenario's goal as conditions on its metrics (swarm.verdict); ConfigError naming the key."""
    from swarm.metrics import METRICS
    from swarm.verdict import conditions

    try:
        return conditions(sc.goal, sc.metrics, {k: m.unit for k, m in METRICS.items()})
    except ValueError as e:
        raise ConfigError(f"goal.{e}") from None


def _behaviour_params(g: AgentGroup, known: dict[str, Any], at: list[str | int]) -> dict[str, Any]:
    """The group's validated params: the behaviour's, or for a list of layers {layer: params}."""
    names = g.behaviour if isinstance(g.behaviour, list) else [g.behaviour]
    if not names:
        raise ConfigError(f"{_fmt_path(at + ['behaviour'])}: expected a behaviour name or a non-empty list of them")
    for li, n in enumerate(names):
        if n not in known:
            where = at + ["behaviour"] + ([li] if isinstance(g.behaviour, list) else [])
            hint = did_you_mean(n, known) or f" (known: {', '.join(sorted(known))})"
            raise ConfigError(f"{_fmt_path(where)}: expected a behaviour name, got {short(n)}{hint}")
    if not isinstance(g.behaviour, list):
        return msgspec.to_builtins(convert(g.params, known[g.behaviour].Params, at + ["params"]))
    if len(set(names)) != len(names):
        raise ConfigError(f"{_fmt_path(at + ['behaviour'])}: a layer may appear once, got {names}")
    for key in g.params:
        if key not in names:
            raise ConfigError(f"{_fmt_path(at + ['params', key])}: not a layer of this group (its layers: {', '.join(names)})")
    out = {}
    for n in names:
        raw = g.params.get(n, {})
        if not isinstance(raw, dict):
            raise ConfigError(f"{_fmt_path(at + ['params', n])}: expected a mapping of {n}'s params, got {short(raw)}")
        out[n] = msgspec.to_builtins(convert(raw, known[n].Params, at + ["params", n]))
    return out


def load(name_or_path: str, overrides: list[str] | tuple[str, ...] = ()) -> Scenario:
    """Read, override and validate a scenario by name or path."""
    raw, _ = load_raw(name_or_path, overrides)
    return validate(raw)


def to_builtins(sc: Scenario) -> dict:
    return msgspec.to_builtins(sc)


def dump_yaml(sc: Scenario) -> str:
    """The resolved config as YAML, which validates again unchanged."""
    return yaml.safe_dump(to_builtins(sc), sort_keys=False, default_flow_style=None, width=110)
