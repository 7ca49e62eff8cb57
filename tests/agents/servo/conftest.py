"""Servo-law tests: make the helpers (servo_run.py, servo_synth.py) importable."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: longer than ~60 s on a loaded machine (deselect with -m 'not slow')")


from servo_fixtures import *  # noqa: E402,F401,F403 - the runner fixtures of the FoV, visual-memory and 6-dof tests
