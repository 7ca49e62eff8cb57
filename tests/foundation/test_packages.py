"""The packages resolve inside this project, and discovery finds everything in the folders."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

import agents
import comms
import scenarios
import swarm
from swarm import config
from swarm.registry import IMPORT_ERRORS, behaviours, plugin_modules, scenario_files

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("mod", [agents, comms, swarm, scenarios])
def test_imports_resolve_inside_project(mod):
    assert Path(mod.__file__).resolve().is_relative_to(ROOT), mod.__file__


def test_every_module_under_agents_imports_and_every_behaviour_is_registered():
    found = behaviours()
    plugin_modules()
    assert not IMPORT_ERRORS, IMPORT_ERRORS
    # Every class in agents/ that subclasses Behaviour and sets `name` must be in the registry.
    declared = set()
    for path in (ROOT / "agents").rglob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ClassDef):
                for stmt in node.body:
                    if (isinstance(stmt, ast.Assign) and any(getattr(t, "id", "") == "name" for t in stmt.targets)
                            and isinstance(stmt.value, ast.Constant) and isinstance(stmt.value.value, str)
                            and any(word in ast.unparse(b) for b in node.bases for word in ("Behaviour", "Composite"))):
                        declared.add(stmt.value.value)
    assert declared <= set(found), declared - set(found)
    assert "heading_consensus" in found


def test_every_scenario_file_is_found_validates_and_is_named_after_its_file():
    files = scenario_files()
    on_disk = {p.stem for p in (ROOT / "scenarios").glob("*.yaml")}
    assert set(files) == on_disk
    for name, path in files.items():
        sc = config.load(str(path))
        assert sc.name == name, f"{path}: name {sc.name!r} differs from the file name"


def test_packages_listed_in_pyproject_cover_every_package_folder():
    import tomllib

    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    folders = set()
    for top in ("swarm", "agents", "comms", "scenarios"):
        for init in (ROOT / top).rglob("__init__.py"):
            folders.add(".".join(init.parent.relative_to(ROOT).parts))
    assert folders <= listed, f"add to pyproject.toml packages: {sorted(folders - listed)}"


def _imports(path: Path) -> set[str]:
    """Every module a file imports, at any depth (functions included)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
    return out


@pytest.mark.parametrize("package", ["agents", "comms"])
def test_behaviours_and_comms_know_nothing_of_the_framework(package):
    """DESIGN.md: nothing under agents/ or comms/ imports swarm; comms imports no agents either."""
    banned = ("swarm",) if package == "agents" else ("swarm", "agents")
    bad = {str(p.relative_to(ROOT)): sorted(m for m in _imports(p) if m.split(".")[0] in banned)
           for p in (ROOT / package).rglob("*.py")}
    assert not {k: v for k, v in bad.items() if v}
