"""Stereo leader/follower tests: make the shared helpers (stereo_world.py) importable."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
