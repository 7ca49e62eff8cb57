"""No dead imports, unused locals or undefined names anywhere in the project (ruff's pyflakes rules,
configured in pyproject.toml)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_ruff_finds_nothing():
    r = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", "agents", "comms", "swarm", "scenarios",
                        "tests", "benchmarks", "examples"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-1000:]


def test_ruff_sees_an_unused_import(tmp_path):
    (tmp_path / "bad.py").write_text("import os\n")
    r = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", "--config", str(ROOT / "pyproject.toml"),
                        str(tmp_path / "bad.py")], capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and "F401" in r.stdout
