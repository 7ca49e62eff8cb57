"""Viewer host and port (swarm/viz/server.py): checked before use, a failure is one line and
exit 2 with the run stopped (never a hang), loopback by default, a warning beyond it."""

from __future__ import annotations

import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from swarm.cli import main
from swarm.config import ConfigError
from swarm.viz import server as S

from viz_support import free_port

BAD = [
    (["--port", "99999"], r"^swarm: error: --port 99999: expected a port number 0\.\.65535"),
    (["--port", "-1"], r"^swarm: error: --port -1: expected a port number 0\.\.65535"),
    (["--host", "999.999.1.1"], r"^swarm: error: --host '999\.999\.1\.1': not an IPv4 address"),
    (["--host", "bad host!"], r"^swarm: error: --host 'bad host!': expected an IP address"),
    (["--host", "10.255.255.1"], r"^swarm: error: --host 10\.255\.255\.1 --port \d+: cannot serve the viewer there"),
]


@pytest.mark.parametrize("flags,message", BAD)
def test_a_bad_host_or_port_is_one_line_exit_2_and_nothing_runs(tmp_path, capsys, flags, message):
    import re

    out = tmp_path / "run"
    t0 = time.perf_counter()
    code = main(["run", "heading_consensus", "--view", "--quiet", "--steps", "3", "--out", str(out), *flags])
    assert time.perf_counter() - t0 < 10
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert code == 2 and len(err) == 1 and re.match(message, err[0]), err
    assert not out.exists() and "live view" not in captured.out  # the run never started


@pytest.mark.slow
def test_the_real_entry_point_does_not_hang_on_a_bad_port(tmp_path):
    cmd = [sys.executable, "-m", "swarm.cli", "run", "heading_consensus", "--view", "--port", "99999", "--quiet",
           "--steps", "3", "--out", str(tmp_path / "run")]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=60, cwd=Path(__file__).parents[3])
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "Traceback" not in p.stderr, p.stderr
    assert p.stderr.startswith("swarm: error: --port 99999")


def test_replay_checks_the_viewer_address_too(tmp_path, capsys):
    assert main(["run", "heading_consensus", "--quiet", "--steps", "2", "--out", str(tmp_path / "run")]) == 0
    capsys.readouterr()
    assert main(["replay", str(tmp_path / "run"), "--view", "--port", "70000"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("swarm: error: --port 70000: expected a port number")


def test_values_are_checked_before_use():
    for port in (99999, -1, "80", True, 1.5):
        with pytest.raises(ConfigError, match=r"^--port "):
            S.check_port(port)
    assert S.check_port(0) == 0 and S.check_port(65535) == 65535
    assert S.is_loopback("127.0.0.1") and S.is_loopback("localhost") and S.is_loopback("127.3.2.1")
    assert not S.is_loopback("0.0.0.0")
    for host in ("999.999.1.1", "1.2.3", "", "a b", "x" * 300):
        with pytest.raises(ConfigError, match=r"^--host "):
            S.resolve_host(host)


def test_a_busy_port_moves_to_the_next_free_one_and_loopback_is_silent(capsys):
    busy = socket.socket()
    busy.bind(("127.0.0.1", 0))
    busy.listen()
    port = busy.getsockname()[1]
    try:
        server = S.start_server("127.0.0.1", port)
        try:
            assert server.get_port() > port and server.get_host() == "127.0.0.1"
        finally:
            S.stop_server(server)
    finally:
        busy.close()
    assert capsys.readouterr().err == ""


def test_beyond_loopback_only_when_asked_and_with_a_warning(capsys):
    server = S.start_server("0.0.0.0", free_port())
    try:
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("swarm: warning: the view at http://0.0.0.0:") and "no authentication" in err[0]
        with socket.create_connection(("127.0.0.1", server.get_port()), timeout=2):
            pass
    finally:
        S.stop_server(server)


def test_a_viser_start_that_never_comes_back_is_an_error_not_a_hang(monkeypatch):
    import threading

    import viser

    never = threading.Event()
    monkeypatch.setattr(viser, "ViserServer", lambda **kw: never.wait())  # as viser does when its thread dies
    monkeypatch.setattr(S, "START_TIMEOUT", 0.5)
    t0 = time.perf_counter()
    with pytest.raises(ConfigError, match=r"^--host 127\.0\.0\.1 --port \d+: the viewer did not start within 0\.5 s"):
        S.start_server("127.0.0.1", free_port())
    assert time.perf_counter() - t0 < 5
    never.set()
