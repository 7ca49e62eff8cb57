"""The packages resolve inside this project, and discovery finds everything in the folders."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import agents
import comms
import scenarios
import swarm
from swarm import config
from swarm.registry import IMPORT_ERRORS, behaviours, plugin_modules, scenario_files

ROOT = Path(__file__).resolve().parents[1]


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


# --- docs/map.md: the newcomer's map, checked against the imports -------------------------------

MAP = ROOT / "docs" / "map.md"


def _map_block() -> tuple[dict[str, str], dict[str, set[str]]]:
    """The ```layers block of docs/map.md: ``unit = modules...`` lines (a module or a package with
    everything below it) and ``unit -> units...`` lines (what it may import; ``-``: nothing)."""
    text = MAP.read_text()
    block = text.split("```layers\n", 1)[1].split("```", 1)[0]
    members, allowed = {}, {}
    for line in block.splitlines():
        line = line.split("#", 1)[0].strip()
        if "->" in line:
            unit, deps = (s.strip() for s in line.split("->", 1))
            allowed[unit] = set() if deps == "-" else {d.strip() for d in deps.split(",")}
        elif "=" in line:
            unit, mods = (s.strip() for s in line.split("=", 1))
            members.update({m: unit for m in mods.split()})
    return members, allowed


def _unit(members: dict[str, str], module: str) -> str | None:
    """The map's unit of ``module``: its longest listed prefix (the bare names ``agents`` and
    ``swarm`` stand for their own __init__ only, not for everything below them)."""
    parts = module.split(".")
    for i in range(len(parts), 0, -1):
        p = ".".join(parts[:i])
        if p in members and (i == len(parts) or p not in ("agents", "swarm")):
            return members[p]
    return None


def _module_imports(path: Path) -> set[str]:
    """Modules imported by a file, at any depth, outside ``if TYPE_CHECKING:``; ``from pkg import
    mod`` counts as ``pkg.mod`` when mod is a module of this project."""
    out: set[str] = set()

    def visit(node: ast.AST) -> None:
        for ch in ast.iter_child_nodes(node):
            if isinstance(ch, ast.If) and ast.unparse(ch.test) in ("TYPE_CHECKING", "typing.TYPE_CHECKING"):
                for c in ch.orelse:
                    visit(c)
                continue
            if isinstance(ch, ast.Import):
                out.update(a.name for a in ch.names)
            elif isinstance(ch, ast.ImportFrom) and ch.module and ch.level == 0:
                for a in ch.names:
                    sub = f"{ch.module}.{a.name}"
                    is_module = (ROOT / Path(*sub.split("."))).with_suffix(".py").exists() or (ROOT / Path(*sub.split("."))).is_dir()
                    out.add(sub if is_module else ch.module)
            visit(ch)

    visit(ast.parse(path.read_text()))
    return out


def _unit_edges(members: dict[str, str]) -> tuple[dict[str, set[str]], list[str]]:
    """Unit -> units it imports (edge examples kept for the message), and the modules in no unit."""
    edges: dict[str, set[str]] = {}
    orphans = []
    for top in ("agents", "comms", "swarm", "scenarios"):
        for f in sorted((ROOT / top).rglob("*.py")):
            parts = f.relative_to(ROOT).with_suffix("").parts
            mod = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            u = _unit(members, mod)
            if u is None:
                orphans.append(mod)
                continue
            for m in _module_imports(f):
                if m == top:  # `import swarm` inside swarm/ (e.g. for swarm.__file__): already imported
                    continue
                v = _unit(members, m)
                if v is not None and v != u:
                    edges.setdefault(u, set()).add(v)
    return edges, orphans


def test_the_map_puts_every_module_in_a_unit_and_lists_every_unit():
    members, allowed = _map_block()
    _, orphans = _unit_edges(members)
    assert not orphans, f"docs/map.md: put these modules in a unit: {orphans}"
    assert set(members.values()) == set(allowed), "every unit of docs/map.md needs one `unit -> ...` line"


def test_the_imports_follow_the_map_and_the_map_claims_no_import_that_is_gone():
    members, allowed = _map_block()
    edges, _ = _unit_edges(members)
    unexpected = {u: sorted(vs - allowed.get(u, set())) for u, vs in edges.items() if vs - allowed.get(u, set())}
    stale = {u: sorted(vs - edges.get(u, set())) for u, vs in allowed.items() if vs - edges.get(u, set())}
    assert not unexpected, f"imports docs/map.md does not allow (fix the import, or the map): {unexpected}"
    assert not stale, f"docs/map.md allows imports nothing makes any more (drop them): {stale}"


def test_agents_and_comms_stand_alone_in_the_map():
    """DESIGN.md: nothing under agents/ or comms/ imports swarm; the map must not allow it either."""
    _, allowed = _map_block()
    for unit, deps in allowed.items():
        if unit.split(".")[0] in ("agents", "comms"):
            assert not {d for d in deps if d.split(".")[0] == "swarm"}, unit
        if unit == "comms":
            assert not deps


def test_the_map_checker_sees_a_forbidden_import(tmp_path, monkeypatch):
    members, allowed = _map_block()
    assert _unit(members, "agents.vision.features") == "agents.vision"
    assert _unit(members, "swarm.runtime.tick") == "swarm.runtime"
    assert _unit(members, "agents.geometry") == "agents"
    f = tmp_path / "m.py"
    f.write_text("def f():\n    from swarm.runtime import tick\n    import comms.graph\n")
    assert _module_imports(f) == {"swarm.runtime.tick", "comms.graph"}


def _mirrors(folder: Path) -> bool:
    """tests/<path> mirrors <path>: a package folder, or a module (``<path>.py``) or modules
    named after it (``<path>_*.py``: tests/agents/multi/stereo for stereo_follower.py, ...)."""
    rel = folder.relative_to(ROOT / "tests")
    target = ROOT / rel
    return target.is_dir() or target.with_suffix(".py").is_file() or any(target.parent.glob(f"{target.name}_*.py"))


def test_the_test_tree_mirrors_the_packages():
    folders = [d for d in (ROOT / "tests").rglob("*") if d.is_dir() and any(d.glob("*.py"))
               and "support" not in d.relative_to(ROOT / "tests").parts]
    assert folders, "no test folders found"
    assert not [d.relative_to(ROOT).as_posix() for d in folders if not _mirrors(d)]
    # and the checker sees a folder that mirrors nothing
    assert not _mirrors(ROOT / "tests" / "agents" / "servo_b")
