"""The ray executor on a local Ray, kept to loopback in a network namespace of its own.

Ray listens on every interface by default; the checks run under ``unshare -n`` (a new network
namespace whose only interface is loopback), so nothing of Ray's is reachable from outside.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from loopback import run_in_loopback

HERE = Path(__file__).resolve().parent





@pytest.mark.slow
def test_ray_matches_inprocess_to_the_bit_and_reports_a_dead_actor_by_agent():
    result = run_in_loopback(HERE / "ray_checks.py")
    assert result["same"] and result["steps"] == 26
    assert result["composed_same"]  # a composed behaviour gives the same bits on ray as in process
    assert "agent robot_1 failed at step 3" in result["failure"] and "actor" in result["failure"]


def test_without_ray_the_cli_says_how_to_install(monkeypatch, capsys):
    import builtins

    from swarm.cli import main

    real = builtins.__import__

    def no_ray(name, *a, **k):
        if name == "ray" or name.startswith("ray."):
            raise ImportError("No module named 'ray'")
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_ray)
    assert main(["run", "--executor", "ray", "--steps", "2", "--quiet"]) == 2
    assert "pip install -e '.[ray]' in a checkout" in capsys.readouterr().err
