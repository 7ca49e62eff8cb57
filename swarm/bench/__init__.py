"""``swarm bench``: speed measured as ratios against a baseline run in the same process.

- ``tick_processes``: tick rate of heading_consensus on the processes executor at N = 8 and 32,
  against the bare lockstep floor of the same transport (coordinator and echo workers exchanging
  frames of the same sizes with no work). Goal: at least 0.5 of the floor. Also the executor
  alone (one tick's frames sent and answered again and again: the agents' side and the codec,
  without world, sensing, graph or routing), to split the gap between the two.
- ``processes_startup``: seconds until 12 agents are ready on the processes executor (fresh and
  again), against spawning each agent. Goal: within 5 s on 2 cores.
- ``transports``: the lockstep floors of multiprocessing pipes, shared memory + semaphores and
  ZeroMQ ipc sockets at N = 8 and 32, relative to pipes (how the executor's transport was chosen).
- ``world_sensing``: world step + pinhole sensing + graph for N = 100 and 1000 robots and 200
  landmarks, against the bare numpy kernel of the same maths (one batched projection, culling,
  noise, raster order and per-robot split of pixels and descriptors, compass, unicycle step,
  cKDTree pairs). Goal: within 1.5x.
- ``env_vs_mpe``: the PettingZoo env's agent-steps/s at N = 30 against mpe2's simple_spread
  (simple_spread_v4 in current mpe2, v3 in older releases; ``pip install -e '.[bench]'``).
- ``ray_scaling``: ticks/s at N = 8, 64, 256 on ray grouped, ray one actor per agent and
  processes (run it under ``unshare -n``: Ray binds beyond loopback).
- ``inprocess_vs_mpe``: agent-steps per second of the inprocess executor at N = 30 against
  PettingZoo MPE's simple_spread (package mpe2) at N = 30. Goal: at least 10x.
- ``scale`` (issue 22), side by side in one run: heading_consensus at N = 10,000 (scenario
  swarm_10k, batched step, columnar router) against the bare numpy kernel of the same maths plus
  a pinhole projection of 200 landmarks per robot (unicycle step, cKDTree pairs, consensus sums
  over the pairs, projection and culling; goal: at least a third of its rate), and against the
  kernel without the projection (for context); the cost per robot at N = 10,000 against N = 100
  at the same density (goal: within 2x); agent-steps/s at N = 30 against mpe2's simple_spread
  (goal: at least 60x); world + sensing + graph against the bare kernel of world_sensing at N =
  100, 1000, 10,000 (goal: within 1.5x; the tick's stacked readings, and for context with every
  robot's reading made, as a per-agent step reads it); peak RSS per robot at N = 10,000.
- ``matcher``: agents.vision.features.match_descriptors against a bare cv2.BFMatcher(...).knnMatch
  (k = 2, one direction) on the same descriptors: two robots' landmark views of
  epipole_consensus (float32, D = 32) with the option sets of its callers (epipole consensus:
  mutual + gate; servo planar target: mutual + ratio; association: mutual + both ratios + gate),
  SIFT of the vision test scene (D = 128) cross-checked, and ORB (Hamming, OpenCV's norm).
  Goal: at most 1.2x the time of knnMatch, which does less (no mutual check, no exact distances).
- ``render``: swarm.sensing.render.render of the vision test scene (floor, wall, box; 640 x 480)
  against bare cv2.warpPerspective of the same planes' textures (level 0, no z-buffer, no mip
  levels, no alpha), once into the full frame per plane and once into each plane's bounding
  window. Goal: within 2x of the bare warps.
- The whole epipole_consensus tick before/after is an A/B of two source trees:
  ``python benchmarks/ab_epipole_consensus.py <baseline tree> .`` (goal: 10x fewer s per tick).
"""

from __future__ import annotations

import gc
import math
import os
import sys
import time
from typing import Callable, TextIO

import numpy as np



def _rate(fn: Callable[[], None], min_time: float = 1.0, min_reps: int = 3) -> float:
    """Calls per second of ``fn`` over at least ``min_time`` seconds (after one warm-up call)."""
    fn()
    n, t0 = 0, time.perf_counter()
    while True:
        fn()
        n += 1
        dt = time.perf_counter() - t0
        if dt >= min_time and n >= min_reps:
            return n / dt


def _compare(*fns: Callable[[], None], seconds: float, rounds: int = 4) -> tuple[float, ...]:
    """Rates of ``fns`` measured in alternation, best of ``rounds`` each, so that load from other
    processes on the machine hits them alike."""
    best = [0.0] * len(fns)
    for _ in range(rounds):
        for i, f in enumerate(fns):
            best[i] = max(best[i], _rate(f, seconds / rounds))
    return tuple(best)


def _consensus(n: int, executor: str, steps: int = 100000):
    from swarm import config
    from swarm.runtime.tick import Simulation

    sc = config.load("heading_consensus", [f"agents[0].count={n}", f"sim.executor={executor}", f"sim.steps={steps}",
                                          "metrics=[]", "goal={}", "agents[0].init.random.min_separation=0"])
    sim = Simulation(sc)
    sim.reset()
    gc.freeze()  # as `swarm run` does after the reset: the run's long-lived objects out of the collector's walks
    return sim


def bench_tick_processes(quick: bool = False) -> list[dict]:
    """heading_consensus ticks/s on the processes executor against a lockstep floor (echo workers
    exchanging the same frame sizes over pipes), and the executor alone.

    Kept as a measure of the per-tick transport overhead, not as a goal: a Python agent woken
    cold after every context switch cannot approach echo workers with 9+ processes on 2 cores
    (issue 2 ended blocked on ">= 0.5 of the floor"; issue 21 retired it). What a user gains from
    per-agent processes is measured on vision-heavy runs (``vision_processes``)."""
    from swarm.bench.transport_floors import start_pipe

    rows = []
    for n in (8, 32):
        sim = _consensus(n, "processes")
        ex = sim.executor
        for _ in range(50):  # warm up, and learn the frame sizes the floor must exchange
            sim.step()
        up = ex.bytes_sent / sim.k / n
        down = ex.bytes_received / sim.k / n
        lockstep, stop = start_pipe(n, int(up), int(down))
        # the executor alone: this tick's frames, sent and answered again and again, with no world,
        # sensing, graph or routing (the share of the tick that is the agents' side and the codec)
        obs, _ = sim.sensing.observe(sim.world, sim.sensing_rng)
        inbox = sim.router.deliver(sim.k)
        sim.router.send(sim.k, sim.graph(), [d.outbox if d is not None else [] for d in ex.step(obs, inbox)])
        inbox = sim.router.deliver(sim.k + 1)

        def executor_only() -> None:
            ex.submit(obs, inbox)
            ex.collect()

        # in alternation, best of each: load from elsewhere on the machine hits them alike
        rate, alone, floor = _compare(sim.step, executor_only, lockstep, seconds=3.0 if quick else 12.0)
        sim.close()
        stop()
        rows.append({"N": n, "ticks/s": rate, "floor ticks/s": floor, "ratio": rate / floor, "goal": "none (see docstring)",
                     "executor alone/s": alone, "alone/floor": alone / floor,
                     "bytes/agent/tick": f"{up:.0f} up, {down:.0f} down"})
    return rows


_STARTUP = """
import sys, time
from swarm import config
from swarm.runtime.processes import Processes
from swarm.runtime.tick import Simulation
sc = config.load("heading_consensus", ["agents[0].count=12", "sim.steps=3"])
specs = Simulation(sc).reset()
for _ in range(2):
    ex = Processes(start_method=sys.argv[1])
    t0 = time.perf_counter()
    ex.start(specs, sc.seed)
    print(time.perf_counter() - t0)
    ex.close()
"""


def bench_processes_startup(quick: bool = False) -> list[dict]:
    """Seconds until 12 heading_consensus agents are ready on the processes executor, in a fresh
    process (the template's start and imports included) and again in the same process; against
    spawning every agent (start method spawn; skipped with --quick). Goal: within 5 s."""
    import subprocess
    import sys

    def seconds(method: str) -> list[float]:
        out = subprocess.run([sys.executable, "-c", _STARTUP, method], capture_output=True, text=True, check=True).stdout
        return [float(x) for x in out.split()]

    first, again = seconds("forkserver")
    spawn = None if quick else seconds("spawn")[0]
    return [{"N": 12, "start-up s": first, "again s": again, "spawn s": spawn if spawn is not None else "(--quick)",
             "spawn/start-up": spawn / first if spawn is not None else "", "goal": "<= 5 s"}]


def bench_transports(quick: bool = False) -> list[dict]:
    """Lockstep floors of pipe, shared memory + semaphores and ZeroMQ ipc at the frame sizes of
    heading_consensus (232 bytes up, 148 down; 920 up at N = 32), in alternation, relative to pipe."""
    import importlib.util

    from swarm.bench.transport_floors import FLOORS

    rows = []
    for n, up in ((8, 232), (32, 920)):
        names = [k for k in FLOORS if k != "zmq" or importlib.util.find_spec("zmq") is not None]
        floors = {k: FLOORS[k](n, up, 148) for k in names}
        best = {k: 0.0 for k in names}
        for _ in range(4):
            for k in names:
                best[k] = max(best[k], _rate(floors[k][0], 0.25 if quick else 1.5))
        for k in names:
            floors[k][1]()
            rows.append({"N": n, "transport": k, "lockstep/s": best[k], "vs pipe": best[k] / best["pipe"]})
        if "zmq" not in names:
            rows.append({"N": n, "transport": "zmq", "lockstep/s": "not installed (pip install pyzmq)", "vs pipe": ""})
    return rows


def bench_world_sensing(quick: bool = False) -> list[dict]:
    rows = []
    for n in (100, 1000):
        r_ours, r_bare, _ = _world_sensing_rates(n, quick)
        rows.append({"N": n, "landmarks": 200, "ours steps/s": r_ours, "bare numpy steps/s": r_bare,
                     "slowdown": r_bare / r_ours, "goal": "<= 1.5"})
    return rows


def _world_sensing_rates(n: int, quick: bool, materialised: bool = False) -> tuple[float, float, float | None]:
    """Steps/s of world step + pinhole and compass sensing + graph for n robots and 200
    landmarks, ours (as the tick does it: stacked readings, a batched group's actions as one
    array) and the bare numpy kernel of the same maths, in alternation; with ``materialised``,
    also ours with every robot's readings made (what per-agent steps read)."""
    from scipy.spatial import cKDTree

    from comms.graph import CommGraph
    from swarm import config
    from swarm.runtime.tick import Simulation

    raw = {
        "name": "bench_world", "seed": 0, "sim": {"steps": 10**6},
        "world": {"landmarks": [{"kind": "box", "count": 200, "low": [-20, -20, 0], "high": [20, 20, 2]}]},
        "comms": {"range": 3.0},
        "agents": [{"group": "robot", "count": n, "behaviour": "heading_consensus",
                    "body": {"kind": "unicycle"},
                    "sensors": {"camera": {"kind": "pinhole", "noise_px": 0.5, "mount": {"position": [0, 0, 0.5]}},
                                "compass": {}},
                    "init": {"random": {"low": [-20, -20, -3.14], "high": [20, 20, 3.14]}}}],
    }
    sim = Simulation(config.validate(raw))
    sim.reset()
    u = np.tile([0.2, 0.1], (n, 1))
    rng = np.random.default_rng(0)

    def ours(read: bool = False):
        CommGraph.from_positions(sim.world.positions(), 3.0)
        obs, _ = sim.sensing.observe(sim.world, rng)
        if read:
            for i in range(n):
                obs[i]["camera"], obs[i]["compass"]
        sim.world = sim.world.step(list(u), 0.1, stacked=(u,))

    cam = sim.sensing.sensors[0]["camera"]
    K, Tbc = cam.p.K(), cam.T_body_camera
    P = sim.world.landmarks.points
    D = sim.world.landmarks.desc
    x = sim.world.states[0].copy()

    def bare():
        nonlocal x
        cKDTree(x[:, :2]).query_pairs(3.0, output_type="ndarray")
        c, s = np.cos(x[:, 2]), np.sin(x[:, 2])
        R = np.zeros((n, 3, 3))
        R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1], R[:, 2, 2] = c, -s, s, c, 1
        Rc = R @ Tbc[:3, :3]
        tc = np.concatenate([x[:, :2], np.zeros((n, 1))], 1) + R @ Tbc[:3, 3]
        pc = (P[None] - tc[:, None]) @ Rc
        uv = pc[..., :2] / pc[..., 2:3] * [K[0, 0], K[1, 1]] + K[:2, 2]
        vis = (pc[..., 2] > 0.05) & (uv[..., 0] >= 0) & (uv[..., 0] < 640) & (uv[..., 1] >= 0) & (uv[..., 1] < 480)
        rows, cols = np.nonzero(vis)
        seen = uv[rows, cols] + rng.normal(0, 0.5, (len(rows), 2))
        order = np.lexsort((seen[:, 0], np.floor(seen[:, 1]), rows))  # raster order, as the sensor gives
        rows, cols, seen = rows[order], cols[order], seen[order]
        d = D[cols]  # the descriptors of what each robot sees
        ends = np.cumsum(np.bincount(rows, minlength=n)).tolist()
        [(seen[a:b], d[a:b]) for a, b in zip([0] + ends[:-1], ends)]
        np.arctan2(R[:, 1, 0], R[:, 0, 0])  # compass
        th1 = x[:, 2] + 0.1 * 0.1
        x = np.stack([x[:, 0] + 2.0 * (np.sin(th1) - s), x[:, 1] - 2.0 * (np.cos(th1) - c), th1], -1)

    fns = (ours, bare, lambda: ours(read=True)) if materialised else (ours, bare)
    rates = _compare(*fns, seconds=(2.0 if quick else 8.0) * len(fns) / 2)
    sim.close()
    return rates[0], rates[1], (rates[2] if materialised else None)


def _mpe_spread():
    """(name, module) of mpe2's simple_spread: v4 in current mpe2, v3 in older releases; None
    when mpe2 is not installed."""
    import importlib

    for name in ("simple_spread_v4", "simple_spread_v3"):
        try:
            return name, importlib.import_module(f"mpe2.{name}")
        except ImportError:
            continue
    return None


def _mpe_env(n: int):
    """mpe2's simple_spread with n agents and fixed random actions, reset: (name, step, close)."""
    found = _mpe_spread()
    if found is None:
        return None
    name, mod = found
    env = mod.parallel_env(N=n, max_cycles=10**9, continuous_actions=True)
    env.reset(seed=0)
    acts = {a: env.action_space(a).sample() for a in env.agents}
    return name, (lambda: env.step(acts)), env.close


def _mpe_agent_steps(quick: bool, n: int = 30) -> tuple[str, float] | None:
    """(name, agent-steps/s) of mpe2's simple_spread with n agents and fixed random actions
    (None: mpe2 is not installed)."""
    found = _mpe_env(n)
    if found is None:
        return None
    name, step, close = found
    rate = _rate(step, 1.0 if quick else 3.0) * n
    close()
    return name, rate


def bench_inprocess_vs_mpe(quick: bool = False) -> list[dict]:
    sim = _consensus(30, "inprocess")
    ours = _rate(sim.step, 1.0 if quick else 3.0) * 30
    sim.close()
    theirs = _mpe_agent_steps(quick)
    if theirs is None:
        return [{"N": 30, "ours agent-steps/s": ours, "mpe2": "not installed (pip install -e '.[bench]')"}]
    name, rate = theirs
    return [{"N": 30, "ours agent-steps/s": ours, f"mpe2 {name} agent-steps/s": rate,
             "ratio": ours / rate, "goal": ">= 10"}]


def bench_env_vs_mpe(quick: bool = False) -> list[dict]:
    """PettingZoo env agent-steps/s at N = 30 (random actions) against mpe2's simple_spread."""
    import swarm.env

    env = swarm.env.parallel_env("heading_consensus", max_cycles=10**9, agents__0__count=30,
                                 set=["agents[0].init.random.min_separation=0"])
    env.reset(seed=0)
    acts = {a: env.action_space(a).sample() for a in env.agents}
    ours = _rate(lambda: env.step(acts), 1.0 if quick else 3.0) * 30
    env.close()
    theirs = _mpe_agent_steps(quick)
    if theirs is None:
        return [{"N": 30, "swarm env agent-steps/s": ours, "mpe2": "not installed (pip install -e '.[bench]')"}]
    name, rate = theirs
    return [{"N": 30, "swarm env agent-steps/s": ours, f"mpe2 {name} agent-steps/s": rate, "ratio": ours / rate}]


_SCALE_RANGE, _SCALE_HALF = 3.0, 86.6  # swarm_10k: 3 m range, 10,000 robots on a 173 m square


def _swarm(n: int, batched: bool = True):
    """swarm_10k with n robots at its density (the square scaled by sqrt(n / 10,000)), reset; no
    metrics (the tick, the executor, the router and the world only)."""
    from swarm import config
    from swarm.runtime.executors import InProcess
    from swarm.runtime.tick import Simulation

    h = _SCALE_HALF * (n / 10000) ** 0.5
    sc = config.load("swarm_10k", [f"agents[0].count={n}", "sim.steps=1000000", "metrics=[]", "goal={}",
                                   f"agents[0].init.random.low=[{-h},{-h},-3.14159]",
                                   f"agents[0].init.random.high=[{h},{h},3.14159]"])
    sim = Simulation(sc, executor=InProcess(batched=batched))
    sim.reset()
    return sim


def _consensus_kernel(sim, landmarks: int = 200):
    """The bare numpy kernel of one heading_consensus tick of ``sim``'s robots (cKDTree pairs in
    range, wrapped heading differences summed per robot both ways, clipped w, the unicycle's
    exact step), plus, with ``landmarks`` > 0, a pinhole projection and culling of that many
    landmarks per robot (the issue's reference): a function that runs one tick."""
    from scipy.spatial import cKDTree

    g = sim.world.groups[0]
    p = sim.executor.behaviours[0].params
    x = sim.world.states[0].copy()
    n, dt, r = len(x), sim.scenario.sim.dt, sim.scenario.comms.range
    w_max = g.body.p.w_max
    rng = np.random.default_rng(0)
    P = rng.uniform([-_SCALE_HALF, -_SCALE_HALF, 0.0], [_SCALE_HALF, _SCALE_HALF, 2.0], (landmarks, 3))
    K = np.array([[500.0, 0, 320], [0, 500.0, 240], [0, 0, 1]])
    R_bc = np.array([[0.0, 0, 1], [-1, 0, 0], [0, -1, 0]])  # camera along the heading (OpenCV axes)

    def wrap(a):
        return np.pi - np.mod(np.pi - a, 2 * np.pi)

    def tick() -> None:
        nonlocal x
        pairs = cKDTree(x[:, :2]).query_pairs(r, output_type="ndarray")
        i, j = pairs[:, 0], pairs[:, 1]
        th = x[:, 2]
        total = np.bincount(i, wrap(th[j] - th[i]), n) + np.bincount(j, wrap(th[i] - th[j]), n)
        w = np.clip(p.K * total, -w_max, w_max)
        if landmarks:
            c, s = np.cos(th), np.sin(th)
            R = np.zeros((n, 3, 3))
            R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1], R[:, 2, 2] = c, -s, s, c, 1
            Rc = R @ R_bc
            tc = np.concatenate([x[:, :2], np.full((n, 1), 0.5)], 1)
            pc = (P[None] - tc[:, None]) @ Rc
            uv = pc[..., :2] / pc[..., 2:3] * [K[0, 0], K[1, 1]] + K[:2, 2]
            vis = (pc[..., 2] > 0.05) & (uv[..., 0] >= 0) & (uv[..., 0] < 640) & (uv[..., 1] >= 0) & (uv[..., 1] < 480)
            np.nonzero(vis)
        th1 = th + w * dt
        ws = np.where(np.abs(w) < 1e-9, 1.0, w)
        x = np.stack([x[:, 0] + p.v / ws * (np.sin(th1) - np.sin(th)), x[:, 1] - p.v / ws * (np.cos(th1) - np.cos(th)),
                      wrap(th1)], -1)

    return tick


_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # the tree of this package


def _peak_rss_mb(n: int, ticks: int = 5) -> float:
    """Peak RSS (MB) of a fresh process that builds the n-robot swarm and runs ``ticks`` ticks."""
    import subprocess
    import sys

    # VmHWM, not getrusage's ru_maxrss: Linux carries ru_maxrss over fork and exec from the parent
    code = ("import swarm.bench as b\n"
            f"sim = b._swarm({n})\n"
            f"for _ in range({ticks}): sim.step()\n"
            "print(next(l.split()[1] for l in open('/proc/self/status') if l.startswith('VmHWM')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=600,
                         env={**os.environ, "PYTHONPATH": os.pathsep.join([_ROOT, os.environ.get("PYTHONPATH", "")])})
    return int(out.stdout.split()[-1]) / 1024.0  # kB


def bench_scale(quick: bool = False) -> list[dict]:
    """Issue 22's figures, side by side in one run (module docstring, ``scale``)."""
    s = 1.0 if quick else 4.0
    rows = []

    def row(measure, ours, base, ratio, goal, met=None, unit=""):
        rows.append({"measure": measure, "ours": f"{ours:.4g}{unit}", "baseline": base,
                     "ratio": "" if ratio is None else ratio,
                     "goal": goal, "met": "" if met is None else ("yes" if met else "NO")})

    big, small = _swarm(10000), _swarm(100)
    kernel, kernel_bare = _consensus_kernel(big), _consensus_kernel(big, landmarks=0)
    r_big, r_k, r_kb, r_small = _compare(big.step, kernel, kernel_bare, small.step, seconds=4 * s * 2)
    row("heading_consensus N=10,000 ticks/s", r_big, f"kernel + 200-landmark projection {r_k:.3g}", r_big / r_k,
        ">= 0.333", r_big / r_k >= 1 / 3)
    row("  (context) against the kernel without projection", r_big, f"kernel {r_kb:.3g}", r_big / r_kb, "")
    us_big, us_small = 1e6 / (r_big * 10000), 1e6 / (r_small * 100)
    row("us per robot N=10,000 vs N=100", us_big, f"N=100: {us_small:.3g} us", us_big / us_small, "<= 2",
        us_big / us_small <= 2, " us")
    big.close()
    small.close()
    mid, mid_alone = _swarm(1000), _swarm(1000, batched=False)
    r_mid, r_alone = _compare(mid.step, mid_alone.step, seconds=2 * s)
    row("  (context) N=1000 ticks/s, batched vs per-agent step", r_mid, f"per-agent {r_alone:.3g}", r_mid / r_alone, "")
    mid.close()
    mid_alone.close()

    sim = _consensus(30, "inprocess")
    mpe = _mpe_env(30)
    if mpe is None:
        row("heading_consensus N=30 agent-steps/s", _rate(sim.step, s) * 30, "mpe2 not installed "
            "(pip install -e '.[bench]')", None, ">= 60", False)
    else:
        name, mpe_step, mpe_close = mpe
        r30, r_mpe = _compare(sim.step, mpe_step, seconds=2 * s)
        row("heading_consensus N=30 agent-steps/s", r30 * 30, f"mpe2 {name} {r_mpe * 30:.3g}", r30 / r_mpe, ">= 60",
            r30 / r_mpe >= 60)
        mpe_close()
    sim.close()

    for n in (100, 1000, 10000):
        ours, bare, read = _world_sensing_rates(n, quick, materialised=n <= 1000)
        row(f"world+sensing+graph N={n} steps/s", ours, f"bare kernel {bare:.3g}", bare / ours, "slowdown <= 1.5",
            bare / ours <= 1.5)
        if read is not None:
            row("  (context) every robot's reading made", read, f"bare kernel {bare:.3g}", bare / read, "")

    mb_big, mb_small = _peak_rss_mb(10000), _peak_rss_mb(100)
    row("peak RSS N=10,000", mb_big, f"N=100: {mb_small:.4g} MB", None, "", unit=" MB")
    row("  per robot (above N=100's)", (mb_big - mb_small) * 1024 / 9900, f"total/N {mb_big * 1024 / 10000:.3g} kB",
        None, "", unit=" kB")
    return rows


def bench_ray_scaling(quick: bool = False) -> list[dict]:
    """Ticks/s at N = 8, 64, 256 on ray (grouped), ray (one actor per agent, up to N = 64) and processes.

    Run it in a loopback-only namespace: unshare -n sh -c 'ip link set lo up && swarm bench ray_scaling'.
    """
    import ray

    rows = []
    sizes = (8, 64) if quick else (8, 64, 256)
    ray.init(num_cpus=os.cpu_count() or 1, include_dashboard=False, log_to_driver=False, configure_logging=False,
             _node_ip_address="127.0.0.1")
    try:
        for n in sizes:
            row: dict = {"N": n}
            runs = [("ray grouped", "ray", []), ("ray 1 actor/agent", "ray", ["sim.agents_per_actor=1"]), ("processes", "processes", [])]
            if n > 64:  # one Ray worker process per agent: hundreds of processes do not fit a small machine
                runs = [r for r in runs if r[0] != "ray 1 actor/agent"]
                row["ray 1 actor/agent ticks/s"] = "skipped"
            for label, executor, sets in runs:
                from swarm import config
                from swarm.runtime.tick import Simulation

                sc = config.load("heading_consensus", [f"agents[0].count={n}", f"sim.executor={executor}", "metrics=[]", "goal={}",
                                                       "agents[0].init.random.min_separation=0", *sets])
                sim = Simulation(sc)
                sim.reset()
                row[f"{label} ticks/s"] = _rate(sim.step, 1.0 if quick else 3.0)
                sim.close()
            if isinstance(row["ray 1 actor/agent ticks/s"], float):
                row["grouped / per-agent"] = row["ray grouped ticks/s"] / row["ray 1 actor/agent ticks/s"]
            rows.append(row)
            print(format_rows([row]), flush=True)
    finally:
        ray.shutdown()
    return rows


VISION_HEAVY = {  # scenario -> (overrides, steps measured): rendered cameras, OpenCV features in the agents
    "mission": ([], 60),                       # associate + align: six 320x240 renders and SIFT per tick
    "data_association_images": (["agents[0].sensors.camera.render_every=1"], 12),
    "epipole_consensus": ([], 30),             # landmark features (no rendering): the matcher and 8-point
}


def _window(name: str, executor: str, overrides: list[str], steps: int) -> tuple[float, float]:
    """(seconds per tick, seconds per tick the coordinator waited in ``collect``) over the first
    ``steps`` ticks of ``name`` on ``executor`` (start-up excluded)."""
    from swarm import config
    from swarm.runtime.tick import Simulation

    sc = config.load(name, [f"sim.executor={executor}", f"sim.steps={steps}", *overrides])
    sim = Simulation(sc)
    sim.reset()
    ex, waited = sim.executor, [0.0]
    collect = ex.collect

    def timed_collect():
        t = time.perf_counter()
        try:
            return collect()
        finally:
            waited[0] += time.perf_counter() - t

    ex.collect = timed_collect
    sim.step()  # warm: first images, imports in the agents
    waited[0] = 0.0
    t0 = time.perf_counter()
    for _ in range(steps - 1):
        sim.step()
    dt = (time.perf_counter() - t0) / (steps - 1)
    sim.close()
    return dt, waited[0] / (steps - 1)


def bench_vision_processes(quick: bool = False) -> list[dict]:
    """Per-agent processes against one process on vision-heavy runs (the same ticks of the same
    seed, in alternation, best of each), and Amdahl's law from the measured serial share.

    Serial share s = the coordinator's own time per tick on processes (tick time minus the time
    it waits for the agents in ``collect``) over the inprocess tick time; speedup on n cores
    1 / (s + (1 - s) / n)."""
    rows = []
    cores = os.cpu_count() or 1
    for name, (over, steps) in VISION_HEAVY.items():
        if quick and name != "data_association_images":  # --quick: the one rendered scenario that starts fast
            continue
        steps = max(4, steps // 3) if quick else steps
        best = {"inprocess": (math.inf, 0.0), "processes": (math.inf, 0.0)}
        for _ in range(1 if quick else 2):
            for ex in best:
                dt, wait = _window(name, ex, over, steps)
                if dt < best[ex][0]:
                    best[ex] = (dt, wait)
        t_in, (t_pr, wait) = best["inprocess"][0], best["processes"]
        serial = min(1.0, max(0.0, (t_pr - wait) / t_in))
        amdahl = {n: 1.0 / (serial + (1.0 - serial) / n) for n in (2, 4, 8)}
        rows.append({"scenario": name, "ticks": steps, "inprocess ms/tick": 1e3 * t_in, "processes ms/tick": 1e3 * t_pr,
                     "speedup": t_in / t_pr, "goal": ">= 1.7 (vision-heavy, 2 cores)" if name != "epipole_consensus" else "-",
                     "serial share": serial,
                     "Amdahl 2/4/8 cores": " / ".join(f"{v:.2f}" for v in amdahl.values()), "cores here": cores})
    return rows


def _landmark_views() -> tuple[np.ndarray, np.ndarray]:
    """The landmark descriptors of the two robots of epipole_consensus (at its start) that share
    the most landmarks (float32, D = 32)."""
    from swarm import config
    from swarm.runtime.tick import Simulation

    sim = Simulation(config.load("epipole_consensus", ["metrics=[]", "goal={}"]))
    sim.reset()
    obs, truths = sim.sensing.observe(sim.world, sim.sensing_rng)
    sim.close()
    ids = [set(t["camera"]["ids"].tolist()) for t in truths]
    i, j = max(((i, j) for i in range(len(ids)) for j in range(i + 1, len(ids))), key=lambda p: len(ids[p[0]] & ids[p[1]]))
    return np.asarray(obs[i]["camera"].desc, np.float32), np.asarray(obs[j]["camera"].desc, np.float32)


def _vision_scene():
    """The vision test scene (tests/agents/vision/vision_scenes.py): K, image size, its first camera, planes."""
    from agents.vision.camera_geometry import intrinsics, look_at
    from swarm.sensing.render import box_solid, floor_plane, wall_plane

    planes = [floor_plane(seed=1), wall_plane((-5, 4), (5, 4), 3.0, seed=2)] + box_solid((1.0, 1.5, 0.4), (0.8, 0.8, 0.8), seed=3)
    T = look_at(np.array([0.0, -2.5, 1.4]), np.array([0.2, 4.0, 1.2]))
    return intrinsics(500.0, 500.0, 319.5, 239.5), (640, 480), T, planes


def bench_matcher(quick: bool = False) -> list[dict]:
    import cv2

    from agents.vision.features import detect_and_describe, match_descriptors
    from swarm.sensing.render import render

    a, b = _landmark_views()
    K, size, T, planes = _vision_scene()
    T2 = T.copy()
    T2[:3, 3] += [0.6, 0.3, 0.1]
    im1, im2 = render(K, size, T, planes), render(K, size, T2, planes)
    sift = [detect_and_describe(im, "sift", 800) for im in (im1, im2)]
    orb = [detect_and_describe(im, "orb", 800) for im in (im1, im2)]
    cases = [
        ("landmarks: epipole consensus", a, b, dict(mutual=True, max_distance=0.6), cv2.NORM_L2),
        ("landmarks: planar target", a, b, dict(mutual=True, ratio=0.8, ratio_floor=1e-12), cv2.NORM_L2),
        ("landmarks: association", a, b, dict(mutual=True, ratio=0.9, ratio_both=True, max_distance=0.7), cv2.NORM_L2),
        ("SIFT cross-check", sift[0].descriptors, sift[1].descriptors, dict(mutual=True), cv2.NORM_L2),
        ("ORB cross-check (Hamming)", orb[0].descriptors, orb[1].descriptors, dict(mutual=True, metric=cv2.NORM_HAMMING), cv2.NORM_HAMMING),
    ]
    rows = []
    for name, d1, d2, opts, norm in cases:
        bf = cv2.BFMatcher(norm)
        ours, bare = _compare(lambda: match_descriptors(d1, d2, **opts), lambda: bf.knnMatch(d1, d2, k=2),
                              seconds=2.0 if quick else 8.0, rounds=4 if quick else 8)
        rows.append({"descriptors": name, "sizes": f"{len(d1)} x {len(d2)} x {d1.shape[1]}",
                     "matches": len(match_descriptors(d1, d2, **opts)), "ours us": 1e6 / ours,
                     "knnMatch us": 1e6 / bare, "ours/knnMatch": bare / ours, "goal": "<= 1.2"})
    return rows


def bench_render(quick: bool = False) -> list[dict]:
    import cv2

    from swarm.sensing import render as R

    K, (w, h), T, planes = _vision_scene()
    R_cw, t_cw = T[:3, :3].T, -T[:3, :3].T @ T[:3, 3]
    full, windowed = [], []
    for p in planes:  # the planes the camera sees, with their level-0 homography and image window
        eu, ev, p0 = R_cw @ p.edge_u, R_cw @ p.edge_v, R_cw @ p.corner + t_cw
        found = R._plane_window(K, eu, ev, p0, (0.0, 0.0), 0.05, w, h)
        if found is None:
            continue
        (rs, cs), _ = found
        G = R._plane_homography(K, eu, ev, p0, p.texture.shape)
        full.append((p.texture, G))
        windowed.append((p.texture, np.array([[1.0, 0, -cs.start], [0, 1.0, -rs.start], [0, 0, 1]]) @ G, (rs, cs)))

    def bare_full() -> None:
        img = np.zeros((h, w, 3), np.uint8)
        for tex, G in full:
            cv2.warpPerspective(tex, G, (w, h), dst=img, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_TRANSPARENT)

    def bare_windowed() -> None:
        img = np.zeros((h, w, 3), np.uint8)
        for tex, G, (rs, cs) in windowed:
            sub = img[rs, cs]
            cv2.warpPerspective(tex, G, (sub.shape[1], sub.shape[0]), dst=sub, flags=cv2.INTER_LINEAR,
                                borderMode=cv2.BORDER_TRANSPARENT)

    ours, a, b = _compare(lambda: R.render(K, (w, h), T, planes), bare_full, bare_windowed,
                          seconds=3.0 if quick else 12.0, rounds=4 if quick else 8)
    return [{"scene": f"vision test scene, {len(planes)} planes, {len(full)} in view, {w}x{h}",
             "ours ms": 1e3 / ours, "bare full-frame ms": 1e3 / a, "bare windowed ms": 1e3 / b,
             "ours/full-frame": a / ours, "ours/windowed": b / ours, "goal": "<= 2"}]


BENCHMARKS: dict[str, Callable[[bool], list[dict]]] = {
    "transports": bench_transports,
    "ray_scaling": bench_ray_scaling,
    "env_vs_mpe": bench_env_vs_mpe,
    "tick_processes": bench_tick_processes,
    "processes_startup": bench_processes_startup,
    "world_sensing": bench_world_sensing,
    "inprocess_vs_mpe": bench_inprocess_vs_mpe,
    "scale": bench_scale,
    "matcher": bench_matcher,
    "render": bench_render,
    "vision_processes": bench_vision_processes,
}


# Typical seconds of each benchmark on a loaded 2-core machine, (with --quick, without): the
# estimate printed before it starts (measured with `swarm bench --quick`; the full times follow
# from each benchmark's measuring time, 4x that of --quick, plus its set-up).
SECONDS: dict[str, tuple[float, float]] = {
    "transports": (25, 60),
    "ray_scaling": (90, 240),
    "env_vs_mpe": (3, 8),
    "tick_processes": (25, 80),
    "processes_startup": (5, 20),
    "world_sensing": (10, 35),
    "inprocess_vs_mpe": (3, 8),
    "matcher": (20, 85),
    "render": (10, 40),
    "vision_processes": (15, 150),
    "scale": (90, 270),
}


def default_names() -> list[str]:
    """What a bare ``swarm bench`` runs: every benchmark but ray_scaling (it needs Ray and a
    loopback-only namespace) and scale (4-5 minutes: ``swarm bench --only scale``)."""
    return [n for n in BENCHMARKS if n not in ("ray_scaling", "scale")]


def unknown_benchmark(name: str) -> str | None:
    """The one-line error for a benchmark name that is not in BENCHMARKS (with the closest name),
    or None for a known one."""
    if name in BENCHMARKS:
        return None
    from swarm.config import did_you_mean

    return f"unknown benchmark {name!r}{did_you_mean(name, BENCHMARKS)} (known: {', '.join(BENCHMARKS)})"


def estimate_s(name: str, quick: bool) -> float | None:
    """The typical seconds of benchmark ``name`` (None: not known)."""
    typical = SECONDS.get(name)
    return None if typical is None else typical[0 if quick else 1]


def duration(seconds: float | None) -> str:
    """ "about 25 s", "about 2.5 min"; "time unknown" for None."""
    if seconds is None:
        return "time unknown"
    return f"about {seconds:.0f} s" if seconds < 90 else f"about {seconds / 60:.1f} min"


def format_rows(rows: list[dict]) -> str:
    if not rows:
        return "(no rows)"
    keys = list(dict.fromkeys(k for r in rows for k in r))
    cells = [[k for k in keys]] + [[(f"{r[k]:.3g}" if isinstance(r.get(k), float) else str(r.get(k, ""))) for k in keys] for r in rows]
    w = [max(len(c[i]) for c in cells) for i in range(len(keys))]
    return "\n".join("  ".join(c[i].rjust(w[i]) for i in range(len(keys))) for c in cells)


def run_benchmarks(names: list[str], quick: bool = False, progress: TextIO | None = None) -> dict[str, list[dict]]:
    """Run the benchmarks ``names`` in order; their tables go to stdout, and to ``progress``
    (default stderr) one line before each starts, with its estimated time, and one when it is
    done, with the time it took."""
    from swarm.report import plural

    progress = progress if progress is not None else sys.stderr
    known = [e for e in (estimate_s(n, quick) for n in names) if e is not None]
    mode = " --quick" if quick else ""
    print(f"swarm bench{mode}: {plural(len(names), 'benchmark')}, {duration(sum(known) if known else None)} in all",
          file=progress, flush=True)
    out = {}
    t_all = time.perf_counter()
    for i, name in enumerate(names, 1):
        print(f"[{i}/{len(names)}] {name}: {duration(estimate_s(name, quick))} ...", file=progress, flush=True)
        t0 = time.perf_counter()
        rows = BENCHMARKS[name](quick)
        took = time.perf_counter() - t0
        print(f"== {name} ({took:.1f} s)", flush=True)
        print(format_rows(rows), flush=True)
        print(f"[{i}/{len(names)}] {name}: done in {took:.1f} s", file=progress, flush=True)
        out[name] = rows
    print(f"swarm bench{mode}: done in {time.perf_counter() - t_all:.1f} s", file=progress, flush=True)
    return out
