"""The derived terms of the 001 backstepping (eqs 14-25, appendix) against finite differences of
the closed loop, and the stability conditions (30)-(33)."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from agents.servo.uav_adaptive import Gains, check_stability, omega_rate
from uav_closed_loop import PaperLoop, circle_eps_d

RHO_DOT = 0.07  # an arbitrary rho_hat rate: A multiplies it (eq 19)


def random_loop(seed: int, x_term: str = "derived") -> PaperLoop:
    rng = np.random.default_rng(seed)
    g = Gains(2.5, 1.2, 2.0, 1.5, 10.0, 0.05, 0.1, x_term)
    L = PaperLoop(rng.normal(size=3) * 0.5 + [0, 0, -2], g, 2.5, rho_dot_override=RHO_DOT)
    from swarm.world.so3 import expm_so3

    s = L.s.copy()
    s[3:6] = rng.normal(size=3) * 0.5
    s[6:15] = expm_so3(rng.normal(size=3) * 0.3).ravel()
    s[15:18] = rng.normal(size=3) * 0.3
    s[18], s[19], s[20] = 14.0 + rng.normal(), 3.5 + rng.normal() * 0.3, 0.3 + 0.05 * rng.normal()
    L.s = s
    return L


def covariant_fd(L: PaperLoop, key: str, t: float, h: float = 1e-4) -> tuple[np.ndarray, dict]:
    """D x = x_dot + Omega x x of a law quantity along the exact flow (RK4 over +-h)."""

    def flow(s, dt):
        k1 = L.rates(s, t)
        k2 = L.rates(s + dt / 2 * k1, t + dt / 2)
        k3 = L.rates(s + dt / 2 * k2, t + dt / 2)
        k4 = L.rates(s + dt * k3, t + dt)
        return s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    q0 = L.law(L.s, t)
    qp, qm = L.law(flow(L.s, h), t + h), L.law(flow(L.s, -h), t - h)
    Om = L.s[15:18]
    val = (qp[key] - qm[key]) / (2 * h)
    return (val + np.cross(Om, q0[key])) if np.ndim(val) else val, q0


@settings(max_examples=8, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.0, 10.0))
def test_delta_dynamics_eqs_14_18(seed, t):
    L = random_loop(seed)
    rho, s = L.rho, L.s
    V, R, bh, rh = s[3:6], s[6:15].reshape(3, 3), s[19], s[20]
    D1, q = covariant_fd(L, "delta1", t)
    e1d = R.T @ circle_eps_d(t, rho, L.omega)[1]
    assert np.allclose(D1, -rho * V - e1d, atol=1e-6)  # sec. IV, delta1 dynamics
    w = q["w"]
    assert np.allclose(D1, -1.5 ** -1 * 2.5 * q["delta1"] - rho * q["delta2"] + rho * (1 / rho - bh) * w, atol=1e-6)  # (14)
    D2, _ = covariant_fd(L, "delta2", t)
    want = rh * q["delta1"] - 1.2 / 1.5 * q["delta2"] + q["delta3"] + 2.5 / 1.5 * bh * (rho - rh) * V  # (18)
    assert np.allclose(D2, want, atol=1e-6)


@settings(max_examples=8, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.0, 10.0))
def test_appendix_terms_A_X_Y_eq19(seed, t):
    """D(F^v/m) = Y + X rho~ + A rho_hat_dot: the derived A, X, Y (appendix) are exact."""
    L = random_loop(seed)
    D, q = covariant_fd(L, "fv", t)
    rho_t = L.rho - L.s[20]
    assert np.allclose(D, q["Y"] + q["X"] * rho_t + q["A"] * RHO_DOT, atol=1e-5)


def test_printed_x_term_differs_from_the_exact_one():
    L = random_loop(1, "printed")
    D, q = covariant_fd(L, "fv", 2.0)
    rho_t = L.rho - L.s[20]
    assert not np.allclose(D, q["Y"] + q["X"] * rho_t + q["A"] * RHO_DOT, atol=1e-3)


def test_lyapunov_derivative_eq24_with_update_laws():
    """With (15) and (25), d/dt S3 = -k1/m|d1|^2 - k2/m|d2|^2 - k3|d3|^2 + d3^T d4 (eq 24, per unit mass)."""
    L = random_loop(7)
    L.rho_dot_override = None
    t, h = 1.0, 1e-5
    g, rho = L.g, L.rho

    def S3(s, tt):
        q = L.law(s, tt)
        bt, rt = 1 / rho - s[19], rho - s[20]
        return 0.5 * (q["delta1"] @ q["delta1"] + q["delta2"] @ q["delta2"] + q["delta3"] @ q["delta3"]) \
            + rho / (2 * g.gamma1) * bt**2 + rt**2 / (2 * g.gamma2), q

    s0 = L.s
    ds = L.rates(s0, t)
    S_p, _ = S3(s0 + h * ds, t + h)
    S_m, _ = S3(s0 - h * ds, t - h)
    _, q = S3(s0, t)
    T, Om = s0[18], s0[15:18]
    u = (-ds[18] * np.array([0, 0, 1.0]) + T * np.cross([0, 0, 1.0], Om)) / g.m
    d4 = u - q["uv"]
    want = (-g.k1 / g.m * q["delta1"] @ q["delta1"] - g.k2 / g.m * q["delta2"] @ q["delta2"]
            - g.k3 * q["delta3"] @ q["delta3"] + q["delta3"] @ d4)
    assert np.isclose((S_p - S_m) / (2 * h), want, rtol=1e-4, atol=1e-6)
    assert np.allclose(d4[2], 0.0, atol=1e-9)  # T_dot of (21) is exact: delta4 is horizontal


def test_eq26_corrected_sign_makes_delta4_decay_at_k4():
    Om, ov, T, Td, k4 = np.array([0.3, -0.2, 0.1]), np.array([0.1, 0.1, 0.0]), 12.0, 3.0, 2.5
    e3 = np.array([0, 0, 1.0])
    for sign, rate in ((-1.0, -k4), (1.0, -k4 + 2 * Td / T)):
        dOm = omega_rate(Om, ov, T, Td, k4, 1.0, sign)
        d4 = T * np.cross(e3, Om - ov)
        d4_dot = Td * np.cross(e3, Om - ov) + T * np.cross(e3, dOm)  # Omega^v held constant
        assert np.allclose(d4_dot, rate * d4)
    assert np.isclose(omega_rate(Om, ov, T, Td, k4, 1.5, -1.0)[2], -1.5 * Om[2])  # (28)


def test_published_gains_pass_and_violations_name_the_gain():
    check_stability(2.5, 1.2, 2.0, 2.5, 1.0, 1.5)
    for args, name in (((0.0, 1.2, 2.0, 2.5, 1.0), "k1"), ((2.5, -1, 2.0, 2.5, 1.0), "k2"),
                       ((2.5, 1.2, 0.0, 2.5, 1.0), "k3"), ((2.5, 1.2, 2.0, 0.5, 1.0), "k4"),
                       ((2.5, 1.2, 2.0, 2.5, 0.0), "k5")):
        with pytest.raises(ValueError, match=rf"^{name}: .*eq"):
            check_stability(*args, 1.5)
