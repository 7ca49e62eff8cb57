"""Shared fixtures, and tests/support on sys.path: the helpers more than one folder imports by name
(swarm_factories, loopback, proc_tree and the test behaviours; conftest names clash across folders).

The test folders mirror the packages (tests/agents/servo tests agents/servo, and so on). tests/
itself is never put on a child process's PYTHONPATH: its folders agents/, swarm/ and comms/ would
there shadow the installed packages as namespace packages.
"""

from __future__ import annotations

import copy
import sys
from pathlib import Path

import pytest
from hypothesis import settings

SUPPORT = Path(__file__).resolve().parent / "support"
sys.path.insert(0, str(SUPPORT))

from swarm_factories import consensus_raw  # noqa: E402

# Property tests draw the same examples on every run (derived from each test's name), so CI is
# reproducible; a failure found while developing stays found.
settings.register_profile("swarm", derandomize=True, print_blob=True)
settings.load_profile("swarm")

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def tiny_raw():
    return copy.deepcopy(consensus_raw())
