"""The Lyapunov controller of 003 eqs. (46)-(50), on true measurements (estimation apart): the
paper variant as printed, and the project's default with the leader's motion as feed-forward."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from agents.multi.stereo_follower import StereoFollowerParams, lyapunov_law, relative_kinematics
from stereo_world import PROPERTY, scenario
from swarm.metrics.stereo_follow import closed_on_truth

P = StereoFollowerParams()


def test_table_3_gains_in_si():
    assert (P.d_d, P.k_ev, P.lambda_ev) == (0.5, 0.36, 5.0)  # 500 mm, 360 mm/s, 0.005 /mm
    assert math.isclose(P.k_ew, math.radians(10.0)) and math.isclose(P.lambda_ew, 0.1 * 180 / math.pi)
    assert math.isclose(P.k_ew * P.lambda_ew, 1.0)  # 10 deg/s * 0.1 /deg: the same 1 /s in any unit
    sc = scenario()
    fp = sc.agents[1].params
    assert math.isclose(fp["k_ew"], P.k_ew, rel_tol=1e-7) and math.isclose(fp["lambda_ew"], P.lambda_ew, rel_tol=1e-7)


@PROPERTY
@given(d=st.floats(0.2, 3.0), phi=st.floats(-0.6, 0.6))
def test_law_makes_the_error_dynamics_of_eq_45_and_V_decrease(d, phi):
    """With eq. (40), eq. (46) gives e_v_dot = -f_ev(e_v) and e_w_dot = -f_ew(e_w) (eq. 45)."""
    v, w = lyapunov_law(d, phi, P)
    d_dot, phi_dot = relative_kinematics(d, phi, v, w)
    e_v, e_w = P.d_d - d, -phi
    f_ev, f_ew = P.k_ev * math.tanh(P.lambda_ev * e_v), P.k_ew * math.tanh(P.lambda_ew * e_w)
    assert math.isclose(-d_dot, -f_ev, abs_tol=1e-12)
    assert math.isclose(-phi_dot, -f_ew, abs_tol=1e-12)
    V_dot = e_v * -d_dot + e_w * -phi_dot  # eq. (49)
    assert V_dot <= 0.0 and (V_dot < 0.0 or (e_v == 0.0 and e_w == 0.0))


def _static_leader(pose, variant):
    return scenario("stereo_follow_circle", "agents[0].params.segments=[{until: 1, v: 0.0, w: 0.0}]",
                    f"agents[0].init.poses=[[{pose[0]}, {pose[1]}, {pose[2]}]]", "sim.steps=200",
                    f"agents[1].params.variant={variant}")


STATIC_STARTS = ((1.5, 0.4, 0.3), (0.6, -0.2, -0.4), (2.2, -0.9, 0.0))


def test_static_leader_the_follower_converges_and_V_never_grows():
    """Eqs. (48)-(50) as printed (variant paper): V = (e_v^2 + e_w^2) / 2 never grows."""
    for pose in STATIC_STARTS:
        r = closed_on_truth(_static_leader(pose, "paper"))
        V = 0.5 * ((0.5 - r["d"]) ** 2 + r["phi"] ** 2)
        assert np.all(np.diff(V) <= 1e-12), pose
        assert abs(r["d"][-1] - 0.5) < 1e-3 and abs(r["phi"][-1]) < math.radians(0.1), pose


def test_static_leader_the_feedforward_finds_no_leader_motion():
    """The project variant behind a standing leader: the tracker's lead terms die out (what it
    estimates while the follower turns is the rig's own lever arm, see leader_tracker) and the
    follower settles at d_d on the axis as the paper's law does."""
    for pose in STATIC_STARTS:
        r = closed_on_truth(_static_leader(pose, "project"))
        assert abs(r["d"][-1] - 0.5) < 1e-3 and abs(r["phi"][-1]) < math.radians(0.1), pose
        assert abs(r["lead_d"][-1]) < 1e-3 and abs(r["lead_phi"][-1]) < 1e-3, pose


def test_moving_leader_the_law_lags_by_atanh_v_over_k_ev():
    """Eqs. (41)-(45) treat the leader as static; behind a leader driving straight at v_T the
    follower settles where v = v_T, i.e. e_v = -atanh(v_T / k_ev) / lambda_ev (125.4 mm at 200 mm/s):
    the law as written (variant paper) keeps a static distance error behind a moving leader."""
    sc = scenario("stereo_follow_circle", "agents[0].params.segments=[{until: 1000, v: 0.2, w: 0.0}]",
                  "sim.steps=200", "agents[1].params.variant=paper")
    r = closed_on_truth(sc)
    lag = math.atanh(0.2 / P.k_ev) / P.lambda_ev
    assert abs(r["d"][-1] - 0.5 - lag) < 1e-3
    assert abs(r["phi"][-1]) < 1e-6 and abs(r["v"][-1] - 0.2) < 1e-4


@pytest.mark.parametrize("controller", ["lyapunov", "fuzzy"])
@pytest.mark.parametrize("w_t", [0.0, math.radians(8.0), -math.radians(5.0)])
def test_feedforward_of_the_leader_motion_removes_the_static_error(controller, w_t):
    """The project variant (Kalman feed-forward, agents.multi.leader_tracker) on true
    measurements: behind a straight, circling or right-turning leader at 200 mm/s the follower
    holds d_d and points at the target, and its lead terms are the leader's: L_d = v cos(phi) once
    d is constant (eq. 40 with the lead term, d_dot = 0)."""
    sc = scenario("stereo_follow_circle", f"agents[0].params.segments=[{{until: 1000, v: 0.2, w: {w_t}}}]",
                  "sim.steps=200", f"agents[1].params.controller={controller}")
    r = closed_on_truth(sc)
    late = r["t"] >= 30.0
    assert np.max(np.abs(r["d"][late] - 0.5)) < 1e-4
    assert np.max(np.abs(r["phi"][late])) < math.radians(0.01)
    assert np.allclose(r["lead_d"][late], r["v"][late] * np.cos(r["phi"][late]), atol=1e-4)


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["lyapunov", "fuzzy"])
def test_sinusoidal_leader_on_truth_both_variants(controller):
    """The whole sinusoidal run of Table 1 (412 s, the turn reversing at 200 s) on true
    measurements: the paper variant trails by about 115-120 mm throughout, the project's holds
    d_d within 2 mm, the reversal included (1.2 mm measured)."""
    out = {}
    for variant in ("paper", "project"):
        r = closed_on_truth(scenario("stereo_follow_sine", f"agents[1].params.controller={controller}",
                                     f"agents[1].params.variant={variant}"))
        m = (r["t"] >= 30.0) & (r["t"] < 412.0)
        out[variant] = r["d"][m] - 0.5
    assert np.all(out["paper"] > 0.09) and np.all(out["paper"] < 0.13)
    assert np.max(np.abs(out["project"])) < 0.002
