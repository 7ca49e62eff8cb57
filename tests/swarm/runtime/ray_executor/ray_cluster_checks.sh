#!/bin/sh
# Run by test_ray_cluster.py inside a loopback-only network namespace (`unshare -n`): the README's
# cluster steps on current Ray (a token, a head node, a second node), then one scenario on that
# cluster and in process. Prints "same" when the run logs hold the same bits.
set -e
ip link set lo up
OUT="$1"
PORT=6391
export HOME="$OUT/home" RAY_USAGE_STATS_ENABLED=0
mkdir -p "$HOME"
cleanup() { ray stop --force >/dev/null 2>&1 || true; }
trap cleanup EXIT
ray get-auth-token --generate >/dev/null
ray start --head --node-ip-address 127.0.0.1 --port $PORT --num-cpus 1 --include-dashboard false --disable-usage-stats >/dev/null 2>&1
ray start --address 127.0.0.1:$PORT --node-ip-address 127.0.0.1 --num-cpus 1 >/dev/null 2>&1
swarm run heading_consensus --executor ray --address 127.0.0.1:$PORT --steps 20 --quiet --out "$OUT/ray" >/dev/null
swarm run heading_consensus --steps 20 --quiet --out "$OUT/inprocess" >/dev/null
python - "$OUT" <<'PY'
import sys
from swarm.runtime.runlog import load_run
a, b = load_run(sys.argv[1] + "/ray"), load_run(sys.argv[1] + "/inprocess")
keys = [k for k in a.arrays if k.startswith(("state_", "action_", "edges"))]
print("same" if keys and all(a[k].tobytes() == b[k].tobytes() for k in keys) else "different")
PY
