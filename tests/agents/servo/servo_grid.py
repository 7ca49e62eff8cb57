"""Global behaviour of the ground servo laws from a grid of starts (issue 20): the grid, one batch
run of many independent robots, and the success test. Shared by tests/agents/servo/test_servo_grid.py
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

from agents import events as ev
from swarm.runtime.events import AGENT_FAILED

SEARCH = 11.0                                # agents/servo/modes.py: the target search before a law starts
# the law's own statements about its start, by priority (Outcome.said)
LOST = (ev.SERVO_LOST_SEARCHING, ev.SERVO_LOST, ev.EH_LOST_SEARCHING, ev.EH_LOST, ev.TARGET_LOST, AGENT_FAILED)
SAID = ((ev.CANNOT_START,), LOST, (ev.OUTSIDE_EPIPOLAR_REGION,))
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
    starts: tuple[tuple[float, float, float], ...] = ()
    route: tuple[tuple[float, float], ...] = ()   # visual memory: success also needs the route deviation
    route_max: float = 0.3                        # m (the scenario's servo_route_deviation bound)
    origin: tuple[float, float, float] | None = None   # the start regions' centre (default: the goal)
    noises: tuple[float, ...] = (0.0, 0.5, 1.0)   # the full study's noise levels and seeds for this law
    seeds: tuple[int, ...] = (0, 1, 2)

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
    it lost from the image, its events, whether it searched for its target first (info mode
    ``search``), and the verdict."""

    start: tuple[float, float, float]
    pos_err: float
    head_err: float
    fov_lost: int
    events: list[str]
    ok: bool = False
    route_dev: float = 0.0
    last: str = ""                 # the law's mode (or step) at the end of the run
    searched: bool = False

    @property
    def said(self) -> str:
        """The law's own statement about the start (a ``cannot_start``, lost or failed, else an
        ``outside_epipolar_region`` event), if any."""
        for kinds in SAID:
            for e in self.events:
                if any(k.matches(e) for k in kinds):
                    return e
        return ""


def route_distance(q: np.ndarray, route: np.ndarray) -> np.ndarray:
    """Distances (N,) of points q (N, 2) to the polyline ``route`` (M, 2)."""
    a, b = route[:-1], route[1:]
    ab = b - a
    s = np.clip(np.einsum("nmi,mi->nm", q[:, None, :] - a[None], ab) / np.maximum(np.einsum("mi,mi->m", ab, ab), 1e-12), 0, 1)
    return np.min(np.linalg.norm(a[None] + s[..., None] * ab[None] - q[:, None, :], axis=2), axis=1)


def _last_mode(info: dict) -> str:
    from agents.servo.modes import MODE_NAMES

    if "mode" in info and np.isfinite(info["mode"]):
        return MODE_NAMES.get(int(info["mode"]), "?")
    if "step" in info:
        return f"step {int(info['step'])}"
    return ""


class _Keep:
    """Observer: per-robot final states, worst lost target points, worst route deviation, events."""

    def __init__(self, n: int, camera: str | None, route: np.ndarray | None = None) -> None:
        self.n, self.camera, self.route = n, camera, route
        self.dev = np.zeros(n)
        self.started = np.zeros(n, bool)
        self.searched = np.zeros(n, bool)
        self.last = [""] * n
        self.lost = np.zeros(n, int)
        self.events: list[list[str]] = [[] for _ in range(n)]
        self.states = None

    def start(self, sim) -> None:
        self.ids = list(sim.ids)

    def record(self, r) -> None:
        self.states = r.world.states[0].copy()
        if self.route is not None:
            self.dev = np.maximum(self.dev, route_distance(self.states[:, :2], self.route))
        for a, e in r.events:
            self.events[self.ids.index(a)].append(e)
        for i, d in enumerate(r.decisions[: self.n]):
            if d is not None and d.info.get("mode") != SEARCH:
                self.started[i] = True
            if d is not None and d.info.get("mode") == SEARCH:
                self.searched[i] = True
            if d is not None:
                self.last[i] = _last_mode(d.info)
        if self.camera is not None and r.truths:
            total = len(r.world.landmarks)
            for i in range(self.n):
                t = r.truths[i].get(self.camera) if r.truths[i] else None
                if t is not None and self.started[i]:   # the law's run, not the search before it
                    self.lost[i] = max(self.lost[i], total - len(np.unique(t["ids"])))

    def close(self, status: str) -> None:
        pass


def run_batch(law: Law, starts: list[tuple[float, float, float]] | None, noise_px: float, seed: int,
              steps: int | None = None, extra: tuple[str, ...] = ()) -> list[Outcome]:
    """One simulation of ``law`` with a robot per start; the verdict per robot from ``law.bounds``."""
    from swarm import config
    from swarm.runtime import Simulation

    starts = list(law.starts) if starts is None else starts
    g = law.count_param
    poses = "[" + ", ".join(f"[{x}, {y}, {t}]" for x, y, t in starts) + "]"
    ov = [f"{g}.count={len(starts)}", f"{g}.init.poses={poses}", f"seed={seed}", "sim.executor=inprocess",
          "sim.on_agent_failure=continue", f"sim.steps={steps or law.steps}", "metrics=[]", "goal={}",
          *law.noise_override(noise_px), *law.overrides, *extra]
    sc = config.load(law.scenario, ov)
    keep = _Keep(len(starts), law.sensor if law.fov else None, np.asarray(law.route, float) if law.route else None)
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
        o = Outcome(tuple(s), pe, he, int(keep.lost[i]), keep.events[i], route_dev=float(keep.dev[i]), last=keep.last[i],
                    searched=bool(keep.searched[i]))
        o.ok = (pe <= bound_p and (he <= bound_h or not law.heading) and (o.fov_lost == 0 or not law.fov)
                and (not law.route or o.route_dev <= law.route_max))
        out.append(o)
    return out


def failure_reason(law: Law, o: Outcome) -> str:
    """Why a start failed, in a few words: the law's own statement, else what the bounds saw."""
    if o.said:
        s = o.said.split(": ", 1)[-1] if ": " in o.said else o.said
        return s[:90]
    bp, bh = law.bounds.get(0.0, (0.02, 1.0))
    parts = []
    if law.fov and o.fov_lost:
        parts.append(f"{o.fov_lost} target points left the image")
    if law.route and o.route_dev > law.route_max:
        parts.append(f"left the route by {o.route_dev:.2f} m")
    parts.append(f"ends {100 * o.pos_err:.1f} cm, {o.head_err:.1f} deg off" + (f" in {o.last}" if o.last else ""))
    return ", ".join(parts)


def start_region(law: Law, s: tuple[float, float, float]) -> str:
    """A start named by its distance and bearing from the goal (0 = straight behind it,
    counter-clockwise) and its heading relative to the goal's."""
    gx, gy, gth = law.origin or law.goal
    dx, dy = s[0] - gx, s[1] - gy
    r = math.hypot(dx, dy)
    b = math.degrees(math.atan2(dy, dx) - gth - math.pi)
    b = (b + 180.0) % 360.0 - 180.0
    h = (math.degrees(s[2] - gth) + 180.0) % 360.0 - 180.0
    return f"r={r:.1f} m, bearing {b:+.0f}, heading {h:+.0f} deg"


# ---------------------------------------------------------------------------------------------
# the grid per law (issue 20): rings of starts at 1-7 m, headings over the whole circle

REAR = (-45.0, -27.0, -9.0, 9.0, 27.0, 45.0)        # bearings behind the goal (the targets are ahead)
RADII = (1.0, 3.0, 5.0, 7.0)
AROUND = tuple(float(b) for b in range(-180, 180, 45))


def _px(b05: tuple[float, float]) -> dict:
    """Bounds per noise: noise-free the issue's 2 cm / 1 deg; 0.5 px the law's stated bound
    (its test); 1 px twice that (the errors scale with the noise; no law states a 1 px bound)."""
    return {0.0: (0.02, 1.0), 0.5: b05, 1.0: (2 * b05[0], 2 * b05[1])}


VM_ROUTE = ((-3.0, -2.0), (-2.4, -2.0), (-1.8, -2.0), (-1.209, -1.911), (-0.671, -1.651), (-0.233, -1.243),
            (0.064, -0.725), (0.195, -0.141), (0.237, 0.457), (0.28, 1.056), (0.322, 1.654))


def _vm_starts() -> tuple[tuple[float, float, float], ...]:
    """Visual memory: about the route's first key pose (-3, -2, 0), 0.1-0.5 m off, headings
    within +-40 deg of the route's (the method follows a taught route from its start; see the
    benchmark's docstring)."""
    out = []
    rng = np.random.default_rng(20)
    radii, bearings = (0.1, 0.2, 0.3, 0.5), (-150.0, -90.0, -30.0, 30.0, 90.0, 150.0)
    heads = rng.permutation(np.linspace(-40, 40, 24))
    for i, (r, b) in enumerate((r, b) for r in radii for b in bearings):
        a = math.radians(b) + math.pi
        out.append((round(-3.0 + r * math.cos(a), 4), round(-2.0 + r * math.sin(a), 4), round(math.radians(heads[i]), 4)))
    return tuple(out)


def laws() -> dict[str, Law]:
    """The study's laws by name (variant ``project``, the default)."""
    rear = tuple(ring_starts((0.0, 0.0, 0.0), RADII, REAR))
    tri = tuple(ring_starts((0.0, 0.0, 0.0), (1.0, 3.0, 5.0), AROUND))
    return {
        "epipolar": Law("epipolar", "servo_epipolar", steps=400, bounds=_px((0.10, 1.0)), starts=rear),
        "epipole_homography": Law("epipole_homography", "servo_epipole_homography", steps=450,
                                  bounds=_px((0.04, 0.5)), starts=rear),
        "homography": Law("homography", "servo_homography", steps=400, bounds=_px((0.04, 0.5)), starts=rear),
        "trifocal": Law("trifocal", "servo_trifocal", sensor="bearing", kind="bearing", steps=400,
                        bounds=_px((0.06, 1.0)), starts=tri),
        "fov_3step": Law("fov_3step", "servo_fov_3step", steps=700, bounds=_px((0.03, 1.0)), fov=True, starts=rear),
        "fov_5step": Law("fov_5step", "servo_fov_5step", steps=1000, bounds=_px((0.03, 1.0)), fov=True, starts=rear),
        "visual_memory": Law("visual_memory", "visual_memory_nav", steps=700, bounds=_px((0.03, 180.0)),
                             heading=False, goal=(0.322, 1.654, 1.5), route=VM_ROUTE, origin=(-3.0, -2.0, 0.0), starts=_vm_starts()),
        # the omnidirectional variant costs 20-80 s of CPU per robot (1D trifocal pose fits, more with
        # noise): every 4th start of the grid (6), one seed, 0 and 0.5 px
        "visual_memory_omni": Law("visual_memory_omni", "visual_memory_nav_omni", sensor="bearing", kind="bearing", steps=700,
                                  bounds=_px((0.03, 180.0)), heading=False, goal=(0.322, 1.654, 1.5), route=VM_ROUTE,
                                  origin=(-3.0, -2.0, 0.0), starts=_vm_starts()[::4], noises=(0.0, 0.5), seeds=(0,)),
    }
