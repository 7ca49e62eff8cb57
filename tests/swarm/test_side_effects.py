"""Library code leaves the process as it found it: no gc.freeze of the caller's heap, no Ray
address from the environment; the entry points (swarm run, agent processes, Ray actors) do
their own."""

from __future__ import annotations

import ast
import gc
from pathlib import Path

import pytest

from swarm import config
from swarm.runtime.tick import Simulation

ROOT = Path(__file__).resolve().parents[2]


def test_a_simulation_does_not_freeze_the_callers_heap():
    before = gc.get_freeze_count()
    sim = Simulation(config.load("heading_consensus", ["sim.steps=3"]))
    sim.reset()
    sim.run()
    sim.close()
    assert gc.get_freeze_count() == before


def test_swarm_run_freezes_after_the_reset(monkeypatch, tmp_path):
    from swarm.cli import main

    calls = []
    monkeypatch.setattr(gc, "freeze", lambda: calls.append("freeze"))
    assert main(["run", "heading_consensus", "--steps", "2", "--quiet", "--out", str(tmp_path / "r")]) == 0
    assert calls == ["freeze"]


def test_the_ray_address_is_an_argument_not_the_environment(monkeypatch):
    pytest.importorskip("ray", reason="the ray extra is not installed")
    from swarm.runtime.ray_executor import RayExecutor

    monkeypatch.setenv("SWARM_RAY_ADDRESS", "10.0.0.1:6379")
    assert RayExecutor().address is None
    assert RayExecutor(address="127.0.0.1:6379").address == "127.0.0.1:6379"
    sim = Simulation(config.load("heading_consensus", ["sim.executor=ray"]), ray_address="127.0.0.1:1")
    assert sim.ray_address == "127.0.0.1:1"


def test_address_without_the_ray_executor_is_one_line(capsys):
    from swarm.cli import main

    assert main(["run", "heading_consensus", "--address", "127.0.0.1:6379", "--steps", "1", "--quiet"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "--address" in err[0] and "--executor ray" in err[0]


def _imports(path: Path) -> set[str]:
    """Every module a file imports, at the top or inside a function."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            out.add(node.module)
    return out


def test_the_executor_base_does_not_import_the_executors_built_on_it():
    runtime = ROOT / "swarm" / "runtime"
    assert not {"swarm.runtime.processes", "swarm.runtime.ray_executor", "swarm.runtime.factory"} & _imports(runtime / "executors.py")
    assert "swarm.runtime.factory" not in _imports(runtime / "processes.py") | _imports(runtime / "ray_executor.py")


def _global_side_effects(path: Path) -> list[str]:
    """Calls that change process-wide state: cv2.setRNGSeed, np.random.seed, gc.freeze, and the
    SWARM_RAY_ADDRESS environment variable."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
            owner = ast.unparse(node.func.value)
            if (owner, node.func.attr) in {("cv2", "setRNGSeed"), ("np.random", "seed"), ("numpy.random", "seed"),
                                           ("gc", "freeze")}:
                found.append(f"{owner}.{node.func.attr} line {node.lineno}")
        if isinstance(node, ast.Constant) and node.value == "SWARM_RAY_ADDRESS":
            found.append(f"SWARM_RAY_ADDRESS line {node.lineno}")
    return found


# entry points, which may: the CLI, the bench, the agent processes and the Ray actors (processes of
# their own), and the conformance kit (it reseeds numpy's global RNG on purpose and restores it)
ENTRY_POINTS = {"swarm/cli.py", "swarm/bench/__init__.py", "swarm/runtime/processes.py", "swarm/runtime/ray_executor.py", "swarm/check.py"}


def test_no_global_side_effect_left_in_library_code():
    found = {}
    for top in ("agents", "comms", "swarm"):
        for f in sorted((ROOT / top).rglob("*.py")):
            rel = f.relative_to(ROOT).as_posix()
            if rel not in ENTRY_POINTS and _global_side_effects(f):
                found[rel] = _global_side_effects(f)
    assert not found


def test_the_side_effect_finder_finds_them(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("import gc, cv2, os\nimport numpy as np\ngc.freeze()\ncv2.setRNGSeed(0)\nnp.random.seed(1)\n"
                 "os.environ.get('SWARM_RAY_ADDRESS')\n")
    assert len(_global_side_effects(f)) == 4


def test_the_conformance_kit_restores_numpys_global_rng():
    import numpy as np

    from swarm.check import check_behaviour

    np.random.seed(2024)
    expected = np.random.random()
    np.random.seed(2024)
    check_behaviour("heading_consensus", steps=2)
    assert np.random.random() == expected
