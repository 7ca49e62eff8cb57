"""Formation tests: small flying-camera scenarios built in code (formation_case.py)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
