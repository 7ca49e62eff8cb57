"""A closed loop of the 001 law in the paper's own frames (E_z down), with eps from the truth.

Used by the tests (finite differences of the loop, convergence) and by benchmarks/bench_uav.py.
State s = (xi (3, in F*), V (3), R (9), Omega (3), T, b_hat, rho_hat); eps = rho t = -rho R^T xi
(eq 10 with n* = e3, the identity tested in test_uav_errors.py); desired xi_d(t) on the circle of
radius 1, 2 m above F* (the circle at height 5 above a target 3 m below F*).
"""

from __future__ import annotations

import numpy as np

from agents.servo.uav_adaptive import Gains, backstepping, omega_rate, sk

E3 = np.array([0.0, 0.0, 1.0])


def circle_eps_d(t: float, rho: float, omega: float, radius: float = 1.0, height: float = 2.0) -> np.ndarray:
    """(4, 3): eps_d = -rho xi_d and three derivatives; xi_d = (-r sin wt, -r cos wt, -h) in F*.

    (The world circle (cos wt, sin wt, 5) seen from F* at (0, 0, 3) with axes M_DOWN.)
    """
    c, s = np.cos(omega * t), np.sin(omega * t)
    xi = [np.array([-radius * s, -radius * c, -height]),
          np.array([-radius * omega * c, radius * omega * s, 0.0]),
          np.array([radius * omega**2 * s, radius * omega**2 * c, 0.0]),
          np.array([radius * omega**3 * c, -radius * omega**3 * s, 0.0])]
    return -rho * np.stack(xi)


def xi_d(t: float, omega: float) -> np.ndarray:
    return circle_eps_d(t, 1.0, omega)[0] * -1.0


class PaperLoop:
    """Continuous closed loop; ``step(dt)`` is RK4 on the state with the law evaluated inside."""

    def __init__(self, xi0, gains: Gains, k4: float, k5: float = 1.0, rho: float = 1 / 3, omega: float = 2 * np.pi / 20,
                 rho_hat0: float = 0.25, b_hat0: float | None = None, inertia=(0.4, 0.4, 0.6), sign: float = 1.0,
                 rho_dot_override: float | None = None) -> None:
        self.g, self.k4, self.k5, self.rho, self.omega, self.sign = gains, k4, k5, rho, omega, sign
        self.I = np.diag(inertia)
        self.rho_dot_override = rho_dot_override
        s = np.zeros(21)
        s[0:3] = xi0
        s[6:15] = np.eye(3).ravel()
        s[18] = gains.m * gains.g
        s[19] = 1.0 / rho_hat0 if b_hat0 is None else b_hat0
        s[20] = rho_hat0
        self.s, self.t = s, 0.0

    def unpack(self, s):
        return s[0:3], s[3:6], s[6:15].reshape(3, 3), s[15:18], s[18], s[19], s[20]

    def law(self, s, t):
        xi, V, R, Om, T, bh, rh = self.unpack(s)
        eps = -self.rho * R.T @ xi
        q = backstepping(R, Om, V, T, eps, circle_eps_d(t, self.rho, self.omega), bh, rh, self.g)
        return q

    def rates(self, s, t):
        xi, V, R, Om, T, bh, rh = self.unpack(s)
        q = self.law(s, t)
        om_dot = omega_rate(Om, q["omega_v"], T, q["T_dot"], self.k4, self.k5, self.sign)
        f = self.g.g * R.T @ E3 - T / self.g.m * E3
        ds = np.zeros_like(s)
        ds[0:3] = R @ V
        ds[3:6] = -np.cross(Om, V) + f
        ds[6:15] = (R @ sk(Om)).ravel()
        ds[15:18] = om_dot
        ds[18] = q["T_dot"]
        ds[19] = q["b_dot"]
        ds[20] = q["rho_dot"] if self.rho_dot_override is None else self.rho_dot_override
        return ds

    def step(self, dt: float) -> None:
        s, t = self.s, self.t
        k1 = self.rates(s, t)
        k2 = self.rates(s + dt / 2 * k1, t + dt / 2)
        k3 = self.rates(s + dt / 2 * k2, t + dt / 2)
        k4 = self.rates(s + dt * k3, t + dt)
        s = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        u, _, vt = np.linalg.svd(s[6:15].reshape(3, 3))
        s[6:15] = (u @ vt).ravel()
        self.s, self.t = s, t + dt
