"""The follower behaviour: target lost / regained events, stopping, actions, reset checks."""

import math

import numpy as np
import pytest

from agents.base import AgentSpec
from agents.events import LEADER_LOST, TARGET_ACQUIRED, TARGET_REGAINED
from agents.multi.stereo_follower import StereoFollower, lyapunov_law, wheel_speeds
from agents.multi.stereo_leader import LeaderSegment, StereoLeader, leader_command
from agents.observations import Observation
from stereo_world import scenario, stereo_at, true_d_phi
from swarm import config
from swarm.requirements import body_record, sensor_records


def _spec(sc, **params):
    g = sc.agents[1]
    return AgentSpec(id="follower_0", index=1, group="follower", behaviour="stereo_follower", dt=sc.sim.dt,
                     body=body_record(g), sensors=sensor_records(g), params={**g.params, **params})


def _obs(k, leader):
    return Observation(k=k, t=0.3 * k, readings={"stereo": stereo_at(leader, seed=k)})


def test_lost_stops_and_says_so_regained_tracks_again():
    sc = scenario()
    beh = StereoFollower()
    beh.reset(_spec(sc), np.random.default_rng(0))
    seen, behind = (1.2, 0.1, 0.0), (-1.0, 0.0, 0.0)
    d0 = beh.step(_obs(0, seen), [])
    assert len(d0.events) == 1 and TARGET_ACQUIRED.matches(d0.events[0])
    d, phi = true_d_phi(seen)
    v, w = lyapunov_law(d, phi, beh.params)
    body = sc.agents[1].body
    assert np.allclose(d0.action, wheel_speeds(v, w, body["wheel_radius"], body["axle_length"]), rtol=0.05, atol=0.05)
    lost = beh.step(_obs(1, behind), [])
    assert np.array_equal(lost.action, [0.0, 0.0])
    assert len(lost.events) == 1 and LEADER_LOST.matches(lost.events[0])
    assert lost.info["found"] == 0.0 and math.isnan(lost.info["d"])
    again = beh.step(_obs(2, behind), [])
    assert again.events == [] and np.array_equal(again.action, [0.0, 0.0])  # said once
    back = beh.step(_obs(3, seen), [])
    assert len(back.events) == 1 and abs(TARGET_REGAINED.fields(back.events[0])["d"] - d) < 0.01
    assert back.info["found"] == 1.0 and abs(back.info["d"] - d) < 0.01 and np.any(back.action != 0)
    assert (back.info["lead_d"], back.info["lead_phi"]) == (0.0, 0.0)  # the tracker forgot the leader: at rest again
    assert beh.step(_obs(4, seen), []).events == []


def test_validate_refuses_a_follower_without_images():
    with pytest.raises(config.ConfigError, match=r"^agents\[1\] \(group follower, stereo_follower\): needs stereo rig sensor "
                                                 r"\(params.sensor = 'eyes'\); the group's sensors: odometry \(odometry\), stereo \(stereo\)$"):
        config.load("stereo_follow_circle", ["agents[1].params.sensor=eyes"])
    with pytest.raises(config.ConfigError, match=r"needs sensors.stereo.render: true \(it works from images\)$"):
        config.load("stereo_follow_circle", ["agents[1].sensors.stereo.render=false"])


def test_leader_schedules_of_the_paper_tables():
    sine = scenario("stereo_follow_sine").agents[0].params["segments"]
    segs = [LeaderSegment(**s) for s in sine]
    assert leader_command(10.0, segs) == (0.2, pytest.approx(math.radians(5)))
    assert leader_command(199.9, segs)[1] > 0 and leader_command(200.1, segs)[1] < 0
    assert leader_command(411.9, segs) == (0.2, pytest.approx(-math.radians(5)))
    assert leader_command(412.1, segs) == (0.0, 0.0)
    circle = [LeaderSegment(**s) for s in scenario().agents[0].params["segments"]]
    assert leader_command(300.0, circle) == (0.2, pytest.approx(math.radians(8)))
    leader = StereoLeader()
    g = scenario().agents[0]
    leader.reset(AgentSpec(id="leader_0", index=0, group="leader", behaviour="stereo_leader", dt=0.3,
                           body=body_record(g), sensors={}, params=dict(g.params)), np.random.default_rng(0))
    dec = leader.step(Observation(k=0, t=0.0, readings={}), [])
    assert np.allclose(dec.action, [0.2, math.radians(8)]) and dec.outbox == []


def test_variants_resolve_their_choices_and_explicit_choices_win():
    from agents.multi.stereo_follower import StereoFollowerParams
    from swarm.config import ConfigError, load

    project, paper = StereoFollowerParams(), StereoFollowerParams(variant="paper")
    assert (project.variant, project.feedforward, project.centre, project.row_check) == ("project", "kalman", "blob", True)
    assert (paper.feedforward, paper.centre, paper.row_check) == ("none", "hough", False)
    mixed = StereoFollowerParams(variant="paper", centre="blob", feedforward="kalman")
    assert (mixed.feedforward, mixed.centre, mixed.row_check) == ("kalman", "blob", False)
    sc = load("stereo_follow_sine", ["agents[1].params.variant=paper"])
    assert sc.agents[1].params["feedforward"] == "none" and sc.agents[1].params["centre"] == "hough"
    with pytest.raises(ConfigError) as e:
        load("stereo_follow_circle", ["agents[1].params.variant=faithful"])
    assert "\n" not in str(e.value) and "agents[1].params.variant" in str(e.value)
