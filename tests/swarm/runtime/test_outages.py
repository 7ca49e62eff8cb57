"""comms.outages: every link of the named agents down for a window of simulated time."""

from __future__ import annotations

import pytest

from swarm.cli import main
from swarm.config import ConfigError, load
from swarm.runtime import Simulation

CUT = "comms.outages=[{agents: [robot_1], start: 0.2, end: 0.5}]"


def edges_over_time(overrides):
    sim = Simulation(load("heading_consensus", ["sim.steps=8", "agents[0].count=4", "comms.range=100", *overrides]))
    sim.reset()
    return [(r.world.t, {tuple(e) for e in r.graph.edges.tolist()}) for r in (sim.step() for _ in range(8))]


def test_the_named_agents_have_no_link_inside_the_window_and_all_theirs_outside():
    full = {(i, j) for i in range(4) for j in range(i + 1, 4)}
    for t_after, edges in edges_over_time([CUT]):
        t = t_after - 0.1                        # the graph of a step is built from the world before it
        if 0.2 - 1e-9 <= t < 0.5 - 1e-9:
            assert edges == {e for e in full if 1 not in e}
        else:
            assert edges == full
    assert edges_over_time([]) == [(t, full) for t, _ in edges_over_time([])]


def test_a_group_name_cuts_every_agent_of_the_group():
    for _, edges in edges_over_time(["comms.outages=[{agents: [robot], start: 0.0, end: 10.0}]"]):
        assert edges == set()


def test_an_unknown_agent_is_a_config_error_naming_the_field():
    with pytest.raises(ConfigError, match=r"^comms.outages\[0\].agents: 'robot_99' is neither an agent id nor a group"):
        Simulation(load("heading_consensus", ["comms.outages=[{agents: [robot_99], start: 0, end: 1}]"])).reset()


def test_a_window_that_ends_before_it_starts_is_refused_in_one_line(capsys):
    assert main(["validate", "heading_consensus", "--set", "comms.outages=[{agents: [robot_0], start: 2, end: 1}]"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "comms.outages[0]" in err and "end must exceed start" in err
