"""Fingerprints of shipped scenarios' trajectories for several source trees in one command: the
sha256 of each run log's state (and action) arrays after a few dozen steps, per scenario, with
"same" / "CHANGED" between the trees (a change that should not change results shows the same
hashes; one that does shows which scenarios moved).

    git worktree add /tmp/base <commit>
    python benchmarks/hash_trees.py /tmp/base . --steps 40            # every shipped scenario
    python benchmarks/hash_trees.py . --steps 40 --only epipole_consensus ibvs

Each tree runs in its own fresh process with the tree first on PYTHONPATH (checked: the child
reports the tree it imported). A run is the scenario as shipped (its seed, executor inprocess),
``--steps`` ticks, logged by the same RunLog as ``swarm run``; the hash covers every
``state_<group>`` array (bytes, shape and dtype) of load_run, and a second one the ``action_``
arrays. A scenario that fails prints its error instead of a hash.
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


def _digest(arrays: dict, prefix: str) -> str:
    h = hashlib.sha256()
    for key in sorted(k for k in arrays if k.startswith(prefix)):
        a = arrays[key]
        h.update(f"{key}{a.shape}{a.dtype.str}".encode())
        h.update(a.tobytes())
    return h.hexdigest()[:16]


def child(names: list[str], steps: int) -> None:
    """Run each scenario of the tree this process imports and print one JSON line each."""
    import swarm
    from swarm import config
    from swarm.runtime.runlog import RunLog, load_run
    from swarm.runtime.tick import Simulation

    print(f"measuring {os.path.dirname(os.path.dirname(swarm.__file__))}", file=sys.stderr)
    for name in names:
        row: dict = {"scenario": name}
        t0 = time.perf_counter()
        try:
            sc = config.load(name, [f"sim.steps={steps}", "sim.executor=inprocess"])
            with tempfile.TemporaryDirectory() as d:
                log = RunLog(Path(d) / "run", sc.record.every, sc.record.flush_every, sc.record.info)
                Simulation(sc, observers=[log]).run()
                run = load_run(Path(d) / "run")
            row["states"] = _digest(run.arrays, "state_")
            row["actions"] = _digest(run.arrays, "action_")
            row["steps"] = int(len(run["k"]))
        except Exception as e:  # noqa: BLE001 - report and go on with the next scenario
            row["error"] = f"{type(e).__name__}: {e}".splitlines()[0][:120]
        row["seconds"] = round(time.perf_counter() - t0, 1)
        print(json.dumps(row), flush=True)


def shipped(tree: str) -> list[str]:
    return sorted(p.stem for p in (Path(tree) / "scenarios").glob("*.yaml"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trees", nargs="+", help="source trees (a git worktree of the baseline, and .)")
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--only", nargs="*", help="scenario names (default: every shipped scenario of the first tree)")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.only, args.steps)
        return
    trees = [os.path.abspath(t) for t in args.trees]
    names = args.only or shipped(trees[0])
    table: dict[str, dict[str, dict]] = {n: {} for n in names}
    for t in trees:
        env = {**os.environ, "PYTHONPATH": t}
        out = subprocess.run([sys.executable, os.path.abspath(__file__), "--child", "--steps", str(args.steps),
                              "--only", *names, "--", t], capture_output=True, text=True, cwd=t, env=env)
        measured = [ln for ln in out.stderr.splitlines() if ln.startswith("measuring ")]
        if measured != [f"measuring {t}"]:
            sys.exit(f"hash_trees: the run for {t} imported {measured or 'nothing it reported'}:\n{out.stderr[-2000:]}")
        for line in out.stdout.splitlines():
            row = json.loads(line)
            table[row["scenario"]][t] = row
    for n in names:
        cells = []
        for t in trees:
            r = table[n].get(t, {"error": "no result"})
            cells.append(r.get("error") or f"{r['states']} {r['actions']} ({r['seconds']} s)")
        same = len(trees) > 1 and all("states" in table[n].get(t, {}) for t in trees) and \
            len({(table[n][t]["states"], table[n][t]["actions"]) for t in trees}) == 1
        flag = "" if len(trees) == 1 else ("same" if same else "CHANGED")
        print(f"{n:28s} {flag:8s} " + " | ".join(cells), flush=True)


if __name__ == "__main__":
    main()
