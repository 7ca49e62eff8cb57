"""The live viewer as an observer: pause blocks the tick, Step releases exactly one, the scene
shows the simulation's poses, the viewer does not change trajectories, it binds 127.0.0.1 and
reports the port it really serves."""

from __future__ import annotations

import socket
import time

import numpy as np
import pytest

from swarm import config
from swarm.runtime.tick import Simulation
from swarm.viz.live import LiveViewer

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
    t0 = time.perf_counter()
    sim.run()
    dt = time.perf_counter() - t0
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
            from swarm.viz.live import stop_server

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
    v = LiveViewer(port=free_port())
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
