"""Vision tests: make the synthetic-camera helpers (vision_synth.py) importable.

Hypothesis settings are applied per test (vision_synth.PROPERTY), not as a global profile, so
other folders' tests keep their own settings."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
