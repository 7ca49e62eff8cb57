"""Epipole geometry of the attitude consensus: the slides' frame, d_ij, the geodesic w_ij, and
the oriented epipoles that resolve the theta_ij = pi ambiguity.

Source: 000_591438af36df7527.txt, "Multi robot control based on epipoles" (four slides, lines
~965-1064 of the extracted text). Written in the slides' frame:

* motion on the plane, x lateral, z forward: xdot_i = sin(theta_i) v_i, zdot_i = cos(theta_i) v_i,
  thetadot_i = w_i (slide "Coordinated control for attitude synchronization");
* polar coordinates of robot j seen from robot i: r_ij = sqrt(x_ij^2 + z_ij^2),
  psi_ij = arctan(x_ij / z_ij) in (-pi/2, pi/2], theta_ij = theta_j - theta_i in (-pi, pi];
* epipoles (null spaces of F_ij and F_ij^T): e_ij = alpha tan(psi_ij), e_ji = alpha tan(psi_ij -
  theta_ij) (slide "The robots exchange the visual features");
* d_ij = arctan(e_ij / beta) - arctan(e_ji / beta) in (-pi, pi], beta > 0, and the "geodesic"
  w_ij = d_ij if |d_ij| <= pi/2, else -sign(d_ij) (pi - |d_ij|) (slide "Define");
* w_i = K sum_{j in N_i} w_ij, K > 0, with w_ij = -w_ji, sum_i w_i = 0 and
  sign(e_ij) = sign(e_ji) => |d_ij| < pi/2 (slide "The distributed controller").

Frames (the slides' figure is missing; fixed here so the formulas are geometric and tested
against a synthetic camera). (x_ij, z_ij) is robot j's position in robot i's frame, x to the
right of the heading and z along it, i.e. the camera's OpenCV x and z axes, so the epipole e_ij
(pixels from the principal point, u to the right) is alpha x_ij / z_ij. theta is measured from z
towards x, a rotation about the camera's y axis (down): clockwise seen from above. Hence the ONE
conversion from the framework's frame (x east, y north, theta counter-clockwise) is
:func:`framework_to_slides`: x_s = -y, z_s = x, theta_s = -theta (check: xdot_s = -ydot =
-v sin(theta) = v sin(theta_s), zdot_s = xdot = v cos(theta_s)). A turn rate of the slides is
applied as -w in the framework (:func:`slides_to_framework_rate`).

Derivation of the epipoles (the extracted text gives them without proof). Let phi be the direction
of p_j - p_i in the slides' plane, measured like theta. Then x_ij = r sin(phi - theta_i), z_ij = r
cos(phi - theta_i): the full bearing of j seen by i is psibar_ij = atan2(x_ij, z_ij) = phi -
theta_i. Seen by j, i lies in direction phi + pi: psibar_ji = phi + pi - theta_j = psibar_ij -
theta_ij + pi, so tan(psi_ji) = tan(psi_ij - theta_ij) (the slide's e_ji) and

    theta_ij = psibar_ij - psibar_ji + pi          (exact, any positions).              (A)

The arctan of an epipole only gives psi modulo pi (front or back is lost), so d_ij = theta_ij
modulo pi: theta_ij = pi gives e_ij = e_ji like theta_ij = 0 (the slides' warning), and the
slides' geodesic drives pairs with |theta_ij| > pi/2 to the antipodal equilibrium.

Resolving the ambiguity: oriented epipolar geometry. With P1 = K1 [I | 0], P2 = K2 [R | t]
(T_c2_c1) and the F = K2^-T [t]_x R K1^-1 of the FM slide, the epipoles e1 = K1 C2 (C2 = -R^T t,
camera 2's centre in camera 1) and e2 = K2 t have third coordinates equal to the depth of the other
camera's centre. For a point seen in front of both cameras (depths l1, l2 > 0), using
[K a]_x K = det(K) K^-T [a]_x::

    [e2]_x x2 = det(K2) (l1 / l2) F x1,        [e1]_x x1 = det(K1) (l2 / l1) F^T x2,

positive multiples. F and the null vectors come out of the estimation with arbitrary signs; the
two relations fix the sign of each epipole *relative to F*, so the product of the two depth signs,
s = sign(e1_z e2_z), is fixed whatever the sign of F. In (A), psibar = arctan(e / beta) + pi
[e_z < 0], hence

    theta_ij = wrap(d_ij + pi [s > 0])                                                   (B)

(both cameras in front of each other: they face each other and theta_ij is near pi). (B) needs only
the oriented relation, no calibration: with beta != alpha it still has w_ij = -w_ji, and
w_ij = 0 only at theta_ij = 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agents.geometry import wrap
from agents.vision.features import match_descriptors
from agents.vision.fundamental import segments

__all__ = [
    "PairEstimate",
    "framework_to_slides",
    "slides_to_framework_rate",
    "relative_polar",
    "epipoles_from_polar",
    "d_ij",
    "geodesic",
    "wrap",
    "fold_half_pi",
    "oriented_epipoles",
    "oriented_epipoles_many",
    "epipole_coordinates",
    "relative_heading",
    "relative_headings",
    "assumed_intrinsics",
    "mutual_nearest",
]


def fold_half_pi(a: float | np.ndarray) -> float | np.ndarray:
    """Angle(s) modulo pi, in (-pi/2, pi/2]: what the arctan of an epipole keeps of a bearing."""
    out = np.pi / 2 - np.mod(np.pi / 2 - np.asarray(a, dtype=float), np.pi)
    return float(out) if np.ndim(out) == 0 else out


def framework_to_slides(pose: np.ndarray) -> np.ndarray:
    """Framework (x east, y north, theta CCW from +x) -> slides (x_s, z_s, theta_s) = (-y, x, -theta).

    Works on (3,) or (N, 3). See the module docstring for why theta flips sign.
    """
    p = np.asarray(pose, dtype=float)
    if p.shape[-1] != 3:
        raise ValueError(f"pose: expected (x, y, theta) rows, got shape {p.shape}")
    return np.stack([-p[..., 1], p[..., 0], wrap(-p[..., 2])], axis=-1)


def slides_to_framework_rate(w_slides: float) -> float:
    """The slides' thetadot (clockwise seen from above) as the framework's yaw rate (CCW)."""
    return -float(w_slides)


def relative_polar(pose_i: np.ndarray, pose_j: np.ndarray) -> tuple[float, float, float, float, float]:
    """(r_ij, psi_ij, theta_ij, x_ij, z_ij) of the slides from two framework poses (x, y, theta).

    (x_ij, z_ij): j in i's frame (x right, z forward); psi_ij = arctan(x_ij / z_ij) in
    (-pi/2, pi/2]; theta_ij = theta_j - theta_i (slides' sign) in (-pi, pi].
    """
    si, sj = framework_to_slides(pose_i), framework_to_slides(pose_j)
    dx, dz = sj[0] - si[0], sj[1] - si[1]
    c, s = np.cos(si[2]), np.sin(si[2])
    x_ij = c * dx - s * dz
    z_ij = s * dx + c * dz
    r = float(np.hypot(x_ij, z_ij))
    psi = fold_half_pi(np.arctan2(x_ij, z_ij))
    return r, float(psi), float(wrap(sj[2] - si[2])), float(x_ij), float(z_ij)


def epipoles_from_polar(psi_ij: float, theta_ij: float, alpha: float) -> tuple[float, float]:
    """The slides' e_ij = alpha tan(psi_ij), e_ji = alpha tan(psi_ij - theta_ij) (pixels from the
    principal point along u)."""
    return float(alpha * np.tan(psi_ij)), float(alpha * np.tan(psi_ij - theta_ij))


def d_ij(e_ij: float | np.ndarray, e_ji: float | np.ndarray, beta: float) -> float | np.ndarray:
    """d_ij = arctan(e_ij / beta) - arctan(e_ji / beta), in (-pi, pi) (slide "Define")."""
    if not beta > 0:
        raise ValueError(f"beta: expected a number > 0, got {beta!r}")
    out = np.arctan(np.asarray(e_ij, float) / beta) - np.arctan(np.asarray(e_ji, float) / beta)
    return float(out) if np.ndim(out) == 0 else out


def geodesic(d: float | np.ndarray) -> float | np.ndarray:
    """The slides' geodesic in the epipole domain: d if |d| <= pi/2 else -sign(d) (pi - |d|)."""
    d = np.asarray(d, dtype=float)
    out = np.where(np.abs(d) <= np.pi / 2, d, -np.sign(d) * (np.pi - np.abs(d)))
    return float(out) if out.ndim == 0 else out


def assumed_intrinsics(beta: float, size: tuple[int, int]) -> np.ndarray:
    """What an uncalibrated robot assumes: focal beta (pixels), principal point at the image centre."""
    w, h = size
    return np.array([[beta, 0.0, w / 2.0], [0.0, beta, h / 2.0], [0.0, 0.0, 1.0]])


def _null_vectors(F: np.ndarray) -> np.ndarray:
    """Unit right null vectors of rank-2 matrices F (B, 3, 3): the largest of the cross products
    of two rows (all three, for each F)."""
    a, b = F[:, [0, 0, 1]], F[:, [1, 2, 2]]                              # (B, 3 pairs, 3)
    c = np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1], a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                  a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)
    n = (c * c).sum(axis=2)
    e = c[np.arange(len(F)), n.argmax(axis=1)]
    return e / np.sqrt((e * e).sum(axis=1, keepdims=True)).clip(1e-300)


def oriented_epipoles_many(F: np.ndarray, x1s: list[np.ndarray], x2s: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """:func:`oriented_epipoles` of B rank-2 fundamental matrices F (B, 3, 3) with their matches
    x1s, x2s (lists of (N_b, 2) pixels): (e1 (B, 3), e2 (B, 3)) unit null vectors (F e1 = 0 and
    F^T e2 = 0, as cross products of two rows of F or F^T), each signed by the majority vote of
    its own matches."""
    B = len(F)
    e1, e2 = _null_vectors(F), _null_vectors(np.transpose(F, (0, 2, 1)))
    X1, starts, seg = segments(x1s)
    X2, _, _ = segments(x2s)
    Fs = F[seg]
    # both images at once, rows (x2 | x1): the epipolar lines F x1 (image 2) and F^T x2 (image 1),
    # and [e2]_x x2, [e1]_x x1 (x = (u, v, 1)); vote: sum over a pair's matches of their cosine
    X = np.concatenate([X2, X1])
    line = np.concatenate([Fs[:, :, 0] * X1[:, :1] + Fs[:, :, 1] * X1[:, 1:] + Fs[:, :, 2],
                           Fs[:, 0, :] * X2[:, :1] + Fs[:, 1, :] * X2[:, 1:] + Fs[:, 2, :]])
    e = np.concatenate([e2[seg], e1[seg]])
    c = np.column_stack([e[:, 1] - e[:, 2] * X[:, 1], e[:, 2] * X[:, 0] - e[:, 0], e[:, 0] * X[:, 1] - e[:, 1] * X[:, 0]])
    den = np.sqrt((c * c).sum(axis=1) * (line * line).sum(axis=1))
    cos = (c * line).sum(axis=1) / np.where(den > 1e-300, den, np.inf)
    vote = np.add.reduceat(cos, np.concatenate([starts, starts + len(X1)]))
    flip = np.where(vote < 0, -1.0, 1.0)[:, None]
    return e1 * flip[B:], e2 * flip[:B]


def oriented_epipoles(F: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Null vectors e1 (F e1 = 0) and e2 (F^T e2 = 0) signed so that [e2]_x x2 ~ +F x1 and
    [e1]_x x1 ~ +F^T x2 for the majority of the matches (x2^T F x1 = 0, pixels (N, 2)).

    With these signs sign(e1_z * e2_z) is the product of the depth signs of each camera centre in
    the other camera (module docstring), whatever the sign of F. (:func:`oriented_epipoles_many`
    with one pair.)
    """
    e1, e2 = oriented_epipoles_many(np.asarray(F, float)[None], [x1], [x2])
    return e1[0], e2[0]


def epipole_coordinates(e: np.ndarray, K: np.ndarray) -> tuple[float, float]:
    """(x, z) of the direction K^-1 e: lateral (camera x) and forward (camera z) components.

    atan2(x, z) is the full bearing psibar when e is oriented; (x / z) * K[0, 0] is the pixel
    epipole e of the slides (from the principal point).
    """
    m = np.linalg.solve(K, np.asarray(e, float))
    return float(m[0]), float(m[2])


@dataclass(frozen=True)
class PairEstimate:
    """What robot i gets from F_ij: the slides' epipoles e_ij, e_ji (pixels from the assumed
    principal point, scaled to focal beta; inf at infinity), d_ij, the geodesic of the slides,
    the oriented estimate of theta_ij (B), and the depth-sign product s."""

    e_ij: float
    e_ji: float
    d: float
    w_slides: float
    w_oriented: float
    s: float


def relative_headings(F: np.ndarray, x_own: list[np.ndarray], x_nbr: list[np.ndarray], K_own: np.ndarray,
                      K_nbr: np.ndarray) -> dict[str, np.ndarray]:
    """:func:`relative_heading` of B pairs at once: F (B, 3, 3) with x_nbr^T F x_own = 0, the
    matches (lists of (N_b, 2) pixels), K_own and K_nbr (B, 3, 3). Returns the fields of
    :class:`PairEstimate` as (B,) arrays."""
    e1, e2 = oriented_epipoles_many(F, x_own, x_nbr)
    m = np.linalg.solve(np.concatenate([K_own, K_nbr]), np.concatenate([e1, e2])[:, :, None])[:, :, 0]
    B = len(F)
    xa, za, xb, zb = m[:B, 0], m[:B, 2], m[B:, 0], m[B:, 2]
    psibar_i, psibar_j = np.arctan2(xa, za), np.arctan2(xb, zb)
    d = fold_half_pi(psibar_i) - fold_half_pi(psibar_j)          # = d_ij of the slides
    with np.errstate(divide="ignore", invalid="ignore"):
        e_ij = np.where(za != 0, K_own[:, 0, 0] * xa / za, np.inf)
        e_ji = np.where(zb != 0, K_nbr[:, 0, 0] * xb / zb, np.inf)
    return {"e_ij": e_ij, "e_ji": e_ji, "d": np.asarray(d, float), "w_slides": np.asarray(geodesic(d), float),
            "w_oriented": np.asarray(wrap(psibar_i - psibar_j + np.pi), float), "s": np.sign(za * zb)}   # (A) = (B)


def relative_heading(F: np.ndarray, x_own: np.ndarray, x_nbr: np.ndarray, K_own: np.ndarray,
                     K_nbr: np.ndarray) -> PairEstimate:
    """theta_ij (slides' sign) from F_ij with x_nbr^T F x_own = 0, own image i, neighbour's image j.

    ``K_own`` / ``K_nbr``: the true intrinsics (calibrated: beta = alpha, d_ij exact modulo pi) or
    :func:`assumed_intrinsics` (uncalibrated: beta != alpha). e_ij is the epipole in the own image
    (the image of j's centre), e_ji in the neighbour's. (:func:`relative_headings` of one pair.)
    """
    est = relative_headings(np.asarray(F, float)[None], [x_own], [x_nbr], np.asarray(K_own, float)[None],
                            np.asarray(K_nbr, float)[None])
    return PairEstimate(**{k: float(v[0]) for k, v in est.items()})


def mutual_nearest(desc1: np.ndarray, desc2: np.ndarray, max_distance: float = np.inf) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i1, i2) of mutual nearest neighbours in L2 descriptor distance, at most
    ``max_distance`` apart, sorted by i1. Symmetric: swapping the sets swaps the pairs (on equal
    distances the lowest index is the nearest).

    Exact distances (scipy's cdist: single-threaded C, no BLAS threads), by
    :func:`agents.vision.features.match_descriptors`."""
    m = match_descriptors(desc1, desc2, metric="exact", mutual=True, max_distance=max_distance)
    return m.idx1, m.idx2
