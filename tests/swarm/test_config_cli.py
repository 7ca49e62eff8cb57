"""Strict scenario schema and the CLI's user-facing errors (one line, exit 2, no traceback)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from swarm import config
from swarm_factories import consensus_raw
from swarm.cli import main


def write(tmp_path: Path, raw: dict, name="s.yaml") -> str:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(raw))
    return str(p)


@pytest.mark.parametrize("path,value,expect", [
    (["agents", 0, "params", "K"], "abc", "agents[0].params.K: expected a number, got 'abc'"),
    (["agents", 0, "params", "K"], -1.0, "agents[0].params.K: expected a number > 0"),
    (["sim", "dt"], 0, "sim.dt: expected a number > 0"),
    (["sim", "stpes"], 3, "sim.stpes: unknown key"),
    (["agents", 0, "params", "Kk"], 3, "agents[0].params.Kk: unknown key"),
    (["agents", 0, "body", "kind"], "car", "agents[0].body.kind: expected one of"),
    (["agents", 0, "sensors", "compass", "noise"], "x", "agents[0].sensors.compass.noise: expected a number, got 'x'"),
    (["comms", "loss"], 1.5, "comms.loss: expected a number <= 1"),
    (["agents", 0, "behaviour"], "nope", "agents[0].behaviour: expected a behaviour name, got 'nope' (known: data_association, "),
    (["agents", 0, "behaviour"], "heading_consensu", "agents[0].behaviour: expected a behaviour name, got 'heading_consensu'; "
                                                     "did you mean 'heading_consensus'?"),
    (["sim", "stpes"], 3, "sim.stpes: unknown key (check the spelling); did you mean 'steps'?"),
    (["agents", 0, "sensors", "compass", "nois"], 3, "agents[0].sensors.compass.nois: unknown key (check the spelling); "
                                                     "did you mean 'noise'?"),
    (["agents", 0, "init", "random", "lo"], [0, 0, 0], "agents[0].init.random.lo: unknown key (check the spelling); "
                                                       "did you mean 'low'?"),
    (["goal"], {"heading_spread": "< one"}, "goal.heading_spread: expected a condition like \"<= 1 deg\""),
    (["goal"], {"heading_spread": "<= 1 m"}, "goal.heading_spread: the unit of heading_spread is deg, got 'm'"),
    (["goal"], {"edges": "<= 1"}, "goal.edges: not one of the scenario's metrics (heading_spread, connectivity)"),
])
def test_errors_name_the_field_and_what_was_expected(tiny_raw, path, value, expect):
    config.apply_override(tiny_raw, path, value)
    with pytest.raises(config.ConfigError) as e:
        config.validate(tiny_raw)
    assert str(e.value).startswith(expect), str(e.value)
    assert "\n" not in str(e.value)


def test_missing_key_and_wrong_pose_length(tiny_raw):
    del tiny_raw["agents"][0]["behaviour"]
    with pytest.raises(config.ConfigError, match=r"agents\[0\].behaviour: missing required key"):
        config.validate(tiny_raw)
    raw = consensus_raw()
    raw["agents"][0]["init"] = {"poses": [[0, 0]] * 6}
    with pytest.raises(config.ConfigError, match=r"agents\[0\].init.poses\[0\]: expected 3 numbers"):
        config.validate(raw)


def test_invalid_yaml_gives_file_line_and_column(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("name: x\nagents:\n  - group: [unclosed\n")
    with pytest.raises(config.ConfigError, match=r"bad.yaml:\d+:\d+: invalid YAML"):
        config.load(str(p))


def test_resolved_config_validates_again_unchanged(tiny_raw, tmp_path):
    sc = config.validate(tiny_raw)
    text = config.dump_yaml(sc)
    again = config.validate(yaml.safe_load(text))
    assert config.dump_yaml(again) == text
    assert again.agents[0].params == {"K": 0.4, "v": 0.2, "w_max": 2.0}  # defaults resolved


def test_overrides_with_paths_and_yaml_values(tiny_raw, tmp_path):
    f = write(tmp_path, tiny_raw)
    sc = config.load(f, ["comms.range=2.5", "agents[0].count=4", "agents[0].init.random.low=[-1, -1, -1]", "comms.loss=1e-3"])
    assert sc.comms.loss == 1e-3
    assert sc.comms.range == 2.5 and sc.agents[0].count == 4 and sc.agents[0].init.random.low == [-1, -1, -1]
    with pytest.raises(config.ConfigError, match="expected key=value"):
        config.load(f, ["comms.range"])
    with pytest.raises(config.ConfigError, match=r"has no item \[3\]"):
        config.load(f, ["agents[3].count=1"])


@pytest.mark.slow
def test_cli_user_errors_exit_2_with_one_line_and_no_traceback(tmp_path, tiny_raw):
    tiny_raw["sim"]["dt"] = "fast"
    f = write(tmp_path, tiny_raw)
    for args in (["run", f, "--quiet"], ["validate", "no_such_scenario"], ["run", "--set", "sim.steps=abc"], ["plot", str(tmp_path)],
                 ["run", "heading_consensus", "--set", "agents[0].sensors={}", "--steps", "2", "--quiet", "--out", str(tmp_path / "r")],
                 ["run", "heading_consensus", "--executor", "processes", "--set", "agents[0].sensors={}", "--set", "agents[0].count=2",
                  "--steps", "2", "--quiet", "--out", str(tmp_path / "r2")]):
        r = subprocess.run([sys.executable, "-m", "swarm.cli", *args], capture_output=True, text=True, cwd=tmp_path)
        assert r.returncode == 2, (args, r.stderr)
        assert r.stderr.startswith("swarm: error: ") and "Traceback" not in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1


def test_cli_list_and_validate(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert any(line.split()[:1] == ["heading_consensus"] for line in out.splitlines())
    assert main(["validate", "heading_consensus", "--steps", "7"]) == 0
    assert yaml.safe_load(capsys.readouterr().out)["sim"]["steps"] == 7


def test_cli_run_prints_summary_and_writes_folder(tmp_path, capsys, tiny_raw):
    f = write(tmp_path, tiny_raw)
    out = tmp_path / "run"
    assert main(["run", f, "--quiet", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "heading_spread" in text and "connectivity" in text and str(out) in text
    for name in ("config.yaml", "meta.json", "events.jsonl", "summary.json"):
        assert (out / name).exists()
