"""In a real browser (Debian's headless chromium): `swarm run --view` renders the 3D scene, and
the Pause button, clicked through the DevTools protocol, stops the simulation's step counter
(read from the run log the simulation writes, and from the status line); Step adds exactly one."""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from browser import Browser, chromium_path
from viz_support import free_port, wait_for

pytestmark = pytest.mark.skipif(chromium_path() is None, reason="chromium is not installed (CI installs it: apt-get install chromium)")

ROBOT_RGB = (31, 119, 180)  # swarm.viz.colours.PALETTE[0], the first group's colour


def logged_steps(folder: Path) -> tuple[int, int]:
    """(complete chunks, last logged k) of a run folder that is being written."""
    chunks = sorted(p for p in (folder / "chunks").glob("*.npz") if ".tmp" not in p.name)
    if not chunks:
        return 0, -2
    with np.load(chunks[-1]) as z:
        return len(chunks), int(z["k"][-1])


def shown_step(b: Browser) -> int | None:
    m = re.search(r"step\s+(\d+)\s*/", b.text())
    return int(m.group(1)) if m else None


def robot_pixels(png: bytes) -> int:
    import cv2

    img = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)
    h, w = img.shape[:2]
    scene = img[int(0.25 * h):, : int(0.7 * w)]  # left of the GUI panel, below the notification
    hsv = cv2.cvtColor(scene, cv2.COLOR_BGR2HSV).astype(int)
    target = cv2.cvtColor(np.uint8([[ROBOT_RGB[::-1]]]), cv2.COLOR_BGR2HSV)[0, 0].astype(int)
    close = (np.abs(hsv[..., 0] - target[0]) <= 8) & (hsv[..., 1] >= 60) & (hsv[..., 2] >= 60)
    return int(close.sum())


@pytest.mark.slow
def test_live_view_renders_and_pause_stops_the_simulation(tmp_path):
    out = tmp_path / "run"
    port = free_port()
    cmd = [sys.executable, "-m", "swarm.cli", "run", "heading_consensus", "--view", "--port", str(port), "--quiet",
           "--out", str(out), "--steps", "1000000", "--set", "view.speed=20", "--set", "record.flush_every=5",
           "--set", "agents[0].params.v=0.0"]  # robots turn on the spot: they stay in view
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=Path(__file__).parents[3])
    try:
        line = proc.stdout.readline()
        assert line.startswith("live view: http://127.0.0.1:"), (line, proc.stderr.read() if proc.poll() is not None else "")
        url = line.split(": ", 1)[1].strip()
        with Browser() as b:
            b.goto(url)
            wait_for(lambda: "Connected" in b.text() and "running" in b.text(), timeout=25, every=0.2)
            # software WebGL on a loaded machine may take a few seconds to draw the first frames
            deadline, seen = time.time() + 20, 0
            while seen <= 150 and time.time() < deadline:
                time.sleep(0.5)
                png = b.screenshot(tmp_path / "live.png")
                seen = robot_pixels(png)
            assert seen > 150, f"no robot colour in the 3D view ({seen} pixels; see {tmp_path / 'live.png'})"
            assert "Connecting" not in b.text()

            assert b.click_button("Pause")
            wait_for(lambda: "paused" in b.text(), timeout=10, every=0.1)
            time.sleep(0.5)
            logged, shown = logged_steps(out), shown_step(b)
            time.sleep(1.5)
            assert logged_steps(out) == logged, "the run log kept growing while paused"
            assert shown_step(b) == shown and shown is not None
            assert b.click_button("Step")
            wait_for(lambda: shown_step(b) == shown + 1, timeout=10, every=0.1)
            time.sleep(0.8)
            assert shown_step(b) == shown + 1
            assert b.click_button("Play")
            wait_for(lambda: logged_steps(out)[0] > logged[0], timeout=10, every=0.1)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 130
        from swarm.runtime.runlog import load_run

        assert load_run(out).summary["status"] == "interrupted"
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


EDGE_RGB = (30, 170, 60)  # swarm.viz.colours.EDGE_COLOURS["delivered"]


def colour_pixels(png: bytes, rgb: tuple[int, int, int], tol: int = 30) -> int:
    """Pixels of the 3D view (left of the panel) within ``tol`` of ``rgb`` in every channel."""
    import cv2

    img = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR).astype(int)
    h, w = img.shape[:2]
    scene = img[int(0.25 * h):, : int(0.7 * w), ::-1]
    return int((np.abs(scene - np.array(rgb)).max(axis=-1) <= tol).sum())


@pytest.mark.slow
def test_a_tab_opened_after_the_run_finds_the_panel_and_the_scene(tmp_path):
    """After the run the view stays (one line says so); a tab opened then shows the panel (status,
    playback, every layer's checkbox, the agent), the scene (robots drawn) and no -0; unticking
    the graph layer removes its edges from the picture; Ctrl-C ends it with the run's own code."""
    from swarm.view_options import LAYERS

    out = tmp_path / "run"
    port = free_port()
    cmd = [sys.executable, "-m", "swarm.cli", "run", "heading_consensus", "--view", "--port", str(port), "--quiet",
           "--out", str(out), "--steps", "40", "--set", "view.speed=0", "--set", "agents[0].params.v=0.0"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=Path(__file__).parents[3])
    try:
        lines = []
        while not lines or "until Ctrl-C" not in lines[-1]:
            line = proc.stdout.readline()
            assert line, ("".join(lines), proc.stderr.read() if proc.poll() is not None else "")
            lines.append(line)
        url = lines[0].split(": ", 1)[1].strip()
        assert lines[0].startswith("live view: http://127.0.0.1:") and url in lines[-1]
        assert sum("until Ctrl-C" in line for line in lines) == 1
        time.sleep(1.0)
        assert proc.poll() is None, "the viewer exited with the run"
        with Browser() as b:
            b.goto(url)
            wait_for(lambda: "Connected" in b.text() and "the run has ended" in b.text(), timeout=25, every=0.2)
            text = b.text()
            assert re.search(r"step\s+40\s*/\s*40", text) and "Playback" in text and "robot_0" in text
            for label in LAYERS.values():
                box = b.checkbox(label)
                assert box is not None and box["checked"], label
            assert b.eval("[...document.querySelectorAll('input')].some(i => i.value === 'max')"), "speed control"
            assert not re.search(r"(?<![\w.])-0(?:\.0+)?(?![\w.])", text), "a -0 in the panel"
            deadline, seen, edges = time.time() + 20, 0, 0
            while (seen <= 150 or edges <= 100) and time.time() < deadline:
                time.sleep(0.5)
                png = b.screenshot(tmp_path / "late.png")
                seen, edges = robot_pixels(png), colour_pixels(png, EDGE_RGB)
            assert seen > 150 and edges > 100, f"scene not drawn: {seen} robot, {edges} edge pixels (see {tmp_path / 'late.png'})"
            box = b.checkbox(LAYERS["graph"])
            b.click_at(box["x"], box["y"])
            wait_for(lambda: not b.checkbox(LAYERS["graph"])["checked"], timeout=10, every=0.1)
            deadline, after = time.time() + 10, edges
            while after > 0.2 * edges and time.time() < deadline:
                time.sleep(0.5)
                after = colour_pixels(b.screenshot(tmp_path / "no_graph.png"), EDGE_RGB)
            assert after <= 0.2 * edges, f"the graph layer is still drawn ({after} of {edges} edge pixels)"
            assert robot_pixels(b.screenshot()) > 150  # the robots stay
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0  # the run completed: Ctrl-C only closed the view
        assert "Traceback" not in proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
