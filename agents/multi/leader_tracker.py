"""Kalman estimate of a leader's motion from a follower's stereo fixes, and the feed-forward terms
it gives the laws of 003_15bc755234cb4f6e.txt (the project's extension; the paper has none).

Why. 003 eqs. (41)-(44) take d_d_dot = 0 and the target static, so eqs. (46) and (53)-(54) hold
d_d only behind a standing leader: behind one driving at v_T a proportional law settles where it
matches v_T, atanh(v_T / k_ev) / lambda_ev = 125 mm behind for eq. (46) at 200 mm/s. With the
leader moving, eq. (40) gains the leader's terms (derivation below):

    d_dot   = -v cos(phi)            + L_d,     L_d   =  (q . u) / d
    phi_dot =  w + (v / d) sin(phi)  + L_phi,   L_phi = -(q_f u_l - q_l u_f) / d^2

and a law that adds L_d / cos(phi) to v and -L_phi to w keeps the error dynamics it has behind a
standing leader. L_d and L_phi need the leader's velocity, which the follower never measures: it
is estimated here from the triangulated target position alone (no ground truth).

Frame and state. Planar rig frame at the image time k: q = (q_f, q_l), the target centre forward
and to the left of the rig (from the mid frame of eq. 26, OpenCV axes: q_f = Z, q_l = -X), d =
|q|, phi = -atan2(q_l, q_f) (eq. 28's sign, > 0 right). State x = (q_f, q_l, u_f, u_l): u is the
target's velocity relative to the ground, in the rig's axes.

Relative kinematics (rig at the robot's centre, as eq. 40 takes it): the frame moves forward at
v and turns at w counter-clockwise, so q_dot = u - (v, 0) - w (-q_l, q_f). Expanding d = |q| and
beta = atan2(q_l, q_f) = -phi gives the two lines above; with u = 0 they are eq. (40) (tested
against finite differences of the bodies).

Motion model: u is constant *in the rig's axes* (a random walk there). In steady following the
follower turns at the leader's own rate (the relative configuration is then constant), so on the
circle and on each arc of the sinusoidal run the leader's velocity is constant in the follower's
axes and the model has no steady bias; a velocity constant in the world's axes would be wrong by
the leader's turn w_T dt each period and lag. Over one period with (v, w) held (theta = w dt):

    q_{k+1} = R(theta)^T (q_k + G (u_k - (v, 0))),   u_{k+1} = u_k,
    G = int_0^dt R(w s) ds = (1/w) [[sin theta, -(1 - cos theta)], [1 - cos theta, sin theta]]

(G = dt I for w = 0): in the axes of k both velocities turn with the rig, R(w s) u_k and
R(w s) (v, 0), and R(theta)^T re-expresses the displacement in the axes of k + 1. Linear in x
with the known input (v, w): the Kalman filter of 004 (agents.vision.kalman) with
A = [[R^T, R^T G], [0, I]] and B (v, w) = -R^T G (v, 0).

A rig mounted a ahead of the axle (ours: 0.15 m) moves at (v, a w), not (v, 0): its extra
displacement over a period is (R(theta) - I)(a, 0) = G (0, a w) exactly, so the filter's u
absorbs it as a constant -(0, a w) while w is constant, and L_d, L_phi computed from that u are
exactly the terms the law needs in its own model (eq. 40 with the rig at the centre).

Noise. Measurement: the rectified triangulation (eqs. 25-26) with each image centre's column
uncertain by sigma_px: Z = f b / delta (delta the disparity), X = (u_l - u0) Z / f - b / 2, so
dZ/du_l = -Z^2 / (f b) = -dZ/du_r, dX/du_l = Z / f - X_l Z / (f b), dX/du_r = X_l Z / (f b)
(X_l = X + b / 2), and R = sigma_px^2 J J^T. Process: white acceleration of spectral density
accel_std^2 on u, Q = accel_std^2 [[dt^3/3 I, dt^2/2 I], [dt^2/2 I, dt I]] (the rotation of the
position block over one period, under 3 deg, neglected).
"""

from __future__ import annotations

import math

import numpy as np

from agents.vision.kalman import KalmanFilter

__all__ = ["LeaderTracker", "lead_terms", "planar", "rectified_covariance", "transition"]

H = np.hstack([np.eye(2), np.zeros((2, 2))])


def planar(point_mid: np.ndarray) -> np.ndarray:
    """(q_f, q_l) = (Z, -X): forward and left of the rig, from a point in the mid frame (OpenCV)."""
    p = np.asarray(point_mid, dtype=float)
    return np.array([p[2], -p[0]])


def rectified_covariance(point_mid: np.ndarray, f: float, baseline: float, sigma_px: float) -> np.ndarray:
    """Covariance (2, 2) of (q_f, q_l) triangulated by eq. (26) from centres whose columns carry
    independent errors of sigma_px pixels (rows do not enter Z or X)."""
    X, Z = float(point_mid[0]), float(point_mid[2])
    X_l = X + baseline / 2.0
    dz = Z * Z / (f * baseline)
    # rows: (Z, X); columns: (u_l, u_r)
    J = np.array([[-dz, dz], [Z / f - X_l * Z / (f * baseline), X_l * Z / (f * baseline)]])
    J[1] *= -1.0  # q_l = -X
    return sigma_px**2 * J @ J.T


def transition(v: float, w: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(A, b) of x_{k+1} = A x_k + b over one period with (v, w) held (module docstring)."""
    th = w * dt
    c, s = math.cos(th), math.sin(th)
    if abs(th) < 1e-9:
        G = dt * np.eye(2)
    else:
        G = np.array([[s, -(1.0 - c)], [1.0 - c, s]]) / w
    Rt = np.array([[c, s], [-s, c]])  # R(theta)^T
    RtG = Rt @ G
    A = np.eye(4)
    A[:2, :2], A[:2, 2:] = Rt, RtG
    b = np.zeros(4)
    b[:2] = -v * RtG[:, 0]  # -R^T G (v, 0)
    return A, b


def lead_terms(q: np.ndarray, u: np.ndarray) -> tuple[float, float]:
    """The leader's contributions (L_d, L_phi) to (d_dot, phi_dot) (module docstring)."""
    d2 = float(q @ q)
    return float(q @ u) / math.sqrt(d2), -float(q[0] * u[1] - q[1] * u[0]) / d2


class LeaderTracker:
    """Kalman filter on (q, u): ``correct`` with each fix, ``predict`` with the command then
    applied; ``lead`` gives (L_d, L_phi) from the corrected state. ``reset`` forgets the leader
    (the target lost: nothing to carry the estimate over the gap)."""

    def __init__(self, dt: float, accel_std: float, speed_std0: float) -> None:
        self.dt = dt
        self.speed_var0 = speed_std0**2
        q = accel_std**2
        self.Q = q * np.block([[dt**3 / 3 * np.eye(2), dt**2 / 2 * np.eye(2)],
                               [dt**2 / 2 * np.eye(2), dt * np.eye(2)]])
        self.x: np.ndarray | None = None
        self.P: np.ndarray | None = None

    def reset(self) -> None:
        self.x = self.P = None

    def correct(self, z: np.ndarray, R: np.ndarray) -> None:
        """Fuse a fix z = (q_f, q_l) of covariance R; the first fix starts the leader at rest
        with velocity std ``speed_std0``."""
        if self.x is None:
            self.x = np.concatenate([z, np.zeros(2)])
            self.P = np.block([[R, np.zeros((2, 2))], [np.zeros((2, 2)), self.speed_var0 * np.eye(2)]])
            return
        kf = KalmanFilter(A=np.eye(4), H=H, Q=self.Q, R=R)
        self.x, self.P = kf.correct(self.x, self.P, z)

    def predict(self, v: float, w: float) -> None:
        """Carry the state to the next image with the command (v, w) held over dt."""
        if self.x is None:
            return
        A, b = transition(v, w, self.dt)
        kf = KalmanFilter(A=A, H=H, Q=self.Q, R=np.eye(2), B=np.eye(4))
        self.x, self.P = kf.predict(self.x, self.P, b)

    def lead(self) -> tuple[float, float]:
        if self.x is None:
            return 0.0, 0.0
        return lead_terms(self.x[:2], self.x[2:])
