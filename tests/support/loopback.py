"""Ray in a loopback-only network namespace for the tests (Ray binds beyond loopback): the one
place that checks ``unshare -n`` and runs a Python check script there (imported by name: tests/support
is on sys.path)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

SUPPORT = Path(__file__).resolve().parent


def require_loopback_ray() -> None:
    """Skip the calling test unless Ray is installed and ``unshare -n`` and ``ip`` work here."""
    pytest.importorskip("ray", reason="the ray extra is not installed (pip install -e '.[ray]')")
    ok = shutil.which("unshare") is not None and shutil.which("ip") is not None
    if not ok or subprocess.run(["unshare", "-n", "true"], capture_output=True).returncode != 0:
        pytest.skip("needs `unshare -n` and `ip` to keep Ray on loopback")


def run_in_loopback(script: Path, *args: str, path: tuple[Path, ...] = (), timeout: float = 600) -> dict:
    """Run ``python script args`` in a new network namespace with only loopback up (tests/support
    and ``path`` on PYTHONPATH) and return the JSON of its last stdout line; the test fails with the
    script's stderr when it exits non-zero."""
    require_loopback_ray()
    env = dict(os.environ, RAY_USAGE_STATS_ENABLED="0")
    env["PYTHONPATH"] = os.pathsep.join([str(SUPPORT), *map(str, path), env.get("PYTHONPATH", "")])
    cmd = f"ip link set lo up && exec {sys.executable} {script} {' '.join(args)}"
    r = subprocess.run(["unshare", "-n", "sh", "-c", cmd], capture_output=True, text=True, env=env, timeout=timeout)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.strip().splitlines()[-1])
