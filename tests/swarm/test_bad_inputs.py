"""A corpus of bad inputs, generated here: each is refused within 10 s with exit code 2, exactly
one line on stderr, no traceback, values shortened (issue 24). The corpus runs through
``swarm.cli.main`` in process; a sample runs through the real ``swarm`` entry point."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from swarm.cli import main
from swarm_factories import consensus_raw

BASE = consensus_raw(n=3, steps=2)


def _yaml(raw) -> str:
    return yaml.safe_dump(raw, sort_keys=False)


def _with(path: list, value) -> dict:
    raw = yaml.safe_load(_yaml(BASE))
    cur = raw
    for p in path[:-1]:
        cur = cur[p]
    cur[path[-1]] = value
    return raw


def _files(tmp: Path) -> dict[str, list[str]]:
    """Bad scenario files: name -> CLI args."""
    out: dict[str, list[str]] = {}

    def write(name: str, data: bytes | str) -> str:
        p = tmp / f"{name}.yaml"
        p.write_bytes(data if isinstance(data, bytes) else data.encode())
        return str(p)

    fifo = tmp / "fifo.yaml"
    os.mkfifo(fifo)
    out["a FIFO as the scenario file"] = ["validate", str(fifo)]
    out["a character device"] = ["validate", "/dev/zero"]
    out["a directory"] = ["validate", str(tmp)]
    out["a file that is not there"] = ["validate", str(tmp / "nothere.yaml")]
    out["not UTF-8"] = ["validate", write("latin1", "name: caf\xe9\n".encode("latin-1"))]
    out["a NUL byte"] = ["validate", write("nul", "name: a\x00b\n")]
    out["2 MB of YAML"] = ["validate", write("big", "description: " + "x" * 2_000_000 + "\n")]
    out["nested 500 levels"] = ["validate", write("deep500", "a: " + "[" * 500 + "]" * 500 + "\n")]
    out["nested 100 levels"] = ["validate", write("deep100", "a: " + "[" * 100 + "]" * 100 + "\n")]
    bomb = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join(['*' + chr(97 + i)] * 9)}]\n" for i in range(8))
    out["an alias bomb in a string field"] = ["validate", write("bomb1", bomb + "name: x\ndescription: *i\nagents: []\n")]
    out["an alias bomb in a list of floats"] = ["validate", write("bomb2", bomb + "name: x\nagents: *i\n")]
    out["a duplicate top-level key"] = ["validate", write("dup1", _yaml(BASE) + "seed: 4\n")]
    out["a duplicate nested key"] = ["validate", write("dup2", "name: tiny_consensus\nsim: {dt: 0.1, dt: 0.2}\nagents: []\n")]
    out["invalid YAML: an open bracket"] = ["validate", write("syn1", "name: [a\n")]
    out["invalid YAML: a bad indent"] = ["validate", write("syn2", "name: a\n  b: c\n d: e\n")]
    out["invalid YAML: a tab"] = ["validate", write("syn3", "name: a\n\tb: c\n")]
    out["a python tag"] = ["validate", write("tag", "name: !!python/object/apply:os.system ['true']\n")]
    out["a list at the top"] = ["validate", write("list", "- a\n- b\n")]
    out["a scalar at the top"] = ["validate", write("scalar", "just words\n")]
    out["an empty file"] = ["validate", write("empty", "")]
    out["a 100 kB key"] = ["validate", write("bigkey", _yaml(BASE) + "k" * 100_000 + ": 1\n")]
    out["a 2 MB value in a mistyped field"] = ["validate", write("bigval", _yaml(_with(["seed"], "9" * 900_000)))]
    return out


SETS: dict[str, list[str]] = {
    "--set without =": ["--set", "comms.range"],
    "--set with an empty key": ["--set", "=3"],
    "--set past the end of a list": ["--set", "agents[5].count=1"],
    "--set through a number": ["--set", "seed.x=1"],
    "--set a NUL byte": ["--set", "description=a\x00b"],
    "--set nested 100 levels": ["--set", "description=" + "[" * 100 + "]" * 100],
    "--set an unknown top key": ["--set", "sims.steps=3"],
    "--set a misspelt param": ["--set", "agents[0].params.KK=1"],
    "--set a 100 kB key": ["--set", "k" * 100_000 + "=1"],
    "--set a 2 MB value": ["--set", "seed=" + "9" * 2_000_000],
    "--set a quoted number as a count": ["--set", 'agents[0].count="3"'],
}

NUMBERS = {  # NaN and infinities anywhere, wrong signs, wrong types
    **{f"{v} in {k}": ["--set", f"{k}={v}"] for k in (
        "agents[0].params.v", "agents[0].params.K", "comms.range", "sim.dt", "agents[0].sensors.compass.noise")
       for v in (".nan", ".inf", "-.inf")},
    "NaN in init.random.low": ["--set", "agents[0].init.random.low=[0, .nan, 0]"],
    "inf in init.random.high": ["--set", "agents[0].init.random.high=[.inf, 1, 1]"],
    "NaN in init.poses": ["--set", "agents[0].init={poses: [[0, 0, 0], [1, 1, .nan], [2, 2, 0]]}"],
    "NaN in world.bounds": ["--set", "world.bounds=[-1, .nan, -1, 1]"],
    "inf in a landmark box": ["--set", "world.landmarks=[{kind: box, count: 3, low: [0, 0, 0], high: [.inf, 1, 1]}]"],
    "a negative range": ["--set", "comms.range=-1"],
    "a loss above 1": ["--set", "comms.loss=1.5"],
    "a negative latency": ["--set", "comms.latency=-1"],
    "a fractional latency": ["--set", "comms.latency=0.5"],
    "zero steps": ["--set", "sim.steps=0"],
    "a text seed": ["--set", "seed=abc"],
    "a negative seed": ["--seed", "-3"],
    "low above high": ["--set", "agents[0].init.random.low=[5, 5, 5]"],
    "a text gain": ["--set", "agents[0].params.K=fast"],
    "a list for a number": ["--set", "agents[0].params.K=[1, 2]"],
    "a mapping for a list": ["--set", "agents[0].init.random.low={a: 1}"],
    "a wrong pose length": ["--set", "agents[0].init={poses: [[0, 0], [1, 1], [2, 2]]}"],
    "too few poses": ["--set", "agents[0].init={poses: [[0, 0, 0]]}"],
}

LIMITS = {
    "ten million robots": ["--set", "agents[0].count=10000000"],
    "too many robots in all": ["--set", "agents=[{group: a, count: 60000, behaviour: heading_consensus, sensors: {compass: {}}, "
                                        "init: {random: {low: [0, 0, 0], high: [1, 1, 1]}}}, {group: b, count: 60000, "
                                        "behaviour: heading_consensus, sensors: {compass: {}}, init: {random: {low: [0, 0, 0], "
                                        "high: [1, 1, 1]}}}]"],
    "a landmark count that needs 22 GiB": ["--set", "world.landmarks=[{kind: box, count: 1000000}]", "--set", "world.descriptor_dim=1024"],
    "ten million landmarks": ["--set", "world.landmarks=[{kind: box, count: 10000000}]"],
    "a huge descriptor": ["--set", "world.descriptor_dim=1000000"],
    "a huge image": ["--set", "agents[0].sensors={compass: {}, camera: {kind: pinhole, width: 100000}}"],
}
PLACEMENT = ["--set", "agents[0].count=50", "--set", "agents[0].init.random.min_separation=10"]

STRUCTURE = {
    "an unknown behaviour": ["--set", "agents[0].behaviour=nope"],
    "a misspelt behaviour": ["--set", "agents[0].behaviour=heading_consensu"],
    "an empty behaviour list": ["--set", "agents[0].behaviour=[]"],
    "a layer twice": ["--set", "agents[0].behaviour=[heading_consensus, heading_consensus]"],
    "an unknown body": ["--set", "agents[0].body={kind: car}"],
    "a wrong body for the law": ["--set", "agents[0].body={kind: flying_camera}"],
    "an unknown sensor kind": ["--set", "agents[0].sensors={compass: {kind: lidar}}"],
    "a sensor that is not a mapping": ["--set", "agents[0].sensors={compass: 3}"],
    "a missing sensor": ["--set", "agents[0].sensors={}"],
    "no agents": ["--set", "agents=[]"],
    "a group name twice": ["--set", "agents=[{group: a, behaviour: heading_consensus, sensors: {compass: {}}, init: {poses: [[0,0,0]]}}, "
                                    "{group: a, behaviour: heading_consensus, sensors: {compass: {}}, init: {poses: [[1,1,0]]}}]"],
    "a bad group name": ["--set", "agents[0].group=1abc"],
    "no init": ["--set", "agents[0].init={}"],
    "an unknown metric": ["--set", "metrics=[nope]"],
    "a goal on a metric not listed": ["--set", "goal={edges: '<= 1'}"],
    "a goal that does not parse": ["--set", "goal={heading_spread: 'small'}"],
    "a goal in the wrong unit": ["--set", "goal={heading_spread: '<= 1 rad'}"],
    "exclusive goal fields": ["--set", "agents[0].goal={pose: [0, 0, 0], path: [[0, 0, 0]]}"],
    "an unknown reward metric": ["--set", "env.reward=nope"],
    "an unknown executor": ["--set", "sim.executor=threads"],
    "an unknown failure policy": ["--set", "sim.on_agent_failure=ignore"],
    "an unknown scenario": ["__scenario__", "no_such_scenario"],
    "a misspelt scenario": ["__scenario__", "heading_consensu"],
    "a yml path that is not there": ["__scenario__", "nothere.yml"],
}

FLAGS = {
    "--steps not a number": ["run", "--steps", "abc"],
    "--steps negative": ["run", "--steps", "-1", "--quiet"],
    "--seed not a number": ["run", "--seed", "x"],
    "an unknown executor flag": ["run", "--executor", "threads"],
    "an unknown option": ["run", "--bogus"],
    "an unknown command": ["rnu"],
    "plot of no folder": ["plot", "/nonexistent/run"],
    "replay of no folder": ["replay", "/nonexistent/run"],
    "an unknown benchmark": ["bench", "nope"],
}


def _cases(tmp: Path) -> dict[str, list[str]]:
    cases = dict(_files(tmp))
    f = tmp / "base.yaml"
    f.write_text(_yaml(BASE))
    for group in (SETS, NUMBERS, LIMITS, STRUCTURE):
        for name, extra in group.items():
            if extra[0] == "__scenario__":
                cases[name] = ["validate", extra[1]]
            else:
                cases[name] = ["validate", str(f), *extra]
    cases.update(FLAGS)
    cases["robots that cannot be placed apart"] = ["run", str(f), "--quiet", "--out", str(tmp / "placed"), *PLACEMENT]
    return cases


class _Timeout(Exception):
    pass


def _alarm(signum, frame):
    raise _Timeout()


@pytest.mark.slow
def test_at_least_a_hundred_bad_inputs_each_refused_in_one_line(tmp_path, capsys):
    cases = _cases(tmp_path)
    assert len(cases) >= 100, len(cases)
    old = signal.signal(signal.SIGALRM, _alarm)
    bad = {}
    try:
        for name, args in cases.items():
            t0 = time.monotonic()
            signal.alarm(10)
            try:
                code = main(args)
            except SystemExit as e:  # argparse's usage errors exit from inside
                code = e.code
            except _Timeout:
                bad[name] = "took more than 10 s"
                continue
            finally:
                signal.alarm(0)
            err = capsys.readouterr().err
            lines = err.splitlines()
            problem = None
            if code != 2:
                problem = f"exit {code}"
            elif len(lines) != 1 or not lines[0].startswith("swarm: error: "):
                problem = f"stderr {err[:300]!r}"
            elif "Traceback" in err or len(lines[0]) > 500:
                problem = f"stderr {lines[0][:300]!r}..."
            elif time.monotonic() - t0 > 10:
                problem = "took more than 10 s"
            if problem:
                bad[name] = problem
    finally:
        signal.signal(signal.SIGALRM, old)
    assert not bad, bad


def test_a_quoted_string_stays_a_string_and_a_yaml11_float_reads_as_a_number(tmp_path, capsys):
    from swarm import config

    f = tmp_path / "base.yaml"
    f.write_text(_yaml(BASE))
    sc = config.load(str(f), ['description="inf"', "comms.loss=1e-3", 'description2=1'][:2])
    assert sc.description == "inf" and sc.comms.loss == 1e-3


@pytest.mark.slow
@pytest.mark.parametrize("name", ["a FIFO as the scenario file", "an alias bomb in a string field", "not UTF-8",
                                  "nested 500 levels", "a NUL byte", "a duplicate nested key", "2 MB of YAML"])
def test_a_sample_through_the_real_entry_point(tmp_path, name):
    swarm = shutil.which("swarm") or str(Path(sys.executable).parent / "swarm")
    args = _cases(tmp_path)[name]
    r = subprocess.run([swarm, *args], capture_output=True, text=True, timeout=10, cwd=tmp_path)
    assert r.returncode == 2 and len(r.stderr.splitlines()) == 1 and r.stderr.startswith("swarm: error: "), r.stderr[:500]
    assert "Traceback" not in r.stderr
