"""The live viewer as an observer: pause blocks the tick, Step releases exactly one, the scene
shows the simulation's poses and every robot's name (with its phase), layers toggle, the view
stays after the run when asked, the viewer does not change trajectories, it binds 127.0.0.1 and
reports the port it really serves."""

from __future__ import annotations

import socket
import time

import numpy as np
import pytest

from swarm import config
from swarm.runtime.tick import Simulation
from swarm.view_options import LAYERS
from swarm.viz.live import LiveViewer
from swarm.viz.panel_text import info_markdown

from viz_support import Background, free_port, viz_raw, wait_for


def make(raw: dict, **opts) -> tuple[Simulation, LiveViewer]:
    sc = config.validate(raw)
    v = LiveViewer(port=free_port(), options={"speed": 0, **opts})
    sim = Simulation(sc, observers=[v])
    sim.reset()
    return sim, v


def test_pause_blocks_the_tick_and_step_releases_exactly_one():
    raw = viz_raw(steps=100000)
    sim, v = make(raw)
    bg = Background(sim)
    try:
        wait_for(lambda: sim.k > 20)
        v.submit("pause")
        wait_for(lambda: v.paused and v._job is None and v.frames_drawn > 0)
        time.sleep(0.3)
        k1 = sim.k
        time.sleep(0.5)
        assert sim.k == k1, "the simulation advanced while paused"
        for _ in range(3):
            v.submit("step")
            wait_for(lambda: sim.k == k1 + 1)
            time.sleep(0.3)
            assert sim.k == k1 + 1, "one Step released more than one tick"
            k1 += 1
        # while paused the scene shows exactly the paused world (float32 on the wire)
        n0 = v.frames_drawn
        v.submit("select", "robot_2")
        wait_for(lambda: v.frames_drawn > n0 and v._job is None)
        pos = np.asarray(v.scene.bodies[0].batched_positions)
        np.testing.assert_allclose(pos, sim.world.positions(), atol=1e-5)
        np.testing.assert_allclose(np.asarray(v.scene.marker.position)[:2], sim.world.positions()[2, :2], atol=1e-6)
        assert f"step** {sim.k} /" in v.panel.status.content and "paused" in v.panel.status.content
        assert "robot_2" in v.panel.info.content and "HeadingMsg" in v.panel.messages.content
        assert v.panel.image.visible  # the forward camera's features are drawn
        assert v.trails.count > 1
        v.submit("reset")  # Reset view: trails start again from the present poses
        wait_for(lambda: v.trails.count == 1)
        assert sim.k == k1
        v.submit("play")
        wait_for(lambda: sim.k > k1 + 10)
    finally:
        bg.stop(v)
    assert v.closed  # Simulation.run closed its observers


def test_a_view_does_not_change_the_trajectories_and_frames_are_throttled():
    raw = viz_raw(steps=60)
    plain = Simulation(config.validate(raw))
    plain.run()
    sim, v = make(raw)
    sim.run()
    for a, b in zip(plain.world.states, sim.world.states):
        np.testing.assert_array_equal(a, b)
    # no browser connected: nothing is drawn but the first and the last frame
    assert v.frames_published == 2 and v.frames_drawn <= 2


def test_speed_one_keeps_real_time(raw):
    raw["sim"]["steps"] = 6
    sim, v = make(raw, speed=1.0)
    t0 = time.perf_counter()
    sim.run()
    # 6 ticks of 0.1 s at real time last at least 0.5 s (the first tick starts the clock)
    assert time.perf_counter() - t0 >= 0.5


def test_binds_localhost_and_reports_the_port_it_serves():
    busy = socket.socket()
    busy.bind(("127.0.0.1", 0))
    busy.listen()
    port = busy.getsockname()[1]
    try:
        v = LiveViewer(port=port)
        try:
            assert v.host == "127.0.0.1"
            assert v.port != port and v.url == f"http://127.0.0.1:{v.port}"
            with socket.create_connection(("127.0.0.1", v.port), timeout=2):
                pass
        finally:
            from swarm.viz.server import stop_server

            stop_server(v.server)
    finally:
        busy.close()


def test_cli_rejects_a_bad_view_option_in_one_line(capsys, tmp_path):
    from swarm.cli import main

    code = main(["run", "heading_consensus", "--view", "--port", str(free_port()), "--quiet", "--steps", "3",
                 "--out", str(tmp_path / "r"), "--set", "view.speed=-2"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and err[-1].startswith("swarm: error: view.speed: ")


def test_unknown_selected_agent_is_an_error(raw):
    raw["view"] = {"select": "robot_9"}
    with pytest.raises(config.ConfigError, match=r"^view\.select: no agent 'robot_9'"):
        config.validate(raw)  # the scenario's own view block: `swarm validate` says so
    del raw["view"]
    v = LiveViewer(port=free_port(), options={"select": "robot_9"})
    sim = Simulation(config.validate(raw), observers=[v])
    with pytest.raises(config.ConfigError, match=r"^view\.select: no agent 'robot_9'"):
        sim.reset()
    sim.close("error")
    assert v.closed


def test_landmarks_take_the_global_labels_of_the_features_that_saw_them():
    raw = viz_raw(n=3, steps=30)
    raw["comms"] = {"range": 10.0}
    g = raw["agents"][0]
    g.update(behaviour="data_association", params={"max_features": 64},
             sensors={"camera": g["sensors"]["camera"]}, init={"poses": [[0, -3, 1.57], [0.5, -3, 1.57], [-0.5, -3, 1.57]]})
    del g["goal"]
    sim, v = make(raw)
    seen = {}

    class Truth:
        def start(self, s):
            pass

        def record(self, r):
            if r.k == 0:
                seen.update({i: t["camera"]["ids"] for i, t in enumerate(r.truths)})

        def close(self, status):
            pass

    sim.observers.append(Truth())
    sim.run()
    assert all(d.info["done"] for d in v.last.decisions)
    lab = v._frame(v.last).labels
    ids = np.unique(np.concatenate(list(seen.values())))
    assert (lab[ids] >= 0).all() and (np.delete(lab, ids) == -1).all()
    for i, d in enumerate(v.last.decisions):  # noise-free descriptors: every feature agrees with its landmark
        m = len(seen[i][:64])
        np.testing.assert_array_equal(d.info["labels"][:m], lab[seen[i][:64]])


def test_every_robot_is_named_and_a_composite_shows_its_phase():
    import viz_behaviours  # noqa: F401 - registers t_viz_align_then_halt

    raw = viz_raw(n=3, steps=12)
    g = raw["agents"][0]
    g.update(behaviour="t_viz_align_then_halt", params={"after": 5, "heading_consensus": {"K": 0.4, "v": 0.3}})
    sim, v = make(raw)
    texts = []

    class Names:
        def start(self, s):
            pass

        def record(self, r):  # draw this step on the render thread (the only one that draws)
            n0 = v.frames_drawn
            v._publish(v._frame(r), force=True)
            wait_for(lambda: v.frames_drawn > n0)
            texts.append([h.text for h in v.scene.names])

        def close(self, status):
            pass

    sim.observers.append(Names())
    wait_for(lambda: v.frames_drawn == 1 and v._job is None)  # the first frame (no info yet: names alone)
    assert [h.text for h in v.scene.names] == ["robot_0", "robot_1", "robot_2"]
    sim.run()
    assert texts[0] == ["robot_0 · align", "robot_1 · align", "robot_2 · align"]
    assert texts[-1] == ["robot_0 · halt", "robot_1 · halt", "robot_2 · halt"]
    # the phase switches after the composite's 5th step: the label follows its info["phase"]
    assert [t[0] for t in texts].index("robot_0 · halt") == 5
    # a name follows its robot to within 5% of the robot's size (it moves when the robot has moved that far)
    np.testing.assert_allclose(np.asarray(v.scene.names[1].position)[:2], sim.world.positions()[1, :2], atol=0.05 * v.scene.size)
    md = info_markdown(v.last.decisions[0].info, v.phases[0])
    assert "| **phase** | **halt** (2 of 2) |" in md


def test_a_plain_behaviours_own_phase_key_is_not_a_composites_phase(raw):
    sim, v = make(raw)
    try:
        r = sim.step()
        wait_for(lambda: v._job is None)
        fr = v._frame(r)
        fr.info = [{**i, "phase": 1.0} for i in fr.info]  # e.g. servo_epipolar logs a "phase" of its own
        n0 = v.frames_drawn
        v._publish(fr, force=True)
        wait_for(lambda: v.frames_drawn > n0)
        assert [h.text for h in v.scene.names] == [f"robot_{i}" for i in range(5)]
        assert v.phases == [None]
    finally:
        sim.close("completed")


def test_layers_toggle_and_start_as_the_scenario_says(raw):
    raw["view"] = {"hide": ["trails", "frustums"]}
    raw["sim"]["steps"] = 100000
    sim, v = make(raw)
    assert not v.scene.layer["trails"].visible and not v.scene.layer["frustums"].visible
    assert not v.panel.layers["trails"].value and v.panel.layers["graph"].value
    assert set(v.panel.layers) == set(LAYERS) and v.panel.speed.value == "max"
    bg = Background(sim)
    try:
        wait_for(lambda: sim.k > 5)
        for name in ("graph", "frustums", "trails", "features", "names"):
            before = v.scene.layer[name].visible
            v.submit("layer", name, not before)
            v.submit("pause")  # a paused tick redraws at once for each command
            wait_for(lambda: v.scene.layer[name].visible == (not before) and v._job is None)
            v.submit("play")
        # a layer back on is drawn at once: the frustums follow the cameras of the present step
        wait_for(lambda: v.scene.visible["frustums"] and v.scene.frustums[0].visible)
    finally:
        bg.stop(v)


def test_the_view_stays_after_the_run_until_shut_down(raw):
    raw["sim"]["steps"] = 8
    sc = config.validate(raw)
    v = LiveViewer(port=free_port(), options={"speed": 0}, hold=True)
    sim = Simulation(sc, observers=[v])
    sim.run()
    try:
        assert v.closed and v.ended_status == "completed"
        with socket.create_connection(("127.0.0.1", v.port), timeout=2):
            pass  # a tab opened late still finds the view
        wait_for(lambda: v._job is None and "the run has ended" in v.panel.status.content)
        assert "step** 8 / 8" in v.panel.status.content
        v.submit("layer", "graph", False)
        v.submit("play")   # nothing to play: the run has ended
        v.submit("select", "robot_3")
        v.hold(seconds=0.6)
        wait_for(lambda: v._job is None and "robot_3" in v.panel.info.content)
        assert not v.scene.layer["graph"].visible and v.closed
    finally:
        v.shutdown()
    with pytest.raises(OSError):
        socket.create_connection(("127.0.0.1", v.port), timeout=2).close()


def test_without_hold_the_view_closes_with_the_run(raw):
    raw["sim"]["steps"] = 3
    sim, v = make(raw)
    sim.run()
    with pytest.raises(OSError):
        socket.create_connection(("127.0.0.1", v.port), timeout=2).close()


@pytest.mark.slow
def test_cli_holds_the_view_after_the_run_until_ctrl_c(tmp_path):
    import signal
    import subprocess
    import sys
    from pathlib import Path

    port = free_port()
    cmd = [sys.executable, "-m", "swarm.cli", "run", "heading_consensus", "--view", "--port", str(port), "--quiet",
           "--steps", "5", "--out", str(tmp_path / "run")]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=Path(__file__).parents[3])
    try:
        lines = []
        while not lines or "until Ctrl-C" not in lines[-1]:
            line = proc.stdout.readline()
            assert line, ("".join(lines), proc.stderr.read())
            lines.append(line)
        assert lines[-1] == f"live view: the run has ended; http://127.0.0.1:{port} stays up until Ctrl-C (--no-hold: exit at the end)\n"
        assert any(line.startswith("run log: ") for line in lines)  # the summary came first
        import urllib.request

        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=5) as page:  # a tab opened late
            assert page.status == 200 and b"<html" in page.read(2000).lower()
        assert proc.poll() is None
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0
        assert proc.stderr.read() == "" and proc.stdout.read() == ""
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_cli_no_hold_exits_at_the_end(tmp_path, capsys):
    from swarm.cli import main

    port = free_port()
    assert main(["run", "heading_consensus", "--view", "--no-hold", "--port", str(port), "--quiet", "--steps", "3",
                 "--out", str(tmp_path / "run")]) == 0
    out = capsys.readouterr().out
    assert f"live view: http://127.0.0.1:{port}" in out and "until Ctrl-C" not in out
    with pytest.raises(OSError):
        socket.create_connection(("127.0.0.1", port), timeout=2).close()


def test_the_desired_formation_of_a_formation_camera_is_drawn_where_its_goal_image_puts_the_robots():
    import msgspec

    raw = msgspec.to_builtins(config.load("flying_camera_formation", ["sim.steps=2"]))
    sim, v = make(raw)
    try:
        (h,) = v.scene.desired_formation
        form = np.asarray(raw["agents"][0]["sensors"]["camera"]["goal_formation"])
        np.testing.assert_allclose(np.asarray(h.batched_positions)[:, :2], form[:, :2], atol=1e-6)
    finally:
        sim.close("completed")
