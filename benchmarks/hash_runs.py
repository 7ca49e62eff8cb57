"""Hash the trajectories of every shipped scenario: proof that a change did not change results.

For each scenario it runs ``--steps`` ticks in process (fewer if the scenario is shorter) and
hashes, per tick, every group's state and action arrays and every agent's logged ``info`` values,
with sha256 over their raw bytes. Run it on two trees and compare the lines::

    python benchmarks/hash_runs.py --steps 40 > before.txt      # in the old tree
    python benchmarks/hash_runs.py --steps 40 > after.txt       # in the new tree
    diff before.txt after.txt

``--only a,b`` restricts the scenarios; ``--set key=value`` applies to each of them.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import time

import numpy as np


def trajectory_hash(name: str, steps: int, overrides: tuple[str, ...] = ()) -> tuple[str, str, int]:
    """(hash of states + actions, hash of the info values, ticks run) of one scenario."""
    import swarm
    from swarm.runtime import Simulation

    sc = swarm.load(name, [*overrides])
    n = min(steps, sc.sim.steps)
    sim = Simulation(sc)
    sim.reset()
    traj, info = hashlib.sha256(), hashlib.sha256()
    try:
        for _ in range(n):
            r = sim.step()
            for x in r.world.states:
                traj.update(np.ascontiguousarray(x, dtype=float).tobytes())
            for a in r.actions:
                traj.update(np.ascontiguousarray(a, dtype=float).tobytes())
            for d in r.decisions:
                if d is None:
                    continue
                for key in sorted(d.info):
                    info.update(key.encode())
                    info.update(np.ascontiguousarray(np.asarray(d.info[key], dtype=float)).tobytes())
    finally:
        sim.close("completed")
    return traj.hexdigest()[:16], info.hexdigest()[:16], n


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=40, help="ticks per scenario (default 40)")
    ap.add_argument("--only", default="", help="comma-separated scenario names (default: all shipped)")
    ap.add_argument("--set", action="append", default=[], help="override applied to every scenario")
    args = ap.parse_args(argv)
    from swarm.registry import scenario_files

    names = [n for n in args.only.split(",") if n] or sorted(scenario_files())
    for name in names:
        t0 = time.perf_counter()
        traj, info, n = trajectory_hash(name, args.steps, tuple(args.set))
        print(f"{name:28s} steps={n:4d} traj={traj} info={info}", flush=True)
        print(f"  {name}: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
