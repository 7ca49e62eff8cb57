"""An agent process receives the messages of behaviours other than its own (a flying camera hears
the robots' association broadcasts): their types must decode there, whatever this coordinator
process imported before (a forkserver template started by an earlier run preloads only that
run's modules)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest


@pytest.mark.slow  # two runs on the processes executor
def test_a_camera_process_decodes_the_robots_broadcasts_after_another_run_started_the_template():
    code = textwrap.dedent('''
        from swarm import config
        from swarm.runtime import Simulation
        if __name__ == "__main__":
            # a first run starts the template with heading_consensus's modules only
            a = Simulation(config.load("heading_consensus", ["sim.executor=processes", "sim.steps=2", "agents[0].count=2"]))
            a.run()
            # the mission's camera process then receives AssocFeatures, MissionStatus, ... of the robots
            b = Simulation(config.load("mission", ["sim.executor=processes", "sim.steps=4"]))
            b.run()
            print("ok", b.k)
    ''')
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=110)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.split() == ["ok", "4"]
