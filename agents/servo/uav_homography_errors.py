"""Image-based errors of the UAV homography tracking law (seed 001_36124d192e7166e5.txt, sec. III-IV).

Frames. The paper's inertial frame F* = {E_x, E_y, E_z} has E_z pointing *down* into the earth;
F* is also the reference camera frame (the reference image is taken there) and "the camera fixed
frame coincides with the body frame" (sec. IV). Its camera looks along e3 (down) at the target
plane n*^T P* = d*, n* = e3 (assumption 4). The framework's quadrotor body frame is x forward,
y left, z up in a z-up world; its ``mount: down`` camera (OpenCV x right, y down, z optical axis)
has the axes M = MOUNTS['down'] (columns: camera x, y, z in body axes). So we take:

    paper body frame F   = the framework's down-camera frame,      R_body_cam = M
    paper frame F*       = the reference down-camera frame,        R_world_F* = Rz(psi*) M
    R_paper = (Rz(psi*) M)^T R_world_body M,  Omega_paper = M^T Omega_body,  V_paper = M^T V_body,
    xi_paper = (Rz(psi*) M)^T (xi_world - c*),  Gamma_body = M Gamma_paper,

in the one function :func:`framework_to_paper` (and its inverse for the torque). With these,
the paper's force (5) F = m g R^T e3 - T e3 (E_z down) is the framework's F = T e3 - m g R^T e3
(z up), mapped by M^T; tests/agents/servo/uav check it.

Errors (flat projection p = P / Z, calibrated with K^-1). With H = R^T + t n*^T / d* (eq 8),
t = -R^T xi, the Euclidean homography is recovered from the points up to scale; its middle
singular value is 1 (a property of R + t n^T) and p^T H p* > 0 fixes the sign, so
r = det(H) = d / d* (sec. III-B). Eq (10) then gives, for each point,

    eps_i = (n*^T p*_i) / (n^T p_i) r p_i - R^T p*_i = (P_i - R^T P*_i) / Z*_i = t / Z*_i,

(n = R^T n*, from the INS attitude: the "gravity cosine direction" of sec. I), identical for
all points when n* = e3; we average over the points. So eps = rho t with rho = 1 / d* (= 1/3 in
sec. V), and eps_dot = -Omega x eps - rho V (eq 12). Eq (11) gives eps_d from the desired image
with R_d = I (assumption 3): eps_d = -rho xi_d.

The desired sequence (assumption 1: eps_d smooth, its first three derivatives known) is a
periodic image sequence recorded over one period; :class:`DesiredErrorModel` fits a truncated
Fourier series to the eps_d of each image and differentiates it analytically.
"""

from __future__ import annotations

import numpy as np

from agents.geometry import rot_z
from agents.vision.homography import homography_dlt

#: The framework's 'down' camera mount (swarm.sensing.pinhole.MOUNTS['down']): the paper's body
#: frame expressed in the framework's body frame. Symmetric and its own inverse.
M_DOWN = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
E3 = np.array([0.0, 0.0, 1.0])


def paper_frame_of_reference(reference_yaw: float = 0.0) -> np.ndarray:
    """R_world_F*: the paper's inertial frame F* (the reference down-camera frame) in the world."""
    return rot_z(reference_yaw) @ M_DOWN


def framework_to_paper(R_world_body: np.ndarray, omega_body: np.ndarray, v_body: np.ndarray,
                       reference_yaw: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """INS data in the framework's frames -> (R, Omega, V) in the paper's frames (E_z down).

    R is the rotation F -> F* of eq (1)-(3) (paper body = down camera, F* = reference camera at
    heading ``reference_yaw``); Omega and V are expressed in the paper's body frame.
    """
    W = paper_frame_of_reference(reference_yaw)
    R = W.T @ np.asarray(R_world_body, float) @ M_DOWN
    return R, M_DOWN.T @ np.asarray(omega_body, float), M_DOWN.T @ np.asarray(v_body, float)


def paper_torque_to_framework(gamma_paper: np.ndarray) -> np.ndarray:
    """Torque of eq (27) (paper body axes) -> the framework's body axes (x forward, y left, z up)."""
    return M_DOWN @ np.asarray(gamma_paper, float)


def paper_position(xi_world: np.ndarray, reference_position: np.ndarray, reference_yaw: float = 0.0) -> np.ndarray:
    """World position(s) (..., 3) -> xi of eq (1): relative to F* and in its axes (for tests, metrics)."""
    W = paper_frame_of_reference(reference_yaw)
    return (np.asarray(xi_world, float) - np.asarray(reference_position, float)) @ W


def calibrated(uv: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Pixels (N, 2) -> flat-projection rays p = K^-1 (u, v, 1), (N, 3) with p_3 = 1."""
    uv = np.asarray(uv, float).reshape(-1, 2)
    p = np.column_stack([uv, np.ones(len(uv))]) @ np.linalg.inv(K).T
    return p / p[:, 2:3]


def euclidean_homography(p_ref: np.ndarray, p_cur: np.ndarray) -> np.ndarray:
    """H with p_cur ~ H p_ref, scaled to the Euclidean form R^T + t n*^T / d* of eq (8).

    DLT (agents.vision.homography) on calibrated points, divided by its middle singular value
    (which is 1 for the Euclidean homography) and signed so that (H p_ref)_3 > 0 (positive depths).
    """
    H = homography_dlt(p_ref[:, :2], p_cur[:, :2])
    H = H / np.linalg.svd(H, compute_uv=False)[1]
    if np.mean((p_ref @ H.T)[:, 2]) < 0:
        H = -H
    return H


def epsilon_eq10(H: np.ndarray, p_cur: np.ndarray, p_ref: np.ndarray, R: np.ndarray,
                 n_star: np.ndarray = E3) -> tuple[np.ndarray, float]:
    """Eq (10)/(11): eps = mean_i[(n*^T p*_i)/(n^T p_i) r p_i - R^T p*_i], n = R^T n*; returns (eps, r).

    For eq (11) pass H_d, the desired points and R_d (= I by assumption 3).
    """
    r = float(np.linalg.det(H))
    n = R.T @ n_star
    scale = (p_ref @ n_star) / (p_cur @ n) * r
    eps = scale[:, None] * p_cur - p_ref @ R
    return eps.mean(axis=0), r


def epsilon_known_attitude(p_cur: np.ndarray, p_ref: np.ndarray, R: np.ndarray) -> np.ndarray:
    """eps = t / d* from the points and the INS attitude R: H = R^T + eps n*^T (eq 8, n* = e3) has
    only eps unknown, so p_i ~ R^T p*_i + eps is linear in eps. With q_i = R^T p*_i and the flat
    projection p_i = (u_i, v_i, 1): eps_1 - u_i eps_3 = u_i q_i3 - q_i1, eps_2 - v_i eps_3 =
    v_i q_i3 - q_i2 (2 rows a point, 3 unknowns), solved by least squares, then once more with
    each point's rows divided by its depth ratio q_i3 + eps_3 (image-plane residuals).

    The same eps as eq (10) on exact points (a test checks it); under pixel noise it fits 3
    numbers instead of the 8 of the homography, so it is less noisy (the default variant's
    estimator; eq (10) is the paper's).
    """
    q = np.asarray(p_ref, float) @ np.asarray(R, float)  # rows R^T p*_i
    u, v = p_cur[:, 0] / p_cur[:, 2], p_cur[:, 1] / p_cur[:, 2]
    n = len(q)
    A = np.zeros((2 * n, 3))
    A[:n, 0], A[:n, 2] = 1.0, -u
    A[n:, 1], A[n:, 2] = 1.0, -v
    b = np.concatenate([u * q[:, 2] - q[:, 0], v * q[:, 2] - q[:, 1]])
    eps = np.linalg.lstsq(A, b, rcond=None)[0]
    w = 1.0 / np.tile(np.maximum(q[:, 2] + eps[2], 1e-6), 2)
    return np.linalg.lstsq(A * w[:, None], b * w, rcond=None)[0]


def match_to_reference(desc: np.ndarray, desc_ref: np.ndarray, max_ratio: float = 0.8) -> np.ndarray:
    """For each reference point, the index of its mutual nearest neighbour in ``desc`` or -1.

    Matching by descriptor only (a behaviour never sees true ids); ``max_ratio`` is Lowe's ratio test.
    """
    out = np.full(len(desc_ref), -1)
    if len(desc) == 0:
        return out
    D = np.linalg.norm(desc_ref[:, None, :].astype(float) - desc[None, :, :].astype(float), axis=-1)
    best = D.argmin(axis=1)
    back = D.argmin(axis=0)
    for i, j in enumerate(best):
        if back[j] != i:
            continue
        if D.shape[1] > 1:
            second = np.partition(D[i], 1)[1]
            if D[i, j] > max_ratio * second:
                continue
        out[i] = j
    return out


class DesiredErrorModel:
    """Smooth periodic eps_d(t) from N samples over one period: a least-squares Fourier fit.

    eps_d(t) = a_0 + sum_{h=1..H} a_h cos(h w t) + b_h sin(h w t), w = 2 pi / period, t_j = j period/N.
    ``derivatives(t)`` returns (4, 3): eps_d and its first three time derivatives (assumption 1).
    """

    def __init__(self, samples: np.ndarray, period: float, harmonics: int = 2) -> None:
        samples = np.asarray(samples, float)
        n = len(samples)
        if harmonics < 1 or 2 * harmonics + 1 > n:
            raise ValueError(f"harmonics: need 1 <= harmonics <= (samples - 1) / 2 = {(n - 1) // 2}, got {harmonics}")
        if not period > 0:
            raise ValueError(f"period: must be > 0, got {period}")
        self.period, self.harmonics = float(period), int(harmonics)
        self.w = 2.0 * np.pi / period
        t = np.arange(n) * period / n
        self.coef, *_ = np.linalg.lstsq(self._basis(t, 0), samples, rcond=None)

    def _basis(self, t: np.ndarray, order: int) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, float))
        cols = [np.ones_like(t) if order == 0 else np.zeros_like(t)]
        for h in range(1, self.harmonics + 1):
            a = h * self.w
            # d^k/dt^k cos(a t) = a^k cos(a t + k pi/2), sin likewise
            cols.append(a**order * np.cos(a * t + order * np.pi / 2))
            cols.append(a**order * np.sin(a * t + order * np.pi / 2))
        return np.column_stack(cols)

    def derivatives(self, t: float) -> np.ndarray:
        return np.stack([(self._basis(t, k) @ self.coef)[0] for k in range(4)])
