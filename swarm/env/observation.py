"""Flat float32 observations for the PettingZoo env, built only from an agent's own sensors and inbox.

The layout follows the agent's sensors (in scenario order) and the messages its behaviour's
module defines, so it is the same information the behaviour gets (descriptor vectors and images
are left out: too large for a flat vector). Variable-length parts are padded, with a mask entry
of 1 for a present row and 0 for padding:

=============  ========================================================  ============
block          rows x columns                                            units
=============  ========================================================  ============
compass        heading                                                   rad
odometry       v, w                                                      m/s, rad/s
imu            R (9, row-major), omega (3), V (3)                        -, rad/s, m/s
pinhole        max_features x (mask, u, v)                               px
stereo         left and right, each max_features x (mask, u, v)          px
bearing        max_features x (mask, bearing)                            rad
goal_<sensor>  the same block for the goal image (goal_image)            px / rad
perception     what the behaviour perceives in its images, if it says    as named
inbox_<Msg>    max_neighbours x (mask, numeric scalar fields of Msg)     as the Msg
=============  ========================================================  ============

Quantities with no natural bound are clipped to +-1e6, so every Box is finite.
``ObservationLayout.table()`` prints the exact index ranges for a scenario's agent;
``python -m swarm.env.observation NAME`` prints it for a shipped scenario.
"""

from __future__ import annotations

import inspect
import sys
from dataclasses import dataclass

import msgspec
import numpy as np

from typing import Any

from agents.observations import BearingReading, CameraReading, CompassReading, ImuReading, Observation, OdometryReading, StereoReading
from comms.messages import Message


BIG = 1e6  # bound of quantities with no natural limit (the observation is clipped to it)


@dataclass(frozen=True)
class Block:
    name: str
    start: int
    stop: int
    meaning: str
    units: str
    low: float
    high: float


def message_types(behaviour_cls: type) -> list[type[Message]]:
    """The Message classes defined in the behaviour's own module, in definition order."""
    mod = sys.modules[behaviour_cls.__module__]
    found = [c for _, c in inspect.getmembers(mod, inspect.isclass)
             if issubclass(c, Message) and c is not Message and c.__module__ == mod.__name__]
    return sorted(found, key=lambda c: inspect.getsourcelines(c)[1])


def scalar_fields(msg_type: type[Message]) -> list[str]:
    """Numeric scalar fields of a message type (float, int, bool), except the router's stamps."""
    out = []
    for f in msgspec.structs.fields(msg_type):
        if f.name in ("to", "sender", "seq"):
            continue
        if f.type in (float, int, bool):
            out.append(f.name)
    return out


class ObservationLayout:
    """Where each reading goes in the flat observation vector of one agent group.

    Built from a sample observation of the group (its readings' types and shapes): known readings
    get the blocks of the module docstring; a reading type of another sensor kind gets its numeric
    scalar fields, then each array field padded to ``max_features`` rows with a mask column.
    """

    def __init__(self, sample: dict[str, Any], goal_view: dict[str, Any] | None, behaviour_cls: type,
                 max_features: int, max_neighbours: int, sizes: dict[str, float] | None = None,
                 params: Any = None) -> None:
        self.F = max_features
        self.M = max_neighbours
        self.blocks: list[Block] = []
        self._encoders: list = []
        sizes = sizes or {}
        for name, reading in sample.items():
            self._add_reading(name, name, reading, False, sizes.get(name, BIG))
        if goal_view:
            for name, reading in goal_view.items():
                if isinstance(reading, (CameraReading, StereoReading, BearingReading)):
                    self._add_reading(f"goal_{name}", name, reading, True, sizes.get(name, BIG))
        if behaviour_cls.perception_names:
            names = behaviour_cls.perception_names
            self._add("perception", len(names), ", ".join(names) + f" (what {behaviour_cls.name} perceives in its images)",
                      "as the behaviour", -BIG, BIG, lambda o, i, g: behaviour_cls.perceive(params, o))
        for mt in message_types(behaviour_cls):
            fields = scalar_fields(mt)
            self._add(f"inbox_{mt.__name__}", self.M * (1 + len(fields)),
                      f"{self.M} x (mask, {', '.join(fields) or 'no numeric fields'})", "as the message", -BIG, BIG,
                      self._inbox_encoder(mt, fields))
        self.size = self.blocks[-1].stop if self.blocks else 0
        self.low = np.concatenate([np.full(b.stop - b.start, b.low) for b in self.blocks]).astype(np.float32) if self.blocks else np.zeros(0, np.float32)
        self.high = np.concatenate([np.full(b.stop - b.start, b.high) for b in self.blocks]).astype(np.float32) if self.blocks else np.zeros(0, np.float32)

    def _add(self, name, width, meaning, units, low, high, enc) -> None:
        start = self.blocks[-1].stop if self.blocks else 0
        self.blocks.append(Block(name, start, start + width, meaning, units, low, high))
        self._encoders.append(enc)

    def _add_reading(self, label: str, name: str, reading: Any, goal: bool, size: float) -> None:
        if goal:
            def get(obs, inbox, goal_view, n=name):
                return goal_view.get(n) if goal_view else None
        else:
            def get(obs, inbox, goal_view, n=name):
                return obs.readings.get(n)
        F = self.F
        if isinstance(reading, CompassReading):
            self._add(label, 1, "heading", "rad", -np.pi, np.pi, lambda o, i, g: [get(o, i, g).heading])
        elif isinstance(reading, OdometryReading):
            self._add(label, 2, "v, w", "m/s, rad/s", -BIG, BIG, lambda o, i, g: [get(o, i, g).v, get(o, i, g).w])
        elif isinstance(reading, ImuReading):
            self._add(label, 15, "R (9, row-major), omega (3), V (3)", "-, rad/s, m/s", -BIG, BIG,
                      lambda o, i, g: np.concatenate([get(o, i, g).R.ravel(), get(o, i, g).omega, get(o, i, g).velocity]))
        elif isinstance(reading, CameraReading):
            self._add(label, 3 * F, f"{F} x (mask, u, v)", "px", -size, 2 * size, lambda o, i, g: _points(get(o, i, g), F))
        elif isinstance(reading, StereoReading):
            self._add(label, 6 * F, f"left {F} x (mask, u, v), right {F} x (mask, u, v)", "px", -size, 2 * size,
                      lambda o, i, g: np.concatenate([_points(get(o, i, g).left, F), _points(get(o, i, g).right, F)]))
        elif isinstance(reading, BearingReading):
            self._add(label, 2 * F, f"{F} x (mask, bearing)", "rad", -np.pi, np.pi, lambda o, i, g: _bearings(get(o, i, g), F))
        else:
            self._add_generic(label, reading, get)

    def _add_generic(self, label: str, reading: Any, get) -> None:
        F = self.F
        for f in msgspec.structs.fields(type(reading)):
            value = getattr(reading, f.name)
            if isinstance(value, (bool, int, float)) and not isinstance(value, str):
                self._add(f"{label}.{f.name}", 1, f.name, "", -BIG, BIG, lambda o, i, g, n=f.name: [float(getattr(get(o, i, g), n))])
            elif isinstance(value, np.ndarray) and value.dtype.kind in "biuf" and value.ndim >= 1:
                cols = int(np.prod(value.shape[1:])) if value.ndim > 1 else 1

                def enc(o, i, g, n=f.name, cols=cols):
                    a = np.asarray(getattr(get(o, i, g), n), dtype=float).reshape(-1, cols)[:F]
                    out = np.zeros((F, 1 + cols))
                    out[: len(a), 0] = 1.0
                    out[: len(a), 1:] = a
                    return out.ravel()

                self._add(f"{label}.{f.name}", F * (1 + cols), f"{F} x (mask, {f.name} ({cols}))", "", -BIG, BIG, enc)

    def _inbox_encoder(self, mt: type[Message], fields: list[str]):
        M = self.M

        def enc(obs, inbox, goal_view):
            out = np.zeros((M, 1 + len(fields)))
            msgs = [m for m in inbox if type(m) is mt][:M]
            for r, m in enumerate(msgs):
                out[r, 0] = 1.0
                out[r, 1:] = [float(getattr(m, f)) for f in fields]
            return out.ravel()

        return enc

    def encode(self, obs: Observation, inbox: list[Message], goal_view: dict | None) -> np.ndarray:
        out = np.zeros(self.size)
        for b, enc in zip(self.blocks, self._encoders):
            out[b.start:b.stop] = enc(obs, inbox, goal_view)
        return np.clip(out, self.low, self.high).astype(np.float32)  # clipped before the cast: no overflow

    def table(self) -> str:
        rows = [f"| {b.start}-{b.stop - 1} | {b.name} | {b.meaning} | {b.units} |" for b in self.blocks]
        return "\n".join(["| index | block | meaning | units |", "|---|---|---|---|", *rows])


def _points(reading, F: int) -> np.ndarray:
    out = np.zeros((F, 3))
    if reading is not None and len(reading.uv):
        uv = np.asarray(reading.uv)[:F]
        out[: len(uv), 0] = 1.0
        out[: len(uv), 1:] = uv
    return out.ravel()


def _bearings(reading, F: int) -> np.ndarray:
    out = np.zeros((F, 2))
    if reading is not None and len(reading.bearings):
        b = np.asarray(reading.bearings)[:F]
        out[: len(b), 0] = 1.0
        out[: len(b), 1] = b
    return out.ravel()


def goal_image(spec: Any) -> dict[str, Any] | None:
    """The view an agent's observation shows as its goal image: the reference view when the
    scenario gives one (``goal.reference``: the UAV's F*), else the first goal view."""
    if spec.reference_view is not None:
        return spec.reference_view
    return spec.goal_views[0] if spec.goal_views else None


def layouts_for(sc) -> dict[str, "ObservationLayout"]:
    """One layout per agent group of a validated scenario, from a probe of its first tick."""
    from swarm.registry import behaviour
    from swarm.runtime.executors import InProcess
    from swarm.runtime.tick import Simulation

    sim = Simulation(sc, executor=InProcess())
    sim.reset()
    try:
        obs, _ = sim.sensing.observe(sim.world, sim.sensing_rng)
    finally:
        sim.close()
    out = {}
    for g, grp in zip(sc.agents, sim.world.groups):
        i = grp.offset
        sizes = {n: float(max(c.get("width", 0), c.get("height", 0)) or BIG) for n, c in g.sensors.items()}
        cls = behaviour(g.behaviour)
        out[g.group] = ObservationLayout(obs[i].readings, goal_image(sim.specs[i]), cls,
                                         sc.env.max_features, sc.env.max_neighbours, sizes, msgspec.convert(g.params, cls.Params))
    return out


def scenario_tables(name: str) -> str:
    """The observation table of every agent group of a shipped scenario (markdown)."""
    from swarm import config

    sc = config.load(name)
    parts = [f"### {sc.name}"]
    for g, lay in zip(sc.agents, layouts_for(sc).values()):
        parts.append(f"group `{g.group}` ({g.behaviour}), {lay.size} floats:\n\n{lay.table()}")
    return "\n\n".join(parts)


if __name__ == "__main__":
    for n in sys.argv[1:]:
        print(scenario_tables(n))
        print()
