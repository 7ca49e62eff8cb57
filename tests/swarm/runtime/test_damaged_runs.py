"""A damaged run folder: ``load_run`` reads it as far as it is intact and names the damaged file;
``swarm replay`` and ``swarm plot`` give one line on stderr naming it and exit 2, never a
traceback. What a killed run leaves (a cut last event line, a leftover temporary chunk, no
summary) is no damage."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from swarm_factories import consensus_raw
from swarm import config
from swarm.cli import main
from swarm.runtime import RunLog, Simulation
from swarm.runtime.runlog import RunDamaged, RunDamagedWarning, check_run_folder, load_run

FLUSH = 4  # rows per chunk: 13 rows (steps -1..11) make chunks of 4, 4, 4, 1


@pytest.fixture(scope="module")
def good(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("good") / "run"
    sim = Simulation(config.validate(consensus_raw(n=3, steps=12)), observers=[RunLog(folder, flush_every=FLUSH)])
    sim.reset()
    sim.run()
    return folder


def chunk(folder: Path, i: int) -> Path:
    return folder / "chunks" / f"{i:06d}.npz"


def rewrite_chunk(path: Path, **changes) -> None:
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    arrays.update(changes)
    for k in [k for k, v in changes.items() if v is None]:
        del arrays[k]
    np.savez(path, **arrays)


def _json(path: Path, value) -> None:
    path.write_text(json.dumps(value))


def _meta_with(**changes):
    def damage(f: Path) -> None:
        meta = json.loads((f / "meta.json").read_text())
        meta.update(changes)
        _json(f / "meta.json", meta)
    return damage


def _fifo(path: Path) -> None:
    path.unlink()
    os.mkfifo(path)


# (name, damage, the file the one line must name)
DAMAGES = [
    ("truncated last chunk", lambda f: chunk(f, 3).write_bytes(chunk(f, 3).read_bytes()[:300]), "chunks/000003.npz"),
    ("truncated middle chunk", lambda f: chunk(f, 1).write_bytes(chunk(f, 1).read_bytes()[:-100]), "chunks/000001.npz"),
    ("empty chunk", lambda f: chunk(f, 2).write_bytes(b""), "chunks/000002.npz"),
    ("garbage chunk", lambda f: chunk(f, 0).write_bytes(os.urandom(2000)), "chunks/000000.npz"),
    ("a pickle as a chunk", lambda f: chunk(f, 1).write_bytes(b"\x80\x04\x95\x05\x00\x00\x00\x00\x00\x00\x00K\x01."), "chunks/000001.npz"),
    ("chunk state of the wrong shape", lambda f: rewrite_chunk(chunk(f, 1), state_robot=np.zeros((4, 2, 3))), "chunks/000001.npz"),
    ("chunk without k", lambda f: rewrite_chunk(chunk(f, 2), k=None), "chunks/000002.npz"),
    ("chunk with text states", lambda f: rewrite_chunk(chunk(f, 1), state_robot=np.full((4, 3, 3), "x")), "chunks/000001.npz"),
    ("chunk steps out of order", lambda f: rewrite_chunk(chunk(f, 2), k=np.arange(4, dtype=np.int64)), "chunks/000002.npz"),
    ("a missing middle chunk", lambda f: chunk(f, 1).unlink(), "chunks/000001.npz"),
    ("chunk that is a folder", lambda f: (chunk(f, 2).unlink(), chunk(f, 2).mkdir()), "chunks/000002.npz"),
    ("chunks that is a file", lambda f: (shutil.rmtree(f / "chunks"), (f / "chunks").write_text("x")), "chunks"),
    ("no chunks folder", lambda f: shutil.rmtree(f / "chunks"), "chunks"),
    ("corrupt meta.json", lambda f: (f / "meta.json").write_text('{"name": "x", "ids": ['), "meta.json"),
    ("meta.json not UTF-8", lambda f: (f / "meta.json").write_bytes(b"\xff\xfe\x00garbage\xc3"), "meta.json"),
    ("meta.json a list", lambda f: _json(f / "meta.json", [1, 2, 3]), "meta.json"),
    ("meta.json groups a string", _meta_with(groups="robot"), "meta.json"),
    ("meta.json count a string", lambda f: _meta_with(groups=[{**json.loads((f / "meta.json").read_text())["groups"][0], "count": "3"}])(f), "meta.json"),
    ("meta.json ids of another run", _meta_with(ids=["a", "b"]), "meta.json"),
    ("meta.json dt zero", _meta_with(dt=0), "meta.json"),
    ("meta.json nested deep", lambda f: (f / "meta.json").write_text("[" * 100000 + "]" * 100000), "meta.json"),
    ("meta.json a folder", lambda f: ((f / "meta.json").unlink(), (f / "meta.json").mkdir()), "meta.json"),
    ("meta.json a FIFO", lambda f: _fifo(f / "meta.json"), "meta.json"),
    ("corrupt summary.json", lambda f: (f / "summary.json").write_text("{not json"), "summary.json"),
    ("summary.json a number", lambda f: _json(f / "summary.json", 42), "summary.json"),
    ("summary.json metrics a list", lambda f: _json(f / "summary.json", {"status": "completed", "steps": 12, "metrics": [1, 2]}), "summary.json"),
    ("summary.json status a number", lambda f: _json(f / "summary.json", {"status": 3, "steps": 12}), "summary.json"),
    ("summary.json a FIFO", lambda f: _fifo(f / "summary.json"), "summary.json"),
    ("events.jsonl garbage line", lambda f: (f / "events.jsonl").write_text('{"k": 1, "agent": "a", "event": "x"}\n@@@\n{"k": 2, "agent": "a", "event": "y"}\n'), "events.jsonl"),
    ("events.jsonl not UTF-8", lambda f: (f / "events.jsonl").write_bytes(b"\xff\xfe\xfa\n"), "events.jsonl"),
    ("events.jsonl a list line", lambda f: (f / "events.jsonl").write_text("[1, 2]\n"), "events.jsonl"),
    ("events.jsonl k a string", lambda f: (f / "events.jsonl").write_text('{"k": "one", "agent": "a", "event": "x"}\n'), "events.jsonl"),
    ("events.jsonl a folder", lambda f: ((f / "events.jsonl").unlink(), (f / "events.jsonl").mkdir()), "events.jsonl"),
    ("missing config.yaml", lambda f: (f / "config.yaml").unlink(), "config.yaml"),
    ("corrupt config.yaml", lambda f: (f / "config.yaml").write_text("agents: [\n  - {group: robot"), "config.yaml"),
    ("config.yaml a list", lambda f: (f / "config.yaml").write_text("- 1\n- 2\n"), "config.yaml"),
    ("config.yaml of another run", lambda f: (f / "config.yaml").write_text((f / "config.yaml").read_text().replace("count: 3", "count: 5")), "config.yaml"),
    ("config.yaml a FIFO", lambda f: _fifo(f / "config.yaml"), "config.yaml"),
]


def damaged_copy(good: Path, tmp_path: Path, damage) -> Path:
    f = tmp_path / "damaged"
    shutil.copytree(good, f)
    damage(f)
    return f


def one_error_line(capsys) -> str:
    out = capsys.readouterr()
    lines = out.err.strip().splitlines()
    assert len(lines) == 1, out.err
    assert lines[0].startswith("swarm: error: ") and "Traceback" not in out.err
    return lines[0]


@pytest.mark.parametrize("name,damage,file", DAMAGES, ids=[d[0] for d in DAMAGES])
def test_replay_and_plot_of_a_damaged_folder_give_one_line_naming_the_file(good, tmp_path, capsys, name, damage, file):
    f = damaged_copy(good, tmp_path, damage)
    assert main(["replay", str(f)]) == 2
    line = one_error_line(capsys)
    assert str(f / file) in line
    assert main(["plot", str(f), "--out", str(tmp_path / "plots")]) == 2
    assert one_error_line(capsys) == line
    assert not (tmp_path / "plots").exists()  # nothing drawn from a damaged folder


CHUNK_DAMAGES = [d for d in DAMAGES if d[2].startswith("chunks/")]


@pytest.mark.parametrize("name,damage,file", CHUNK_DAMAGES, ids=[d[0] for d in CHUNK_DAMAGES])
def test_load_run_returns_the_chunks_before_the_damaged_one_and_names_it(good, tmp_path, name, damage, file):
    f = damaged_copy(good, tmp_path, damage)
    intact = int(file[len("chunks/"):-len(".npz")])
    with pytest.warns(RunDamagedWarning, match=file):
        run = load_run(f)
    ref = load_run(good)
    n = intact * FLUSH
    assert len(run.damaged) == 1 and str(f / file) in run.damaged[0]
    assert run.arrays.get("k", np.zeros(0)).tolist() == ref["k"][:n].tolist()
    for key in ref.arrays:
        if n:
            np.testing.assert_array_equal(run[key], ref[key][:n] if key not in ("edges", "dropped", "delivered")
                                          else ref[key][ref[key][:, 0] < ref["k"][n]])
    assert run.summary == ref.summary and run.events == ref.events  # the other files are read whole
    with pytest.raises(RunDamaged, match=file):
        load_run(f, strict=True)


@pytest.mark.parametrize("name,damage,file", [d for d in DAMAGES if d[2] in ("summary.json", "events.jsonl")],
                         ids=[d[0] for d in DAMAGES if d[2] in ("summary.json", "events.jsonl")])
def test_load_run_keeps_every_chunk_when_summary_or_events_are_damaged(good, tmp_path, name, damage, file):
    f = damaged_copy(good, tmp_path, damage)
    with pytest.warns(RunDamagedWarning):
        run = load_run(f)
    assert len(run.damaged) == 1 and str(f / file) in run.damaged[0]
    np.testing.assert_array_equal(run["state_robot"], load_run(good)["state_robot"])
    if file == "summary.json":
        assert run.summary is None
    if name == "events.jsonl garbage line":
        assert [e["event"] for e in run.events] == ["x"]  # the events before the damaged line


def _cut_last_event(f: Path) -> None:
    with open(f / "events.jsonl", "a") as fh:
        fh.write('{"k": 1, "agent": "robot_0", "event": "cut by a ki')


KILLED = [
    ("a last event line cut by a kill", _cut_last_event),
    ("a leftover temporary chunk", lambda f: chunk(f, 4).with_name("000004.tmp.npz").write_bytes(b"PK\x03\x04partial")),
    ("no summary yet", lambda f: (f / "summary.json").unlink()),
    ("a leftover meta.json.tmp", lambda f: (f / "meta.json.tmp").write_text("{")),
]


@pytest.mark.parametrize("name,damage", KILLED, ids=[k[0] for k in KILLED])
def test_what_a_killed_run_leaves_is_read_without_complaint(good, tmp_path, capsys, name, damage):
    f = damaged_copy(good, tmp_path, damage)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        run = check_run_folder(f)
    assert run.damaged == [] and len(run["k"]) == 13
    assert main(["replay", str(f)]) == 0
    assert capsys.readouterr().err == ""


SAMPLE = ["truncated last chunk", "meta.json count a string", "chunks that is a file", "summary.json a FIFO"]


@pytest.mark.slow
@pytest.mark.parametrize("name", SAMPLE)
def test_through_the_real_entry_point(good, tmp_path, name):
    _, damage, file = next(d for d in DAMAGES if d[0] == name)
    f = damaged_copy(good, tmp_path, damage)
    for cmd in (["replay", str(f)], ["plot", str(f)]):
        r = subprocess.run([sys.executable, "-m", "swarm.cli", *cmd], capture_output=True, text=True, timeout=10)
        assert r.returncode == 2, r.stderr
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and str(f / file) in lines[0] and "Traceback" not in r.stderr, r.stderr
