"""One folder, one run: `swarm run` never writes a second run into a folder that holds one
(exit 2, one line naming the folder and what to do), `--overwrite` replaces it on request, and
default folders never collide."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from swarm import config
from swarm.cli import main
from swarm.runtime import runlog
from swarm.runtime.runlog import RunFolderError, RunLog, claim_run_folder, load_run, new_run_folder, run_files
from swarm.runtime.tick import Simulation
from swarm_factories import consensus_raw


def scenario_file(tmp_path: Path, steps: int = 6) -> str:
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(consensus_raw(n=3, steps=steps)))
    return str(p)


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.slow
def test_a_second_run_into_the_same_out_is_refused_and_the_first_run_is_intact(tmp_path):
    f, out = scenario_file(tmp_path), tmp_path / "run"
    assert main(["run", f, "--quiet", "--out", str(out)]) == 0
    before = snapshot(out)
    first = load_run(out)
    r = subprocess.run([sys.executable, "-m", "swarm.cli", "run", f, "--quiet", "--out", str(out), "--steps", "9"],
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    line = r.stderr.strip()
    assert line.startswith(f"swarm: error: {out} already holds a run (")
    assert "meta.json" in line and "--out" in line and "--overwrite" in line
    assert r.stdout == ""
    assert snapshot(out) == before  # not one byte of the first run changed
    again = load_run(out)
    assert again.summary == first.summary and len(again["k"]) == 7
    for key, a in first.arrays.items():
        np.testing.assert_array_equal(again[key], a)


def test_overwrite_replaces_only_the_run_files(tmp_path, capsys):
    f, out = scenario_file(tmp_path), tmp_path / "run"
    assert main(["run", f, "--quiet", "--out", str(out)]) == 0
    (out / "plots").mkdir()
    (out / "plots" / "old.png").write_bytes(b"png")
    (out / "notes.txt").write_text("mine")
    assert main(["run", f, "--quiet", "--out", str(out), "--steps", "3"]) == 2
    assert "already holds a run" in capsys.readouterr().err
    assert main(["run", f, "--quiet", "--out", str(out), "--steps", "3", "--overwrite"]) == 0
    run = load_run(out)
    assert run["k"].tolist() == [-1, 0, 1, 2] and run.summary["steps"] == 3
    assert [e for e in run.events if "k" in e and e["k"] > 2] == []
    assert (out / "notes.txt").read_text() == "mine" and not (out / "plots").exists()


def test_default_out_folders_never_collide(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(runlog.time, "strftime", lambda fmt: "20260101-000000")  # one second for all
    f = scenario_file(tmp_path, steps=2)
    for _ in range(3):
        assert main(["run", f, "--quiet"]) == 0
    name = config.load(f).name
    folders = sorted(p.name for p in (tmp_path / "runs").iterdir())
    assert folders == [f"{name}-20260101-000000", f"{name}-20260101-000000-2", f"{name}-20260101-000000-3"]
    for d in folders:
        assert load_run(tmp_path / "runs" / d).summary["status"] == "completed"
    assert str(Path("runs") / folders[-1]) in capsys.readouterr().out


def test_a_run_that_cannot_start_leaves_no_default_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    f = scenario_file(tmp_path, steps=2)
    import faulty_behaviours  # noqa: F401 - registers test_faulty

    over = ["--set", "agents[0].behaviour=test_faulty", "--set", "agents[0].params={how: reset, victim: 0}"]
    assert main(["run", f, "--quiet", *over]) == 2
    assert "cannot start" in capsys.readouterr().err
    assert list((tmp_path / "runs").iterdir()) == []


def test_new_run_folder_is_created_atomically_and_unique(tmp_path, monkeypatch):
    monkeypatch.setattr(runlog.time, "strftime", lambda fmt: "T")
    got = [new_run_folder(tmp_path / "runs", "x") for _ in range(3)]
    assert [p.name for p in got] == ["x-T", "x-T-2", "x-T-3"] and all(p.is_dir() for p in got)


def test_runlog_refuses_a_folder_with_a_run_but_takes_an_unrelated_one(tmp_path):
    sc = config.validate(consensus_raw(n=2, steps=3))
    (tmp_path / "README").write_text("a folder of my own")
    sim = Simulation(sc, observers=[RunLog(tmp_path)])
    sim.run()
    sim.close("completed")
    assert (tmp_path / "README").exists() and load_run(tmp_path).summary["steps"] == 3
    assert set(run_files(tmp_path)) == {"config.yaml", "meta.json", "events.jsonl", "summary.json", "chunks"}
    with pytest.raises(RunFolderError, match=str(tmp_path)):
        Simulation(sc, observers=[RunLog(tmp_path)]).reset()


@pytest.mark.parametrize("leftover", ["meta.json.tmp", "chunks/000000.npz", "events.jsonl"])
def test_what_a_killed_run_left_counts_as_a_run(tmp_path, leftover):
    p = tmp_path / leftover
    p.parent.mkdir(exist_ok=True)
    p.write_text("")
    with pytest.raises(RunFolderError, match="already holds a run"):
        claim_run_folder(tmp_path)
    assert p.exists()
    claim_run_folder(tmp_path, overwrite=True)
    assert run_files(tmp_path) == [] and not p.exists()


def test_empty_or_missing_folders_are_free_and_a_file_is_refused(tmp_path):
    (tmp_path / "e" / "chunks").mkdir(parents=True)
    assert run_files(tmp_path / "e") == [] and run_files(tmp_path / "missing") == []
    assert claim_run_folder(tmp_path / "a" / "b").is_dir()
    (tmp_path / "file").write_text("x")
    with pytest.raises(RunFolderError, match="is a file"):
        claim_run_folder(tmp_path / "file")
