"""What a newcomer reads in the terminal: a verdict after every run, a grouped `swarm list`, a
version, help for every option, plurals, "did you mean", a replay table with units."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys

import pytest
import yaml

from swarm import config
from swarm.cli import DEFAULT_SCENARIO, main, parser
from swarm.verdict import Condition, judge, parse_condition
from swarm_factories import consensus_raw


def _file(tmp_path, raw) -> str:
    p = tmp_path / f"{raw['name']}.yaml"
    p.write_text(yaml.safe_dump(raw))
    return str(p)


@pytest.mark.parametrize("text,stat,op,value", [("<= 1 deg", "final", "<=", 1.0), (">= 0.95", "final", ">=", 0.95),
                                                 ("max == 0", "max", "==", 0.0), ("mean < 2.5e-2 deg", "mean", "<", 0.025)])
def test_conditions_parse(text, stat, op, value):
    c = parse_condition("heading_spread", text, "deg" if "deg" in text else "")
    assert (c.stat, c.op, c.value) == (stat, op, value)


def test_a_nan_never_meets_a_condition_and_every_failure_is_named():
    conds = [Condition("a", "final", "<=", 1.0, "deg"), Condition("b", "max", "==", 0.0, "")]
    v = judge(conds, {"a": {"final": math.nan}, "b": {"max": 0.0}})
    assert not v.met and v.line() == "goal NOT met: a nan deg (needs <= 1 deg)"
    v = judge(conds, {"a": {"final": 0.5}, "b": {"max": 0.0}})
    assert v.met and v.line() == "goal met: a 0.5 deg <= 1 deg, max b 0 == 0"
    assert judge(conds, {"a": {"final": 2.0}, "b": {"max": 1.0}}).to_json()["conditions"][1] == {
        "metric": "b", "condition": "max == 0", "value": 1.0, "met": False}


def test_a_run_ends_with_a_verdict_in_the_table_and_summary_json_and_exits_0_either_way(tmp_path, capsys):
    raw = consensus_raw(n=4, steps=30)
    raw["goal"] = {"heading_spread": "<= 1 deg"}
    f = _file(tmp_path, raw)
    assert main(["run", f, "--quiet", "--out", str(tmp_path / "a")]) == 0
    out = capsys.readouterr().out
    verdict = json.loads((tmp_path / "a" / "summary.json").read_text())["goal"]
    lines = out.splitlines()
    assert lines[-2].startswith("goal ") and lines[-1].startswith("run log:")
    assert verdict["met"] == lines[-2].startswith("goal met") and verdict["conditions"][0]["metric"] == "heading_spread"
    # an unreachable goal: exit 0 unless asked, exit 3 with --require-goal
    raw["goal"] = {"heading_spread": "<= 0.0001 deg"}
    raw["sim"]["steps"] = 3
    f = _file(tmp_path, raw)
    assert main(["run", f, "--quiet", "--out", str(tmp_path / "b")]) == 0
    assert "goal NOT met: heading_spread" in capsys.readouterr().out
    assert main(["run", f, "--quiet", "--out", str(tmp_path / "c"), "--require-goal"]) == 3
    assert json.loads((tmp_path / "c" / "summary.json").read_text())["goal"]["met"] is False


def test_every_shipped_scenario_states_its_goal_and_where_it_comes_from():
    from swarm.registry import scenario_files

    for name in scenario_files():
        sc = config.load(name)
        assert sc.goal, f"{name}: no goal"
        assert sc.source, f"{name}: no source"
        assert sc.runtime_s is not None, f"{name}: no typical run time"


def test_list_is_grouped_marks_the_flagship_and_reads_without_document_codes(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert "single-robot visual servoing:" in out and "multi-robot, over the network:" in out
    flagged = [line for line in out if line.startswith(" * ")]
    assert len(flagged) == 1 and flagged[0].split()[1] == DEFAULT_SCENARIO
    rows = [line for line in out if line.startswith("   ") or line.startswith(" * ")]
    assert len(rows) >= 18
    for line in rows:
        assert len(line) < 100, line
        assert not re.search(r"\((?:seed )?\d{3}\)|\b00[0-4]\b", line), line  # no "(000)", "(seed 001)"
        assert re.search(r"~\d+ s", line), line


def test_version_bare_command_and_help_for_every_option(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0 and re.match(r"swarm \d+\.\d+", capsys.readouterr().out)
    assert main([]) == 0 and "usage: swarm" in capsys.readouterr().out
    p = parser()
    subs = next(a for a in p._actions if a.__class__.__name__ == "_SubParsersAction")
    for name, sp in subs.choices.items():
        for action in sp._actions:
            assert action.help, f"swarm {name} {action.option_strings or action.dest}: no help text"


@pytest.mark.slow
def test_misspelt_scenario_names_and_keys_get_a_suggestion():
    r = subprocess.run([sys.executable, "-m", "swarm.cli", "run", "heading_consensu"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "did you mean 'heading_consensus'?" in r.stderr and len(r.stderr.splitlines()) == 1


def test_replay_prints_a_table_with_headers_and_units(tmp_path, capsys):
    f = _file(tmp_path, consensus_raw(n=2, steps=3))
    assert main(["run", f, "--quiet", "--out", str(tmp_path / "r")]) == 0
    capsys.readouterr()
    assert main(["replay", str(tmp_path / "r")]) == 0
    out = capsys.readouterr().out
    assert "agent  x [m]" in out.replace("   ", "  ") or re.search(r"agent\s+x \[m\]\s+y \[m\]\s+z \[m\]\s+yaw \[deg\]", out)
    assert re.search(r"robot_1\s+-?\d", out) and "-0 " not in out and "heading_spread [deg]" in out


def test_what_the_newcomer_saw_a_disconnected_team_is_a_goal_not_met(tmp_path, capsys):
    """The issue's run: heading_consensus with comms.range=2.5 (a graph that falls apart) ended far
    from aligned and nothing said so; the default run ends within its goal."""
    assert main(["run", "heading_consensus", "--quiet", "--out", str(tmp_path / "a"), "--set", "comms.range=2.5"]) == 0
    m = re.search(r"goal NOT met: heading_spread ([\d.]+) deg \(needs <= 5 deg\)", capsys.readouterr().out)
    assert m and float(m.group(1)) > 5
    assert main(["run", "heading_consensus", "--quiet", "--out", str(tmp_path / "b"), "--require-goal"]) == 0
    assert "goal met: heading_spread 3.98 deg <= 5 deg" in capsys.readouterr().out
