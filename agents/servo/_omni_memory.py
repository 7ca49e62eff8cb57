"""The omnidirectional (1D bearing camera) measurements of the visual-memory navigation.

Source: 000_591438af36df7527.txt, slides "Long term navigation" (after Becerra, Sagues, Mezouar,
Hayet: the visual memory of an omnidirectional camera, the epipole of the key image fed back
directly) and "TT: Trifocal tensor" / "Visual control - TT based" (the 1D trifocal tensor of three
bearing-only views, the table of its elements in the poses).

Two bearing-only views fix no relative pose (a 1D camera has no epipolar constraint), three do:
the current view C2, the key image being reached C3 (the origin: x lateral right, y forward,
phi counter-clockwise, as agents/vision/trifocal1d.py) and another key image of the memory C1
(the previous key, or the next one for the first). ``relative_pose`` fits the 5 degrees of
freedom of (C1, C2) up to scale to the bearing triplets (the calibrated tensor of
``trifocal1d_from_poses``; Levenberg-Marquardt from the previous step's solution, seeded random
starts when there is none or it no longer fits), then fixes the sign left by the bearings' scale
(C -> -C gives -T, the same residuals) by cheirality: triangulated from C3 and C2, most landmarks
lie in front along both bearings. From C2 the law needs what the pinhole geometry gives
(agents/servo/visual_memory.py): ``key_direction``, the key position in the current camera's
frame (x right, z forward, unit), and the relative heading phi2 for the derotated image error
(``bearing_error``: mean |beta_cur + phi2 - beta_key| over the matches, in pixels of a panorama
of ``width`` columns).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares

from agents.servo.frames import deck_bearings
from agents.servo.matching import match_descriptors
from agents.vision.trifocal1d import trifocal1d_from_poses


def triplets(other, cur, key, ratio: float = 0.8, limit: int = 90,
             key_other: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Bearing-vector triplets (other key, current, key; deck vectors) matched by descriptor
    through the key image, at most ``limit`` of them (evenly spaced over the key's features), and
    the matched angles (current, key) for the image error. ``key_other``: the key -> other key
    matches, if already known (they do not change while the robot drives)."""
    k1, o1 = key_other if key_other is not None else match_descriptors(key.desc, other.desc, ratio)
    k2, c2 = match_descriptors(key.desc, cur.desc, ratio)
    common, ia, ib = np.intersect1d(k1, k2, return_indices=True)
    if len(common) > limit:
        sel = np.linspace(0, len(common) - 1, limit).round().astype(int)
        common, ia, ib = common[sel], ia[sel], ib[sel]
    b_cur, b_key = np.asarray(cur.bearings)[c2[ib]], np.asarray(key.bearings)[common]
    return (deck_bearings(np.asarray(other.bearings)[o1[ia]]), deck_bearings(b_cur), deck_bearings(b_key), b_cur, b_key)


def _design(r1: np.ndarray, r2: np.ndarray, r3: np.ndarray) -> np.ndarray:
    return np.einsum("ni,nj,nk->nijk", r1, r2, r3).reshape(len(r1), 8)


def _residuals(p: np.ndarray, A: np.ndarray) -> np.ndarray:
    t = trifocal1d_from_poses(p[:3], p[3:]).ravel()
    return np.concatenate([A @ t / max(float(np.linalg.norm(t)), 1e-12), [np.linalg.norm(p[[0, 1, 3, 4]]) - 1.0]])


def _cheirality(C: np.ndarray, r2: np.ndarray, r3: np.ndarray) -> int:
    """Landmarks in front of both C3 (origin) and the view C = (x, y, phi) with bearings r2 along
    their bearings, minus those behind both."""
    c, s = np.cos(C[2]), np.sin(C[2])
    d2 = r2 @ np.array([[c, s], [-s, c]])          # R(phi) r2, rows
    C2 = C[:2]
    det = -r3[:, 0] * d2[:, 1] + r3[:, 1] * d2[:, 0]
    ok = np.abs(det) > 1e-9
    l3 = np.where(ok, (-C2[0] * d2[:, 1] + C2[1] * d2[:, 0]) / np.where(ok, det, 1.0), 0.0)
    l2 = np.where(ok, (r3[:, 0] * C2[1] - r3[:, 1] * C2[0]) / np.where(ok, det, 1.0), 0.0)
    front = ok & (l3 > 0) & (l2 > 0)
    behind = ok & (l3 < 0) & (l2 < 0)
    return int(front.sum()) - int(behind.sum())


def _fit(A: np.ndarray, p0: np.ndarray) -> tuple[float, np.ndarray]:
    r = least_squares(_residuals, p0, args=(A,), method="lm", xtol=1e-12, ftol=1e-12, max_nfev=300)
    return float(np.sqrt(np.mean(r.fun[:-1] ** 2))), r.x


def _random_start(rng: np.random.Generator) -> np.ndarray:
    p0 = np.concatenate([rng.normal(size=2), [rng.uniform(-np.pi, np.pi)], rng.normal(size=2), [rng.uniform(-np.pi, np.pi)]])
    p0[[0, 1, 3, 4]] /= np.linalg.norm(p0[[0, 1, 3, 4]])
    return p0


def _member(p: np.ndarray, r1: np.ndarray, r2: np.ndarray, r3: np.ndarray) -> np.ndarray:
    """The member of p's class that the bearings' directions select (cheirality): the tensor holds
    the bearings as lines, so negating every position or turning a camera by pi gives +-T and the
    same residuals."""
    cands = []
    for sgn in (1.0, -1.0):
        for flip2 in (0.0, np.pi):
            for flip1 in (0.0, np.pi):
                q = p.copy()
                q[[0, 1, 3, 4]] *= sgn
                q[2] += flip1
                q[5] += flip2
                cands.append((_cheirality(q[3:], r2, r3) + _cheirality(q[:3], r1, r3), q))
    q = max(cands, key=lambda c: c[0])[1]
    q[[2, 5]] = np.arctan2(np.sin(q[[2, 5]]), np.cos(q[[2, 5]]))
    return q


def solutions(r1: np.ndarray, r2: np.ndarray, r3: np.ndarray, rng: np.random.Generator, starts: int = 16,
              fit_tol: float = 0.01) -> list[np.ndarray]:
    """The distinct poses (x1, y1, phi1, x2, y2, phi2) that fit the triplets (rms residual below
    ``fit_tol``) from ``starts`` seeded random starts, each the cheirality member of its class.
    The calibrated 1D trifocal problem has two exact solutions in general (measured: 3 of 6
    random scenes gave a second one with the true one's residual), so one fit cannot say which."""
    A = _design(r1, r2, r3)
    out: list[np.ndarray] = []
    for _ in range(starts):
        rms, x = _fit(A, _random_start(rng))
        if rms > fit_tol:
            continue
        q = _member(x, r1, r2, r3)
        if not any(_close(q, o) for o in out):
            out.append(q)
    return out


def _dir_phi(p: np.ndarray) -> np.ndarray:
    d = p[3:5] / max(float(np.linalg.norm(p[3:5])), 1e-12)
    return np.array([d[0], d[1], np.cos(p[5]), np.sin(p[5])])


def _close(a: np.ndarray, b: np.ndarray, tol: float = 0.05) -> bool:
    """Same current view (direction of C2 and phi2) up to ``tol``."""
    return float(np.max(np.abs(_dir_phi(a) - _dir_phi(b)))) < tol


def current_pose(views: list[tuple[np.ndarray, np.ndarray, np.ndarray]], previous: dict | None,
                 rng: np.random.Generator, fit_tol: float = 0.01, starts: int = 16) -> dict | None:
    """(x2, y2, phi2): the current view in the key's frame, position up to scale, from two (or
    more) triplet sets (other key j, current, key) that share the current view and the key.

    Each set alone has two exact solutions; the true current view is the one they share. With
    ``previous`` (the last step's answer, {"C1": [per set], "C2": ...}) each set is first fitted from it, and the answer kept
    when every set converges to a view close to it (continuity); otherwise every set's solutions
    are found from random starts and the view common to all is taken (None if there is none)."""
    views = [v for v in views if len(v[0]) >= 6]
    if len(views) < 2:
        return None
    if previous is not None:
        fits = []
        for r1, r2, r3 in views:
            A = _design(r1, r2, r3)
            p0 = np.concatenate([previous["C1"][len(fits)], previous["C2"]])
            rms, x = _fit(A, p0)
            fits.append((rms, _member(x, r1, r2, r3)))
        if all(rms < fit_tol for rms, _ in fits) and all(_close(q, fits[0][1], 0.1) for _, q in fits):
            return {"C1": [q[:3] for _, q in fits], "C2": fits[0][1][3:]}
    sols = [solutions(*v, rng, starts=starts, fit_tol=fit_tol) for v in views]
    for q in sols[0]:
        match = [next((o for o in other if _close(q, o, 0.1)), None) for other in sols[1:]]
        if all(m is not None for m in match):
            return {"C1": [q[:3], *[m[:3] for m in match]], "C2": q[3:]}
    return None


def key_direction(C2: np.ndarray) -> np.ndarray:
    """The key position (C3, the origin) seen from C2 = (x2, y2, phi2), in the current camera's
    frame as a unit 3-vector (x right, 0, z forward) like the pinhole geometry's t."""
    c, s = np.cos(C2[2]), np.sin(C2[2])
    d = -C2[:2]
    t = np.array([d @ np.array([c, s]), 0.0, d @ np.array([-s, c])])
    n = float(np.linalg.norm(t))
    return t / n if n > 0 else t


def bearing_error(b_cur: np.ndarray, b_key: np.ndarray, phi2: float, width: int) -> float:
    """Mean |beta_cur + phi2 - beta_key| (the current view derotated onto the key's heading), in
    pixels of a ``width``-column panorama; NaN without matches."""
    if len(b_cur) == 0:
        return float("nan")
    d = np.arctan2(np.sin(b_cur + phi2 - b_key), np.cos(b_cur + phi2 - b_key))
    return float(np.mean(np.abs(d)) * width / (2.0 * np.pi))
