"""The world's body-validity hook: nothing passes through the ground, a flipped quadrotor or a
non-finite state is halted with its reason, and the tick stops the agent (an event; the run
stops under on_agent_failure: stop)."""

from __future__ import annotations

import msgspec
import numpy as np
import pytest

from agents.base import Behaviour, Decision
from swarm.registry import register_behaviour
from swarm.runtime.events import BODY_HALTED
from swarm.world.bodies import make_body
from swarm.world.landmarks import Landmarks
from swarm.world.state import Group, World


def world_of(kind: str, params: dict, poses) -> World:
    body = make_body(kind, params)
    x = body.initial_state(np.asarray(poses, float))
    return World(groups=(Group("a", body, len(x), 0),), states=(x,), landmarks=Landmarks(np.zeros((0, 3)), np.zeros((0, 8)), np.zeros(0, int)))


def run(w: World, action, steps: int, dt: float = 0.01):
    zs = []
    for _ in range(steps):
        w = w.step([np.asarray(action, float)] * w.n_agents, dt)
        zs.append(w.positions()[:, 2].copy())
    return w, np.array(zs)


def test_falling_quadrotor_rests_on_the_ground_at_the_crossing():
    w = world_of("quadrotor", {"input": "thrust"}, [[1.0, 2.0, 3.0, 0.4]])
    w, z = run(w, [0.0, 0, 0, 0], 100)  # no thrust: free fall from 3 m, t = sqrt(0.6) = 0.775 s
    assert z.min() == 0.0 and np.flatnonzero(z[:, 0] == 0.0)[0] == 77
    assert list(w.faults) == [0] and w.faults[0].startswith("below the ground")
    x = w.states[0][0]
    assert np.allclose(x[:2], [1.0, 2.0]) and np.all(x[3:6] == 0) and np.all(x[15:18] == 0)
    held, _ = run(w, [100.0, 5, 5, 5], 20)  # full thrust and torques: a halted body stays put
    assert np.array_equal(held.states[0], w.states[0]) and held.faults == w.faults


def test_flipped_quadrotor_is_halted_at_its_last_upright_state():
    w = world_of("quadrotor", {"input": "thrust"}, [[0.0, 0.0, 10.0, 0.0], [3.0, 0.0, 10.0, 0.0]])
    u = [np.array([15.0, 20.0, 0, 0]), np.array([15.0, 0, 0, 0])]  # agent 0 rolls hard, agent 1 hovers
    for _ in range(100):
        w = w.step(u, 0.01)
    assert list(w.faults) == [0] and w.faults[0].startswith("flipped")
    R = w.states[0][0, 6:15].reshape(3, 3)
    assert R[2, 2] >= 0.0  # held upright-side of the flip
    assert np.allclose(w.positions()[1], [3.0, 0.0, 10.0])


@pytest.mark.parametrize("kind,params,pose,action", [
    ("flying_camera", {}, [0.0, 0.0, 0.5, 0.0], [0.0, 0.0, -1.0, 0.0]),
    ("free_camera", {}, [0.0, 0.0, 0.5, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0, 0.0, 0.0]),
])
def test_every_flying_body_stops_at_the_ground(kind, params, pose, action):
    w, z = run(world_of(kind, params, [pose]), action, 100, dt=0.03)
    assert z.min() == 0.0 and w.faults[0].startswith("below the ground")


def test_ground_robots_and_a_world_without_ground_are_never_halted():
    w, _ = run(world_of("unicycle", {}, [[0.0, 0.0, 0.0]]), [1.0, 1.0], 50)
    assert not w.faults
    sky = world_of("flying_camera", {}, [[0.0, 0.0, 0.5, 0.0]])
    from dataclasses import replace

    w, z = run(replace(sky, ground=None), [0.0, 0.0, -1.0, 0.0], 100, dt=0.03)
    assert not w.faults and z.min() < -2.0


def test_non_finite_state_is_halted():
    body = make_body("unicycle", {})
    why = body.invalid(np.array([[0.0, np.nan, 0.0], [0.0, 0.0, 0.0]]), 0.0)
    assert list(why) == ["non-finite state", ""]
    assert body.invalid(np.zeros((3, 3)), 0.0) is None


@register_behaviour
class Descend(Behaviour):
    """A flying camera: agent ``victim`` descends at 1 m/s, the others hold still."""

    name = "test_descend"

    class Params(msgspec.Struct, forbid_unknown_fields=True):
        victim: int = 0

    def step(self, obs, inbox):
        return Decision(action=np.array([0.0, 0.0, -1.0 if self.spec.index == self.params.victim else 0.0, 0.0]))


def descend_raw(on_failure: str) -> dict:
    return {"name": "descend", "seed": 0, "sim": {"dt": 0.1, "steps": 20, "on_agent_failure": on_failure},
            "agents": [{"group": "cam", "count": 2, "behaviour": "test_descend", "body": {"kind": "flying_camera"},
                        "init": {"poses": [[0.0, 0.0, 0.45, 0.0], [1.0, 0.0, 0.45, 0.0]]}}]}


def test_tick_records_the_halt_and_stops_the_run(tmp_path):
    from swarm import config
    from swarm.runtime import AgentFailed, RunLog, Simulation, load_run

    sim = Simulation(config.validate(descend_raw("stop")), observers=[RunLog(tmp_path / "r", flush_every=1)])
    with pytest.raises(AgentFailed, match=r"^agent cam_0 halted at step 4: below the ground"):
        sim.run()
    r = load_run(tmp_path / "r")
    assert r.summary["status"] == "agent_failed"
    assert [(e["k"], e["agent"]) for e in r.events] == [(4, "cam_0")] and BODY_HALTED.fields(r.events[0]["event"])["reason"].startswith("below")
    z = r.states("cam")[:, 0, 2]
    assert z.min() == 0.0 and z[-1] == 0.0  # the step of the contact is recorded: at rest on the ground


def test_tick_carries_on_without_the_halted_agent():
    from swarm import config
    from swarm.runtime import Simulation

    sim = Simulation(config.validate(descend_raw("continue")))
    sim.reset()
    halts = []
    for _ in range(20):
        r = sim.step()
        halts += [(r.k, a) for a, e in r.events if BODY_HALTED.matches(e)]
    sim.close()
    assert halts == [(4, "cam_0")]  # once
    assert list(sim.active) == [False, True] and list(sim.executor.active) == [False, True]
    assert np.allclose(sim.world.positions(), [[0.0, 0.0, 0.0], [1.0, 0.0, 0.45]])
