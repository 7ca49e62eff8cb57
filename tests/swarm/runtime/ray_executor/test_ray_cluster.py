"""The README's Ray cluster steps, as they work on current Ray (token authentication), with a
head and a second node on this machine, kept to loopback by a network namespace of its own."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from loopback import require_loopback_ray

HERE = Path(__file__).resolve().parent


@pytest.mark.slow
def test_a_two_node_cluster_runs_a_scenario_bit_identical_to_inprocess(tmp_path):
    require_loopback_ray()
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"  # this venv's ray and swarm
    r = subprocess.run(["unshare", "-n", "sh", str(HERE / "ray_cluster_checks.sh"), str(tmp_path)],
                       capture_output=True, text=True, env=env, timeout=110)
    assert r.returncode == 0, r.stderr[-3000:]
    assert r.stdout.strip().splitlines()[-1] == "same"
