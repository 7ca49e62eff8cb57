"""Homography control with FoV constraints (000, "Visual control with FoV constraints"): the 3-step
and 5-step switched laws reach the goal, in the slides' step order, and never lose a target point."""

from __future__ import annotations


import msgspec
import numpy as np
import pytest

from servo_fixtures import run


def _final_errors(tr, goal=(0.0, 0.0, 0.0)):
    s = tr.states[-1]
    pos = np.hypot(s[:, 0] - goal[0], s[:, 1] - goal[1])
    head = np.degrees(np.abs(np.arctan2(np.sin(s[:, 2] - goal[2]), np.cos(s[:, 2] - goal[2]))))
    return pos, head


def _step_sequence(tr, agent: str) -> list[int]:
    """The steps the law entered, in order, from its typed info["step"] (the first one excluded)."""
    i = int(agent.rsplit("_", 1)[1])
    steps = [int(s) for s in tr.info_of(i, "step") if np.isfinite(s)]
    return [b for a, b in zip(steps, steps[1:]) if b != a]


@pytest.mark.slow
def test_three_step_converges_in_order_and_keeps_the_target_in_view():
    """Three starts, the third on the goal's optical axis (5 cm off), where the slide's f has a double
    root (the singular start): all end within 2 cm and 1 deg, steps 1 -> 2 -> 3."""
    tr = run("servo_fov_3step")
    pos, head = _final_errors(tr)
    assert np.all(pos < 0.02) and np.all(head < 1.0), (pos, head)
    for j in range(3):
        assert _step_sequence(tr, f"robot_{j}") == [2, 3]
    assert tr.metric("fov_violations").max() == 0
    assert tr.metric("fov_min_margin").min() > 0


@pytest.mark.slow
def test_five_step_converges_through_the_subgoals_and_keeps_the_target_in_view():
    tr = run("servo_fov_5step")
    pos, head = _final_errors(tr)
    assert np.all(pos < 0.02) and np.all(head < 1.0), (pos, head)
    for j in range(3):
        assert _step_sequence(tr, f"robot_{j}") == [2, 3, 4, 5]
    assert tr.metric("fov_violations").max() == 0
    # the T-curves hold the target at the image edge: the margin gets close to the planned one
    assert tr.metric("fov_min_margin").min() < 80


def test_three_step_from_the_five_step_starts_loses_the_target():
    """Why the 5-step exists: from 40-50 deg around the target, rotating to the goal and driving
    straight takes target points out of the image (the 3-step alone: ``choose`` off, else it hands
    these starts to the 5-step)."""
    tr = run("servo_fov_5step", "agents[0].behaviour=servo_fov_3step", "agents[0].params={}",
             "agents[0].params.choose=false", "sim.steps=500")
    assert tr.metric("fov_violations").max() > 0


@pytest.mark.slow
def test_three_step_with_pixel_noise():
    """0.5 px noise on the 40 target points: within 3 cm and 1 deg (measured: 1.5 cm, 0.25 deg)."""
    tr = run("servo_fov_3step", "agents[0].sensors.camera.noise_px=0.5")
    pos, head = _final_errors(tr)
    assert np.all(pos < 0.03) and np.all(head < 1.0), (pos, head)
    assert tr.metric("fov_violations").max() == 0


def test_no_goal_image_is_a_clear_error():
    from swarm.config import ConfigError, load

    with pytest.raises(ConfigError, match=r"^agents\[0\] \(group robot, servo_fov_3step\): needs a goal view"):
        load("servo_fov_3step", ["agents[0].goal=null"])


# -- the phase tables, against exact planar-motion homographies (no closed loop) --------------

@pytest.fixture(scope="module")
def fov_spec():
    """The 5-step scenario's robot (goal image of the 40-point target) and a camera reading at a
    deck pose (x/d, z/d, phi): the goal pixels moved by the exact planar-motion H at that pose."""
    import swarm
    from agents.observations import CameraReading
    from agents.vision.homography import planar_motion_homography
    from swarm.runtime import Simulation

    sim = Simulation(swarm.load("servo_fov_5step", ["agents[0].count=1", "agents[0].init.poses=[[0.7, 1.93, -0.55]]"]))
    spec = sim.reset()[0]
    sim.close("completed")
    g = spec.goal_views[0]["camera"]
    K = np.asarray(g.K, float)
    goal = np.column_stack([np.asarray(g.uv, float) - K[:2, 2], np.ones(len(g.uv))])

    def reading(x: float, z: float, phi: float) -> CameraReading:
        q = goal @ planar_motion_homography(x, z, phi, np.array([0.0, 0.0, -1.0]), 1.0, K[0, 0], K[1, 1]).T
        return CameraReading(uv=q[:, :2] / q[:, 2:] + K[:2, 2], desc=g.desc, K=g.K, size=g.size)

    return spec, reading


def _drive(fov_spec, cls, poses, **params):
    """Step a fresh law (no search, no choice of scheme, no low-pass) through the poses: its
    decisions and the behaviour."""
    from agents.observations import Observation

    spec, reading = fov_spec
    beh = cls()
    beh.reset(msgspec.structs.replace(spec, params={**spec.params, "search": False, "choose": False, "smooth": 1.0,
                                                    **params}), np.random.default_rng(0))
    return [beh.step(Observation(k=k, t=0.05 * k, readings={"camera": reading(*q)}), []) for k, q in enumerate(poses)], beh


START = (-0.643, 0.233)   # the scenario's first start (0.70, 1.93) m in the goal camera's frame, units of d = 3 m


def _steps(ds):
    return [int(d.info["step"]) for d in ds], [len(d.events) for d in ds]


def _corrected_bearing(beh, p: np.ndarray, which: int) -> float:
    """The T-curve bearing of steps 2 (which=1) and 4 (which=2) at p, by the docstrings' formula:
    b (1 -+ clip(k_path (ln r - ln r_spiral(alpha)), +-atan(margin_px / ax) / beta))."""
    pl, prm = beh.plan, beh.params
    s, k = np.sign(pl.alpha0 - pl.alpha_G), 1.0 / np.tan(pl.beta)
    q = p - pl.O
    alpha = pl.alpha_G + np.arctan2(np.sin(np.arctan2(q[1], q[0]) - pl.alpha_G), np.cos(np.arctan2(q[1], q[0]) - pl.alpha_G))
    ln_ref = np.log(pl.r_I) + s * k * (alpha - pl.alpha_I) if which == 1 else np.log(np.hypot(*pl.O)) - s * k * (alpha - pl.alpha_G)
    lim = np.arctan(prm.margin_px / beh.ax) / pl.beta
    c = float(np.clip(prm.k_path * (np.log(np.hypot(*q)) - ln_ref), -lim, lim))
    return pl.side1 * pl.beta * (1.0 - c) if which == 1 else -pl.side1 * pl.beta * (1.0 + c)


def test_five_step_phase_table_transitions_and_sub_goals(fov_spec):
    """FovHomography5.PHASES as documented: 1 -> 2 when the heading shows O at the first T-curve's
    bearing (the plan said on entering 2), 2 -> 3 at the meeting point I (h33 = h33^G2), 3 -> 4 with
    O at the second T-curve's bearing, 4 -> 5 at the goal's position; one line per switching tick;
    the logged sub-goals are the entries of H at the documented poses (off the spirals, 10% farther
    from O, steps 2 and 4 aim at the corrected bearings)."""
    from agents.servo.fov_homography import FovHomography5, subgoal_entries, t_curve_heading

    xz0 = np.array(START)
    ds, beh = _drive(fov_spec, FovHomography5, [(*START, -0.55)])
    pl, n, ax, ay = beh.plan, beh.n, beh.ax, beh.ay
    b1, b2 = pl.side1 * pl.beta, -pl.side1 * pl.beta
    on_1 = t_curve_heading(xz0, pl.O, b1)
    off_1, off_2 = pl.O + 1.1 * (xz0 - pl.O), pl.O + 1.1 * (pl.I - pl.O)
    poses = [(*START, -0.55), (*START, on_1), (*off_1, on_1), (*pl.I, t_curve_heading(pl.I, pl.O, b1)),
             (*pl.I, t_curve_heading(pl.I, pl.O, b2)), (*off_2, t_curve_heading(off_2, pl.O, b2)),
             (0.0, 0.0, 0.2), (0.0, 0.0, 0.0)]
    ds, beh = _drive(fov_spec, FovHomography5, poses)
    assert _steps(ds) == ([1, 2, 2, 3, 4, 4, 5, 5], [0, 2, 0, 1, 1, 0, 1, 0])
    assert "plan" in ds[1].events[0]

    def h13_at(p, bearing):
        return subgoal_entries(p, t_curve_heading(p, pl.O, bearing), n, ax, ay)[1]

    assert ds[0].info["h13_goal"] == pytest.approx(h13_at(xz0, b1), abs=1e-6)
    assert ds[1].info["h33_goal"] == pytest.approx(subgoal_entries(pl.I, t_curve_heading(pl.I, pl.O, b1), n, ax, ay)[2], abs=1e-9)
    assert ds[2].info["h13_goal"] == pytest.approx(h13_at(off_1, _corrected_bearing(beh, off_1, 1)), abs=1e-6)
    assert ds[3].info["h13_goal"] == pytest.approx(h13_at(pl.I, b2), abs=1e-6)
    assert ds[5].info["h13_goal"] == pytest.approx(h13_at(off_2, _corrected_bearing(beh, off_2, 2)), abs=1e-6)
    assert abs(ds[2].info["h13_goal"] - h13_at(off_1, b1)) > 10 and abs(ds[5].info["h13_goal"] - h13_at(off_2, b2)) > 10  # px
    v = [float(d.action[0]) for d in ds]
    assert v[0] == v[3] == v[6] == 0.0 and v[1] > 0 and v[4] < 0      # rotations in place, forward on 2, backward on 4
    assert ds[6].action[1] < 0 and np.array_equal(ds[7].action, [0.0, 0.0])   # G5 turns back to phi = 0, then rests
    assert np.isnan(ds[4].info["h33_goal"]) and np.isnan(ds[7].info["h13_goal"])  # not computed in those phases

    # a tick may cross several phases: from 3, at the goal with O at the second bearing, 3 -> 4 -> 5, one line
    at_goal = (0.0, 0.0, t_curve_heading(np.zeros(2), pl.O, b2))
    ds, _ = _drive(fov_spec, FovHomography5, [poses[0], poses[1], poses[3], at_goal])
    assert _steps(ds) == ([1, 2, 3, 5], [0, 2, 1, 1])


def test_five_step_approach_phase_until_the_spirals_meet(fov_spec):
    """Phase 0: from 1.5 d behind the goal on its axis the spirals do not meet: info step 0, said once;
    the start is then the mean of the last approach position and the next ones, so step 1 begins on
    the second tick at a start with a plan. With ``approach`` off (paper) the law stops and says why."""
    from agents.servo.fov_homography import FovHomography5

    behind = (0.0, -1.5, 0.0)
    ds, _ = _drive(fov_spec, FovHomography5, [behind, behind, (*START, 0.0), (*START, 0.0)])
    assert _steps(ds) == ([0, 0, 0, 1], [1, 0, 0, 0])
    assert ds[0].action[0] > 0                       # towards the target, farther from it than the goal
    ds, _ = _drive(fov_spec, FovHomography5, [behind, behind], approach=False)
    assert _steps(ds) == ([1, 1], [1, 1]) and all(np.array_equal(d.action, [0.0, 0.0]) for d in ds)


def test_three_step_phase_table_transitions(fov_spec):
    """FovHomography3.PHASES: 1 -> 2 with the goal on the optical axis line (e_a = 0), 2 -> 3 at the
    goal's position (h11 = h33), one line per phase entered (1 -> 2 -> 3 in one tick: two)."""
    from agents.servo.fov_homography import FovHomography3

    facing = float(np.arctan2(START[0], -START[1]))   # forward (-sin phi, cos phi) along -p: the goal ahead
    ds, _ = _drive(fov_spec, FovHomography3, [(*START, 0.0), (*START, facing), (0.0, 0.0, 0.2), (0.0, 0.0, 0.0)])
    assert _steps(ds) == ([1, 2, 3, 3], [0, 1, 1, 0])
    assert ds[0].action[0] == 0.0 and ds[1].action[0] > 0 and ds[2].action[1] < 0
    assert np.array_equal(ds[3].action, [0.0, 0.0])
    ds, _ = _drive(fov_spec, FovHomography3, [(*START, 0.0), (0.0, 0.0, 0.2)])
    assert _steps(ds) == ([1, 3], [0, 2])
