"""A run log that cannot be written (a full disk, a folder removed under it): the run stops with
one line naming the file (exit 1), every complete chunk stays readable, no temporary file is left,
and summary.json says status ``error`` when the disk takes it."""

from __future__ import annotations

import errno
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from swarm_factories import consensus_raw
from swarm import config
from swarm.cli import main
from swarm.runtime import RunLog, Simulation, load_run
from swarm.runtime import runlog
from swarm.runtime.runlog import RunLogError


def reference(tmp_path: Path, steps: int) -> np.ndarray:
    sim = Simulation(config.validate(consensus_raw(n=3, steps=steps)), observers=[RunLog(tmp_path / "ref", flush_every=5)])
    sim.reset()
    sim.run()
    return load_run(tmp_path / "ref")["state_robot"]


def assert_complete_chunks_only(out: Path, ref: np.ndarray) -> int:
    """The log holds whole chunks only, equal to the reference's first steps; no temporary."""
    assert not [p.name for p in out.rglob("*") if ".tmp" in p.name]
    run = load_run(out)
    assert run.damaged == []
    n = len(run["k"])
    assert n % 5 == 0 and np.array_equal(run["state_robot"], ref[:n])
    return n


def test_a_full_disk_mid_run_is_one_line_and_keeps_the_complete_chunks(tmp_path, monkeypatch, capsys):
    real = np.savez
    calls = []

    def savez(path, **arrays):  # the 4th chunk finds the disk full after writing part of itself
        calls.append(path)
        if len(calls) == 4:
            Path(path).write_bytes(b"PK\x03\x04 partial")
            raise OSError(errno.ENOSPC, "No space left on device")
        real(path, **arrays)

    monkeypatch.setattr(runlog.np, "savez", savez)
    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(consensus_raw(n=3, steps=40) | {"record": {"flush_every": 5}}))
    out = tmp_path / "run"
    assert main(["run", str(f), "--quiet", "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0]
    assert err[0] == (f"swarm: error: run log {out}: cannot write chunks/000003.npz: No space left on device; "
                      "the run stopped after 19 steps, its log keeps the first 14 (complete chunks, readable)")
    assert assert_complete_chunks_only(out, reference(tmp_path, 40)) == 15
    summary = load_run(out).summary
    assert summary["status"] == "error" and "No space left on device" in summary["error"] and summary["steps"] == 19


def test_a_chunks_folder_removed_mid_run_stops_it_with_a_summary(tmp_path):
    out = tmp_path / "run"
    sim = Simulation(config.validate(consensus_raw(n=3, steps=40)), observers=[RunLog(out, flush_every=5)])
    sim.reset()
    for _ in range(12):
        sim.step()
    shutil.rmtree(out / "chunks")
    with pytest.raises(RunLogError, match=r"cannot write chunks/000002.npz: No such file or directory"):
        sim.run()
    with pytest.warns(runlog.RunDamagedWarning, match="chunks: missing"):
        summary = load_run(out).summary
    assert summary["status"] == "error" and summary["steps"] == 14


def test_a_log_that_fails_at_its_last_chunk_raises_after_writing_the_summary(tmp_path, monkeypatch):
    """The run itself completed; its last, partial chunk could not be written: the caller hears it."""
    out = tmp_path / "run"
    sim = Simulation(config.validate(consensus_raw(n=3, steps=12)), observers=[RunLog(out, flush_every=5)])
    sim.reset()
    real = np.savez
    monkeypatch.setattr(runlog.np, "savez", lambda p, **a: (_ for _ in ()).throw(OSError(errno.EROFS, "Read-only file system"))
                        if "000002" in str(p) else real(p, **a))
    with pytest.raises(RunLogError, match="cannot write chunks/000002.npz: Read-only file system"):
        sim.run()
    run = load_run(out)
    assert len(run["k"]) == 10 and run.summary["status"] == "error"
    assert not list(out.rglob("*.tmp*"))


def _can_mount_tmpfs() -> bool:
    if shutil.which("unshare") is None:
        return False
    return subprocess.run(["unshare", "-m", "sh", "-c", "mount -t tmpfs -o size=64k tmpfs /mnt"],
                          capture_output=True).returncode == 0


@pytest.mark.slow
def test_a_real_full_disk_on_a_small_tmpfs(tmp_path):
    """The CLI writing its run to a 96 kB tmpfs (a mount namespace of its own) until it is full."""
    if not _can_mount_tmpfs():
        pytest.skip("needs `unshare -m` and tmpfs mounts")
    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(consensus_raw(n=3, steps=100000) | {"record": {"flush_every": 5}}))
    disk, kept = tmp_path / "disk", tmp_path / "kept"
    disk.mkdir()
    script = (f"mount -t tmpfs -o size=96k tmpfs {disk} && "
              f"{sys.executable} -m swarm.cli run {f} --quiet --out {disk}/run > {tmp_path}/out 2> {tmp_path}/err; "
              f"echo $? > {tmp_path}/rc; cp -a {disk}/run {kept}")
    subprocess.run(["unshare", "-m", "sh", "-c", script], check=True, timeout=60)
    err = (tmp_path / "err").read_text().strip().splitlines()
    assert (tmp_path / "rc").read_text().strip() == "1"
    assert len(err) == 1 and "No space left on device" in err[0] and str(disk / "run") in err[0], err
    n = len(load_run(kept)["k"])
    assert n >= 5 and assert_complete_chunks_only(kept, reference(tmp_path, n - 1)) == n
    summary = load_run(kept).summary
    assert summary is None or summary["status"] == "error"
