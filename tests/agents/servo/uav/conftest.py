"""UAV tests (seed 001): make the paper-frame closed loop (uav_closed_loop.py) importable."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
