"""A/B of the processes executor between two source trees (two commits): heading_consensus ticks/s
and CPU us per tick (coordinator + agent processes), each tree in fresh processes, in alternation.

    git worktree add /tmp/base <commit>
    python benchmarks/ab_processes.py /tmp/base . --n 8 --rounds 3

Each round runs both trees once; a run warms up 200 ticks, then takes the best of 3 timed spans.
The machine's speed swings (a shared VM), so compare the best and the median over rounds.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time


def _cpu_seconds(pids: list[int]) -> float:
    total = 0
    for p in pids:
        with open(f"/proc/{p}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        total += int(fields[11]) + int(fields[12])  # utime + stime of the agent process
    return total / os.sysconf("SC_CLK_TCK")


def child(n: int) -> None:
    """Measure the tree this process imports from (the caller puts it first on sys.path)."""
    import swarm
    from swarm.bench import _consensus

    print(f"measuring {os.path.dirname(os.path.dirname(swarm.__file__))}", file=sys.stderr)

    sim = _consensus(n, "processes")
    for _ in range(200):
        sim.step()
    pids = [p.pid for p in sim.executor.procs]
    best_rate, best_cpu = 0.0, float("inf")
    reps = 3000 if n <= 8 else 800
    for _ in range(3):
        c0, s0, t0 = _cpu_seconds(pids), os.times(), time.perf_counter()
        for _ in range(reps):
            sim.step()
        t, s1, c1 = time.perf_counter() - t0, os.times(), _cpu_seconds(pids)
        cpu = ((s1.user - s0.user) + (s1.system - s0.system) + c1 - c0) / reps * 1e6
        best_rate, best_cpu = max(best_rate, reps / t), min(best_cpu, cpu)
    sim.close()
    print(json.dumps({"rate": best_rate, "cpu": best_cpu}))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trees", nargs=2, help="two source trees (e.g. a git worktree of the baseline, and .)")
    ap.add_argument("--n", type=int, default=8, help="agents (default 8)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.n)
        return
    trees = [os.path.abspath(t) for t in args.trees]
    results: dict[str, list[dict]] = {t: [] for t in trees}
    for _ in range(args.rounds):
        for t in trees:
            env = {**os.environ, "PYTHONPATH": t}  # the tree's packages before the installed ones
            out = subprocess.run([sys.executable, os.path.abspath(__file__), "--child", "--n", str(args.n), t, t],
                                 capture_output=True, text=True, cwd=t, env=env, check=True)
            measured = [ln for ln in out.stderr.splitlines() if ln.startswith("measuring ")]
            if measured != [f"measuring {t}"]:
                sys.exit(f"ab_processes: the run for {t} imported {measured or 'nothing it reported'}")
            results[t].append(json.loads(out.stdout.strip().splitlines()[-1]))
    for t in trees:
        rates = sorted(r["rate"] for r in results[t])
        cpus = sorted(r["cpu"] for r in results[t])
        print(f"{t}: ticks/s best {rates[-1]:.0f}, median {rates[len(rates) // 2]:.0f}; "
              f"CPU us/tick min {cpus[0]:.0f}, median {cpus[len(cpus) // 2]:.0f}")


if __name__ == "__main__":
    main()
