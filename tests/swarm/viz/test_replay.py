"""Replay shows the poses, graph and info of the log at a chosen step, exactly as the run had
them (captured from the live simulation), and its controls move through the log."""

from __future__ import annotations

import numpy as np

from swarm import config
from swarm.runtime.runlog import RunLog
from swarm.runtime.tick import Simulation
from swarm.viz.replay import Replayer, replay
from swarm.viz.geometry import edge_states

from viz_support import free_port, viz_raw


class Capture:
    def start(self, sim):
        self.poses, self.edges, self.dropped, self.info = {}, {}, {}, {}

    def record(self, r):
        self.poses[r.k] = r.world.poses()
        self.edges[r.k] = r.graph.edges.copy()
        self.dropped[r.k] = np.asarray(r.links.dropped).reshape(-1, 2)
        self.info[r.k] = [dict(d.info) for d in r.decisions]

    def close(self, status):
        pass


def test_replay_shows_the_logged_poses_at_a_chosen_step(tmp_path):
    import viser.transforms as vtf

    raw = viz_raw(steps=30)
    cap = Capture()
    sim = Simulation(config.validate(raw), observers=[RunLog(tmp_path / "run", 1, 10), cap])
    sim.run()
    r = Replayer(tmp_path / "run", port=free_port(), options={"trail": 5})
    try:
        assert r.rows == 31 and r.k[0] == -1
        for k in (0, 17, 29):
            r.seek(k + 1)  # row 0 is the initial state
            fr = r.frame_at(r.row)
            assert fr.k == k
            pos = np.asarray(r.scene.bodies[0].batched_positions, float)
            R = vtf.SO3(np.asarray(r.scene.bodies[0].batched_wxyzs, float)).as_matrix()
            np.testing.assert_allclose(pos, cap.poses[k][:, :3, 3], atol=1e-5)
            np.testing.assert_allclose(R, cap.poses[k][:, :3, :3], atol=1e-5)
            np.testing.assert_array_equal(fr.edges, cap.edges[k])
            want = edge_states(cap.edges[k], [], cap.dropped[k])
            got = edge_states(fr.edges, fr.delivered, fr.dropped)
            for state in want:
                np.testing.assert_array_equal(got[state], want[state])
            assert fr.info[3]["w"] == cap.info[k][3]["w"]
            assert len(fr.trails) == min(5, r.row + 1) and np.allclose(fr.trails[-1], cap.poses[k][:, :3, 3])
        # controls: step, reset, seek and play to the end
        r.seek(10)
        r.apply(("step",))
        assert r.row == 11 and not r.playing
        r.apply(("reset",))
        assert r.row == 0
        r.apply(("seek", 25))
        assert r.row == 25
        r.apply(("speed", 0.0))
        r.apply(("play",))
        for _ in range(10):
            r.tick()
        assert r.row == 30 and not r.playing
        assert "row 31 / 31" in r.panel.status.content
        assert r.panel.time.value == 31  # the slider counts rows from 1, as the status line does
    finally:
        r.close()


def test_replay_without_view_prints_the_log(tmp_path, capsys):
    raw = viz_raw(steps=12)
    sim = Simulation(config.validate(raw), observers=[RunLog(tmp_path / "run", 1, 5)])
    sim.run()
    assert replay(tmp_path / "run", view=False) == 0
    out = capsys.readouterr().out
    final = sim.world.states[0]
    assert "tiny_view: 13 rows" in out and "status completed" in out
    row = next(line.split() for line in out.splitlines() if line.startswith("robot_4 "))
    np.testing.assert_allclose([float(row[1]), float(row[2])], final[4, :2], rtol=1e-3)  # x [m], y [m] to 4 digits
    assert "x [m]" in out and "yaw [deg]" in out
