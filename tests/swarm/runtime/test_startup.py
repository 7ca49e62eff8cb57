"""Start-up of the parallel executors: agents forked from one template (one import for all), a
script without a main guard told what to add, a Ray address with nothing there refused at once."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from proc_tree import descendants, wait_gone
from swarm_factories import consensus_raw
from swarm import config
from swarm.runtime import Simulation


def test_agent_processes_are_forked_from_one_template_that_imported_their_modules():
    sim = Simulation(config.validate(consensus_raw(n=4, steps=3, executor="processes")))
    sim.reset()
    try:
        pids = [p.pid for p in sim.executor.procs]
        parents = {int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1]) for pid in pids}
        assert len(parents) == 1 and parents != {os.getpid()}
        template = parents.pop()
        assert "multiprocessing.forkserver" in Path(f"/proc/{template}/cmdline").read_bytes().decode()
        # the template has the agents' modules: its memory maps hold numpy's and msgspec's libraries
        maps = Path(f"/proc/{template}/maps").read_text()
        assert "_multiarray_umath" in maps and "msgspec" in maps
        sim.run()
    finally:
        sim.close()
    assert wait_gone(pids) == []


SCRIPT = """
from swarm import config
from swarm.runtime import Simulation

sim = Simulation(config.load("heading_consensus", ["sim.executor=processes", "sim.steps=3"]))
sim.run()
print("finished")
"""


@pytest.mark.slow
def test_a_script_without_a_main_guard_is_told_what_to_add(tmp_path):
    script = tmp_path / "my_run.py"
    script.write_text(SCRIPT)
    p = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 1 and out == ""
    last = err.strip().splitlines()[-1]
    assert last == (f"swarm.runtime.executors.AgentStartError: agent processes failed to start: {script} starts a "
                    "processes run when it is imported, and every agent process imports it again; put the code "
                    'that runs it under `if __name__ == "__main__":`')
    # nothing from the agent processes: the script's own traceback only
    assert "exited with code" not in err and "bootstrapping" not in err and err.count("Traceback") == 1
    assert descendants(p.pid) == []


@pytest.mark.slow
def test_the_same_script_with_the_guard_runs(tmp_path):
    script = tmp_path / "my_run.py"
    script.write_text("def main():\n" + "".join(f"    {line}\n" for line in SCRIPT.strip().splitlines())
                      + '\n\nif __name__ == "__main__":\n    main()\n')
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, cwd=tmp_path, timeout=60)
    assert r.returncode == 0 and r.stdout == "finished\n", r.stderr


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
@pytest.mark.parametrize("address,says", [
    (f"127.0.0.1:{_free_port()}", "no Ray cluster there (Connection refused)"),
    ("localhost:port", "expected HOST:PORT"),
    ("127.0.0.1:99999", "expected HOST:PORT"),
])
def test_a_ray_address_with_nothing_there_is_one_line_at_once(tmp_path, address, says):
    pytest.importorskip("ray", reason="the ray extra is not installed")
    r = subprocess.run([sys.executable, "-m", "swarm.cli", "run", "heading_consensus", "--executor", "ray",
                        "--address", address, "--steps", "2", "--quiet"],
                       capture_output=True, text=True, cwd=tmp_path, timeout=60)  # Ray itself retries for minutes
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"swarm: error: --address {address}") and says in lines[0], r.stderr
    assert not list(tmp_path.glob("runs/*/*"))  # no run folder with files
