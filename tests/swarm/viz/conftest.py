"""Fixtures of this folder; they live in viz_support.py, which the tests import by that
unique name (every folder has a conftest module, and the name "conftest" clashes across them)."""

from viz_support import *  # noqa: F401,F403
