import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from agents.vision.kalman import (
    KalmanFilter,
    scalar_predictor_gain,
    scalar_predictor_variance,
    two_sensor_fuse,
    two_sensor_gains,
)
from vision_synth import PROPERTY

pos = st.floats(0.05, 10.0)


@PROPERTY
@given(st.floats(-2, 2), st.floats(0.1, 3), pos, pos, pos)
def test_filter_matches_scalar_closed_forms(A, H, P, Q, R):
    kf = KalmanFilter(A=[[A]], H=[[H]], Q=[[Q]], R=[[R]])
    x0, z = 0.7, 1.9
    xc, Pc = kf.correct([x0], [[P]], [z])
    xp, Pp = kf.predict(xc, Pc)
    K = scalar_predictor_gain(A, H, P, R)
    # one-step predictor of 004: x_{k+1} = A x + K (z - H x)
    assert np.isclose(xp[0], A * x0 + K * (z - H * x0))
    assert np.isclose(Pp[0, 0], scalar_predictor_variance(A, H, P, Q, R))
    # the gain minimises P_{k+1} = (A - K H)^2 P + Q + K^2 R
    f = lambda k: (A - k * H) ** 2 * P + Q + k * k * R  # noqa: E731
    assert f(K) <= min(f(K + 1e-3), f(K - 1e-3))
    assert np.isclose(f(K), Pp[0, 0])


@PROPERTY
@given(pos, st.floats(0.1, 5), st.floats(0.1, 5))
def test_two_sensor_fusion_gains_and_variance(P, s1, s2):
    kf = KalmanFilter(A=[[1.0]], H=[[1.0], [1.0]], Q=[[0.0]], R=np.diag([s1**2, s2**2]))
    K = kf.gain([[P]])
    K1, K2 = two_sensor_gains(P, s1, s2)
    assert np.allclose(K.ravel(), [K1, K2])
    x, Pf = two_sensor_fuse(0.0, P, 1.0, 2.0, s1, s2)
    xm, Pm = kf.correct([0.0], [[P]], [1.0, 2.0])
    assert np.isclose(x, xm[0]) and np.isclose(Pf, Pm[0, 0])
    assert Pf < s1**2 and Pf < s2**2 and Pf < P
    assert np.isclose(1 / Pf, 1 / P + 1 / s1**2 + 1 / s2**2)


def test_filter_tracks_constant_velocity_target():
    rng = np.random.default_rng(0)
    dt = 0.1
    kf = KalmanFilter(A=[[1, dt], [0, 1]], H=[[1, 0]], Q=np.diag([1e-5, 1e-4]), R=[[0.25]])
    x_true = np.array([0.0, 1.0])
    x, P = np.zeros(2), np.eye(2) * 10
    errs = []
    for _ in range(300):
        x_true = kf.A @ x_true
        z = kf.H @ x_true + rng.normal(0, 0.5, 1)
        x, P = kf.predict(x, P)
        x, P = kf.correct(x, P, z)
        errs.append(abs(x[0] - x_true[0]))
    assert np.mean(errs[-100:]) < 0.5 * 0.5  # better than the raw measurements
    assert abs(x[1] - 1.0) < 0.1


def test_invalid():
    with pytest.raises(ValueError, match="shapes"):
        KalmanFilter(A=np.eye(2), H=[[1, 0, 0]], Q=np.eye(2), R=[[1]])
    kf = KalmanFilter(A=[[1]], H=[[1]], Q=[[1]], R=[[1]])
    with pytest.raises(ValueError, match="NaN"):
        kf.correct([0.0], [[1.0]], [np.nan])
    with pytest.raises(ValueError, match="> 0"):
        two_sensor_gains(1.0, 0.0, 1.0)
