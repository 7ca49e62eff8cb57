"""Global behaviour of the ground servo laws from a grid of starts (issue 20): the grid, one batch
run of many independent robots, and the success test. Shared by tests/servo/test_servo_grid.py
(a small fixed subset) and benchmarks/bench_servo_grid.py (the full study).

A batch is one simulation of the law's shipped scenario with one robot per start (the robots do
not see or talk to each other: every sensor ``sees: landmarks``), so N starts cost one world and
one sensing pass per tick. Outcomes come from ground truth kept by the framework; the behaviours
see only their own readings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

PX_PER_RAD_PANORAMA = 1024 / (2 * math.pi)   # the trifocal scenario's bearing sensor: 1024 px around


@dataclass(frozen=True)
class Law:
    """How the study runs one law: its scenario, the sensor that takes the pixel noise, the goal
    pose, the run length, the success bounds (position m, heading deg) per noise level and any
    extra overrides (the variant)."""

    name: str                       # the study's name for this law (and variant)
    scenario: str
    sensor: str = "camera"
    kind: str = "pinhole"           # pinhole | bearing (noise in rad: px / PX_PER_RAD_PANORAMA)
    steps: int = 400
    bounds: dict = field(default_factory=lambda: {0.0: (0.02, 1.0)})
    overrides: tuple[str, ...] = ()
    fov: bool = False               # success also needs every target point kept in the image
    heading: bool = True            # success needs the heading bound (visual memory: see bounds)
    goal: tuple[float, float, float] = (0.0, 0.0, 0.0)
    count_param: str = "agents[0]"

    def noise_override(self, px: float) -> tuple[str, ...]:
        if self.kind == "bearing":
            return (f"{self.count_param}.sensors.{self.sensor}.noise={px / PX_PER_RAD_PANORAMA:.6g}",)
        return (f"{self.count_param}.sensors.{self.sensor}.noise_px={px:g}",)


def ring_starts(goal: tuple[float, float, float], radii: tuple[float, ...], bearings_deg: tuple[float, ...],
                heading_seed: int = 20) -> list[tuple[float, float, float]]:
    """Starts on rings about the goal: every radius x every bearing (degrees from the direction
    straight behind the goal, counter-clockwise), headings spread over the whole circle.

    The n headings are the n equally spaced angles k 2 pi / n (from the goal's heading), dealt to
    the starts by a fixed permutation (numpy seed ``heading_seed``), so every heading occurs once
    and near and far starts, left and right, get all kinds of headings."""
    gx, gy, gth = goal
    pos = [(r, b) for r in radii for b in bearings_deg]
    n = len(pos)
    perm = np.random.default_rng(heading_seed).permutation(n)
    out = []
    for i, (r, b) in enumerate(pos):
        a = gth + math.pi + math.radians(b)
        th = gth + 2 * math.pi * perm[i] / n
        th = math.atan2(math.sin(th), math.cos(th))
        out.append((round(gx + r * math.cos(a), 4), round(gy + r * math.sin(a), 4), round(th, 4)))
    return out


@dataclass
class Outcome:
    """One robot of a batch: its start, final pose errors, the largest number of target points
    it lost from the image, its events (first lines), and the verdict."""

    start: tuple[float, float, float]
    pos_err: float
    head_err: float
    fov_lost: int
    events: list[str]
    ok: bool = False

    @property
    def said(self) -> str:
        """The law's own statement about the start (an event with 'cannot' or 'lost'), if any."""
        for e in self.events:
            if "cannot" in e or "lost" in e or "failed" in e:
                return e
        return ""


class _Keep:
    """Observer: per-robot final states, worst lost target points, events."""

    def __init__(self, n: int, camera: str | None) -> None:
        self.n, self.camera = n, camera
        self.lost = np.zeros(n, int)
        self.events: list[list[str]] = [[] for _ in range(n)]
        self.states = None

    def start(self, sim) -> None:
        self.ids = list(sim.ids)

    def record(self, r) -> None:
        self.states = r.world.states[0].copy()
        for a, e in r.events:
            self.events[self.ids.index(a)].append(e)
        if self.camera is not None and r.truths:
            total = len(r.world.landmarks)
            for i in range(self.n):
                t = r.truths[i].get(self.camera) if r.truths[i] else None
                if t is not None:
                    self.lost[i] = max(self.lost[i], total - len(np.unique(t["ids"])))

    def close(self, status: str) -> None:
        pass


def run_batch(law: Law, starts: list[tuple[float, float, float]], noise_px: float, seed: int,
              steps: int | None = None, extra: tuple[str, ...] = ()) -> list[Outcome]:
    """One simulation of ``law`` with a robot per start; the verdict per robot from ``law.bounds``."""
    from swarm import config
    from swarm.runtime import Simulation

    g = law.count_param
    poses = "[" + ", ".join(f"[{x}, {y}, {t}]" for x, y, t in starts) + "]"
    ov = [f"{g}.count={len(starts)}", f"{g}.init.poses={poses}", f"seed={seed}", "sim.executor=inprocess",
          "sim.on_agent_failure=continue", f"sim.steps={steps or law.steps}", "metrics=[]", "goal={}",
          *law.noise_override(noise_px), *law.overrides, *extra]
    sc = config.load(law.scenario, ov)
    keep = _Keep(len(starts), law.sensor if law.fov else None)
    sim = Simulation(sc, observers=[keep])
    try:
        sim.run()
    finally:
        sim.close("completed")
    goal = np.asarray(law.goal, float)
    bound_p, bound_h = law.bounds[noise_px]
    out = []
    for i, s in enumerate(starts):
        x = keep.states[i]
        pe = float(np.hypot(x[0] - goal[0], x[1] - goal[1]))
        he = float(abs(math.degrees(math.atan2(math.sin(x[2] - goal[2]), math.cos(x[2] - goal[2])))))
        o = Outcome(tuple(s), pe, he, int(keep.lost[i]), keep.events[i])
        o.ok = pe <= bound_p and (he <= bound_h or not law.heading) and (o.fov_lost == 0 or not law.fov)
        out.append(o)
    return out
