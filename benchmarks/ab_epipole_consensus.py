"""A/B of the whole epipole_consensus tick between two source trees (two commits): seconds per
tick (wall and CPU) of the shipped scenario (8 robots, inprocess, landmark features) run as
``swarm run`` runs it (run log written), each tree in fresh processes, in alternation.

    git worktree add /tmp/base_speed 8b8b69e
    python benchmarks/ab_epipole_consensus.py /tmp/base_speed . --rounds 3            # 300 steps
    python benchmarks/ab_epipole_consensus.py /tmp/base_speed . --steps 60 --rounds 5

Each round runs both trees once (the order alternates from round to round); a run times every
tick after a 3-tick warm-up and reports its mean wall and CPU seconds per tick, and the final
heading spread (deg) with the trajectory's sha256 (so the two trees' outcomes can be compared).
The machine's speed swings (a shared VM): compare the best and the median over rounds, and the
ratio within each round.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def child(steps: int, overrides: list[str]) -> None:
    """Run the scenario in the tree this process imports (the caller puts it first on sys.path)."""
    import numpy as np

    import swarm
    from swarm import config
    from swarm.metrics.core import circular_spread
    from swarm.runtime.runlog import RunLog, load_run
    from swarm.runtime.tick import Simulation

    print(f"measuring {os.path.dirname(os.path.dirname(swarm.__file__))}", file=sys.stderr)
    sc = config.load("epipole_consensus", [f"sim.steps={steps}", *overrides])
    with tempfile.TemporaryDirectory() as d:
        log = RunLog(Path(d) / "run", sc.record.every, sc.record.flush_every, sc.record.info)
        sim = Simulation(sc, observers=[log])
        sim.reset()
        warm = min(3, steps - 1)
        for _ in range(warm):
            sim.step()
        c0, t0 = time.process_time(), time.perf_counter()
        for _ in range(steps - warm):
            r = sim.step()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        sim.close("completed")
        run = load_run(Path(d) / "run")
        h = hashlib.sha256(b"".join(run.arrays[k].tobytes() for k in sorted(run.arrays) if k.startswith("state_")))
    spread = float(np.degrees(circular_spread(r.world.states[0][:, 2])))
    print(json.dumps({"wall": wall / (steps - warm), "cpu": cpu / (steps - warm), "spread": spread,
                      "states": h.hexdigest()[:16]}))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trees", nargs=2, help="two source trees: the baseline (A) and the new one (B)")
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--set", action="append", default=[], help="scenario override (key=value), for both trees")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.steps, args.set)
        return
    trees = [os.path.abspath(t) for t in args.trees]
    results: dict[str, list[dict]] = {t: [] for t in trees}
    for k in range(args.rounds):
        for t in trees if k % 2 == 0 else trees[::-1]:
            env = {**os.environ, "PYTHONPATH": t}
            cmd = [sys.executable, os.path.abspath(__file__), "--child", "--steps", str(args.steps),
                   *[f"--set={s}" for s in args.set], t, t]
            out = subprocess.run(cmd, capture_output=True, text=True, cwd=t, env=env)
            measured = [ln for ln in out.stderr.splitlines() if ln.startswith("measuring ")]
            if out.returncode != 0 or measured != [f"measuring {t}"]:
                sys.exit(f"ab_epipole_consensus: the run for {t} failed or imported {measured}:\n{out.stderr[-3000:]}")
            results[t].append(json.loads(out.stdout.strip().splitlines()[-1]))
        a, b = (results[t][-1] for t in trees)
        print(f"round {k + 1}: A {a['wall'] * 1e3:.1f} ms/tick (CPU {a['cpu'] * 1e3:.1f}), "
              f"B {b['wall'] * 1e3:.1f} ms/tick (CPU {b['cpu'] * 1e3:.1f}): A/B wall {a['wall'] / b['wall']:.1f}x, "
              f"CPU {a['cpu'] / b['cpu']:.1f}x", flush=True)
    print()
    for name, t in zip("AB", trees):
        walls = sorted(r["wall"] * 1e3 for r in results[t])
        cpus = sorted(r["cpu"] * 1e3 for r in results[t])
        last = results[t][-1]
        print(f"{name} {t}: ms/tick wall best {walls[0]:.1f}, median {walls[len(walls) // 2]:.1f}, worst {walls[-1]:.1f}; "
              f"CPU best {cpus[0]:.1f}, median {cpus[len(cpus) // 2]:.1f}; final heading spread {last['spread']:.3g} deg, "
              f"states {last['states']}")
    ra = [a["wall"] / b["wall"] for a, b in zip(*(results[t] for t in trees))]
    rc = [a["cpu"] / b["cpu"] for a, b in zip(*(results[t] for t in trees))]
    print(f"speed-up A/B per round: wall {', '.join(f'{x:.1f}' for x in ra)}; CPU {', '.join(f'{x:.1f}' for x in rc)}")


if __name__ == "__main__":
    main()
