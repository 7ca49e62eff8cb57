"""Homography (H) visual servoing of a unicycle: input-output linearisation of (h13, h33) and
tracking of piecewise desired trajectories to the goal H = I.

Source: 000_591438af36df7527.txt, slides "Nonholonomic Homography based - H based" (H =
K (R - t n^T/d) K^-1, the planar-motion entries h11 ... h33, goal H = I), "Nonholonomic Homography
based VS" (hdot13 = ax h33 w, hdot33 = (nz/d) v - (h13/ax) w, L = [[0, ax h33], [nz/d, -h13/ax]],
(v, w) = L^-1 (nu13, nu33)) and the tracking slide (nu = hdot^d - k (h - h^d), the trajectories on
[0, T1], (T1, T2] and t > T2).

Frame: the deck's, as derived in agents/vision/homography.py ``planar_motion_homography``: H maps
target-image to current-image centred pixels (``frames.centred_pixels``), the robot at (x, z, phi)
in the target camera frame (``frames.deck_pose``), n the plane normal in the target camera frame
pointing from the plane towards the camera, d > 0 its distance; for a wall facing the target at
distance D, n = (0, 0, -1) and nz/d = -1/D. The derivatives above follow from a = x c + z s,
b = -x s + z c with adot = b w, bdot = v - a w (tested with finite differences).

    w = nu13 / (ax h33),   v = (d/nz) (nu33 + h13 nu13 / (ax^2 h33))      (the slide's L^-1)

L is singular only for h33 = 0 (the plane seen edge-on); the law stops (mode "lost") if |h33| <
``h33_min``. d/nz is a rough estimate (``d_over_nz``, metres, its sign is the plane's side); an
error in it scales v only.

The remaining degree of freedom. h13 = 0 and h33 = 1 hold on the whole circle
{(D sin(phi), D (1 - cos(phi)), phi)} through the goal, so two outputs cannot fix the pose alone.
Because hdot13 = ax h33 w exactly, phi(T2) = phi(0) + (1/ax) int_0^T2 hdot13^d / h33^d dt under
perfect tracking, and that integral is linear in the slide's free value g_t = h13^d(T1). We choose
g_t so that phi(T2) = 0 (``choose_gt``), with phi(0) measured from H itself (h11, h31, ... with the
plane's normal direction; the distance d cancels), so the robot reaches the circle's point with
phi = 0: the goal. With ``replan`` (default) g_t is chosen again at every step of [0, T1] from the
heading measured then (the same formula from t to T2), a feedback on the remaining degree of
freedom that removes the drift of tracking errors and zero-order hold. The slide's phi_t(t)/phi_t(T1) in (T1, T2] (the figure that defines phi_t is
missing) is taken as (1 + cos(pi (t - T1)/(T2 - T1)))/2: it has zero slope at T1, where the
slide's h13^d of [0, T1] arrives with zero slope, and at T2, so hdot13^d is continuous (a parabola
would kink at T1). hdot33^d is continuous at T1 when T2 = 2 T1 (the default).

Variants (``VARIANTS``): ``paper`` the slide's tracking law with g_t chosen once from the
first image's heading, the linear planar-motion H and the scenario's T1, T2, from the first image
as it comes; ``default`` adds the target ``search`` (agents/servo/law_setup.py, ``PinholeGroundLaw``, with restarts
after lost matches: the search turns towards where the target was last seen and the law re-plans
from there), ``replan`` (g_t re-chosen from the measured heading until T1), ``stretch`` (T1, T2
scaled so the planned speed peaks at ``v_frac`` v_max), ``refine`` (3-parameter fit of H) and the
``heading`` filter. Measured on the grid (benchmarks/out/servo_variants.md).
"""

from __future__ import annotations

from typing import Annotated

import msgspec
import numpy as np

from agents import events as ev
from agents.base import AgentSpec, Decision
from agents.geometry import Pos
from agents.observations import Observation
from agents.geometry import clip_action
from agents.servo.frames import centred_pixels
from agents.servo.law_setup import Fraction, PinholeGroundLaw, PinholeLawParams, apply_variant
from agents.servo.matching import correspond
from agents.servo.switching import TargetSearch
from agents.vision.homography import planar_motion_from_homography, planar_motion_homography
from agents.vision.planar_motion import planar_homography
from comms.messages import Message


# paper: the slide's tracking with g_t chosen once from the first image, the linear H and fixed
# T1, T2; default: the project's (docstring "Variants")
VARIANTS: dict[str, dict[str, object]] = {
    "paper": {"search": False, "stretch": False, "replan": False, "refine": False, "heading_gain": 1.0},
    "default": {"search": True, "stretch": True, "replan": True, "refine": True, "heading_gain": 0.1},
}


def h_outputs_jacobian(h13: float, h33: float, alpha: float, nz_over_d: float) -> np.ndarray:
    """L with d/dt (h13, h33) = L (v, w) (the slide's)."""
    return np.array([[0.0, alpha * h33], [nz_over_d, -h13 / alpha]])


def homography_control(nu13: float, nu33: float, h13: float, h33: float, alpha: float, d_over_nz: float) -> tuple[float, float]:
    """(v, w) = L^-1 (nu13, nu33)."""
    w = nu13 / (alpha * h33)
    v = d_over_nz * (nu33 + h13 * nu13 / (alpha**2 * h33))
    return float(v), float(w)


def desired_h(t: float, h13_0: float, h33_0: float, gt: float, T1: float, T2: float) -> tuple[float, float, float, float, str]:
    """(h13^d, dh13^d/dt, h33^d, dh33^d/dt, stage) of the slide's piecewise trajectories."""
    if t <= T1:
        r = t / T1
        h13 = (h13_0 - gt) * (r * r - 2 * r + 1) + gt
        dh13 = (h13_0 - gt) * (2 * r - 2) / T1
        h33 = 0.5 * (1 - h33_0) * (r * r + 1) + 0.5 * (3 * h33_0 - 1)
        dh33 = (1 - h33_0) * r / T1
        return h13, dh13, h33, dh33, "track_T1"
    if t <= T2:
        D = T2 - T1
        r = (t - T1) / D
        h13 = 0.5 * gt * (1 + np.cos(np.pi * r))
        dh13 = -0.5 * gt * np.pi * np.sin(np.pi * r) / D
        h33 = 0.5 * (h33_0 - 1) * (r * r - 2 * r + 1) + 1
        dh33 = 0.5 * (h33_0 - 1) * (2 * r - 2) / D
        return h13, dh13, h33, dh33, "track_T2"
    return 0.0, 0.0, 1.0, 0.0, "hold"


def _desired_rates(ts: np.ndarray, h13_0: float, h33_0: float, gt: float, T1: float, T2: float) -> tuple[np.ndarray, np.ndarray]:
    """(dh13^d/dt, h33^d) of ``desired_h`` at the times ``ts`` (t <= T2), vectorised for ``choose_gt``."""
    ts = np.asarray(ts, dtype=float)
    r1 = ts / T1
    D = T2 - T1
    r2 = (ts - T1) / D
    first = ts <= T1
    dh13 = np.where(first, (h13_0 - gt) * (2 * r1 - 2) / T1, -0.5 * gt * np.pi * np.sin(np.pi * r2) / D)
    h33 = np.where(first, 0.5 * (1 - h33_0) * (r1 * r1 + 1) + 0.5 * (3 * h33_0 - 1),
                   0.5 * (h33_0 - 1) * (r2 * r2 - 2 * r2 + 1) + 1)
    return dh13, h33


def choose_gt(phi: float, h13_0: float, h33_0: float, alpha: float, T1: float, T2: float, t0: float = 0.0,
              n: int = 301) -> float:
    """g_t such that the predicted final heading phi(T2) = phi(t0) + (1/ax) int_t0^T2 hdot13^d/h33^d
    is 0, with phi = phi(t0) measured now (t0 = 0 at the start; later t0 re-plans online)."""
    ts = np.linspace(t0, T2, n)

    def integral(gt: float) -> float:
        dh13, h33 = _desired_rates(ts, h13_0, h33_0, gt, T1, T2)
        f = dh13 / h33
        return float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(ts)))
    a0 = integral(0.0)
    a1 = integral(1.0) - a0  # the integral is linear in gt
    if abs(a1) < 1e-12:
        raise ValueError("the trajectories cannot correct the heading (degenerate T1, T2)")
    return float((-alpha * phi - a0) / a1)


def stretched_times(h13_0: float, h33_0: float, gt: float, ax: float, d_over_nz: float,
                    T1: float, T2: float, v_peak: float, n: int = 201) -> tuple[float, float]:
    """(T1, T2) scaled up (never down) so that the planned speed stays below ``v_peak``.

    Under tracking v = (d/nz) (dh33^d/dt + h13^d dh13^d/dt / (ax^2 h33^d)) (the slide's L^-1 with
    nu = dh^d/dt), which scales as 1/T at a given shape; its largest value on the planned
    trajectories fixes the factor. With fixed times, v saturates for seconds from far starts
    (h33(0) > 2: more than the plane's distance behind the goal), h33 lags h33^d, and the heading
    chosen through g_t, which assumes tracking, is missed."""
    ts = np.linspace(0.0, T2, n)
    out = [desired_h(t, h13_0, h33_0, gt, T1, T2) for t in ts]
    h13, dh13, h33, dh33 = (np.array([o[i] for o in out]) for i in range(4))
    v = np.abs(d_over_nz * (dh33 + h13 * dh13 / (ax * ax * h33)))
    k = max(1.0, float(v.max()) / v_peak)
    return T1 * k, T2 * k


def refine_planar_motion(H: np.ndarray, xg: np.ndarray, xc: np.ndarray, normal: np.ndarray, ax: float,
                         ay: float) -> tuple[np.ndarray, float]:
    """(H, phi) of the planar-motion homography of a pose (x/d, z/d, phi) that minimises the
    transfer errors of the matches xg -> xc (centred pixels), started from the decomposition of H.

    The deck's H has 3 degrees of freedom for a known plane normal (``planar_motion_homography``)
    where the linear fit has 6; the linear fit's algebraic error also biases it with noisy pixels,
    most while the wall is seen obliquely (about 1 deg of heading with 0.5 px on 50 points), and
    g_t carries that bias to the goal. Noise-free the fit is exact and this returns H."""
    from scipy.optimize import least_squares

    n = np.asarray(normal, float)
    x0 = np.array(planar_motion_from_homography(H, n, 1.0, ax, ay))
    xg, xc = np.asarray(xg, float), np.asarray(xc, float)
    hg = np.column_stack([xg, np.ones(len(xg))])

    def res(q: np.ndarray) -> np.ndarray:
        h = hg @ planar_motion_homography(q[0], q[1], q[2], n, 1.0, ax, ay).T
        return (h[:, :2] / h[:, 2:3] - xc).ravel()

    if len(xg) < 3 or not np.all(np.isfinite(res(x0))):
        return H, float(x0[2])
    r = least_squares(res, x0, method="lm", xtol=1e-10, ftol=1e-10, max_nfev=50)
    if not np.all(np.isfinite(r.x)) or r.cost > 0.5 * float(np.sum(res(x0) ** 2)):
        return H, float(x0[2])
    return planar_motion_homography(r.x[0], r.x[1], r.x[2], n, 1.0, ax, ay), float(r.x[2])


def heading_from_h(H: np.ndarray, normal: np.ndarray, ax: float, ay: float) -> float:
    """phi from a planar-motion H and the plane's normal direction (the distance cancels)."""
    return planar_motion_from_homography(H, normal, 1.0, ax, ay)[2]


class HomographyServo(PinholeGroundLaw):
    """Homography (H) visual servoing: tracking of h13, h33 to H = I with the heading fixed through g_t."""

    name = "servo_homography"

    class Params(PinholeLawParams):
        """The law's gains; matching, speed limits and start handling from PinholeLawParams."""

        T1: Pos = 15.0
        T2: Pos = 30.0
        k13: Pos = 1.0
        k33: Pos = 1.0
        d_over_nz: float = -5.0                  # m: plane distance / n_z (target camera frame)
        plane_normal: tuple[float, float, float] = (0.0, 0.0, -1.0)
        gt: float | None = None                  # None: chosen so that phi(T2) = 0
        replan: bool | None = None               # re-choose g_t from the measured heading until T1
        h33_min: Pos = 0.05
        ransac_px: Pos = 2.0
        stretch: bool | None = None              # T1, T2 stretched so v stays within v_max
        v_frac: Annotated[float, msgspec.Meta(gt=0, le=1)] = 1.0   # of v_max, the planned peak speed (stretch; 0.6 timed out from 5-7 m in the 40 s scenario)
        refine: bool | None = None               # 3-parameter planar-motion fit of H
        heading_gain: Annotated[float, msgspec.Meta(gt=0, le=1)] | None = None  # phi filter weight (1: none)
        search_start: Fraction = 0.05            # first image: the target centred, as while rotating

        def __post_init__(self) -> None:
            apply_variant(self, VARIANTS)
            if self.T2 <= self.T1:
                raise ValueError(f"the time T2 must be greater than T1 (T1={self.T1}, T2={self.T2})")
            if self.d_over_nz == 0:
                raise ValueError("the plane ratio d_over_nz must not be 0")

    def reset(self, spec: AgentSpec, rng: np.random.Generator) -> None:
        super().reset(spec, rng)
        self.init: tuple[float, float, float, float] | None = None   # h13_0, h33_0, phi0, gt
        self.T1, self.T2 = self.params.T1, self.params.T2
        self.phi: float | None = None                                 # filtered heading (heading)
        self.w_last = 0.0

    def heading(self, phi_measured: float) -> float:
        """phi filtered with the commanded rotation: phi_k = (1 - a)(phi_k-1 + w_k-1 dt) + a phi_measured
        (a = ``heading_gain``; 1: the measurement alone). The heading that g_t corrects is measured
        from one noisy H at every step; with 0.5 px the last re-plan before T1 fixed the final
        heading to within ~1 deg, 5 cm at the goal from 5 m."""
        a = self.params.heading_gain
        self.phi = phi_measured if self.phi is None or a >= 1.0 else \
            (1.0 - a) * (self.phi + self.w_last * self.spec.dt) + a * phi_measured
        return self.phi

    def measure(self, cam) -> tuple[np.ndarray, int]:
        """H (goal -> current, h22 = 1) and its inlier count: RANSAC and the linear fit, then
        (``refine``) the 3-parameter planar-motion fit on the inliers (``refine_planar_motion``)."""
        p = self.params
        xg, xc = correspond(self.goal, cam, p.ratio, self.matcher)
        xg, xc = centred_pixels(xg, cam.K), centred_pixels(xc, cam.K)
        if len(xc):
            self.last_u = float(np.mean(xc[:, 0]))
        H, inl = planar_homography(xg, xc, self.rng, p.ransac_px)
        if p.refine:
            H, _ = refine_planar_motion(H, xg[inl], xc[inl], np.asarray(p.plane_normal), float(cam.K[0, 0]), float(cam.K[1, 1]))
        return H, int(inl.sum())

    def step(self, obs: Observation, inbox: list[Message]) -> Decision:
        p = self.params
        cam = obs[p.camera]
        ax, ay = float(cam.K[0, 0]), float(cam.K[1, 1])
        nan = float("nan")
        info = {"h11": nan, "h13": nan, "h31": nan, "h33": nan, "h13_d": nan, "h33_d": nan, "gt": nan, "inliers": 0.0}
        if self.search is not None and not self.search.done:
            _, xc = correspond(self.goal, cam, p.ratio, self.matcher)
            w, events = self.search.step(centred_pixels(xc, cam.K), 0.5 * cam.size[0], ax, self.spec.dt, obs.t, self.name)
            if not self.search.done:
                events = self.modes.set("search", obs.t) + events
                info.update(mode=float(self.modes.code), v=0.0, w=w)
                return Decision(action=clip_action(0.0, w, p.v_max, p.w_max), info=info, events=events)
            self.t0 = obs.t
        t = obs.t - self.t0
        try:
            H, n_in = self.measure(cam)
            if abs(H[2, 2]) < p.h33_min:
                raise ValueError(f"h33 = {H[2, 2]:.3g}: the plane is seen edge-on")
        except ValueError as err:
            events = self.modes.set("lost", obs.t)
            info.update(mode=float(self.modes.code), v=0.0, w=0.0)
            if self.search is not None and self.restarted < p.restarts:
                # turn back towards where the target was last seen; re-plan from the image that shows it centred
                self.restarted += 1
                self.search = TargetSearch(p.search_w, p.search_matches, p.search_centre, direction=-self.last_u)
                self.init, self.phi, self.T1, self.T2 = None, None, p.T1, p.T2
                return Decision(action=np.zeros(2), info=info,
                                events=events + [ev.SERVO_LOST_SEARCHING.text(what="homography", error=err, restart=self.restarted)])
            return Decision(action=np.zeros(2), info=info,
                            events=events + ([ev.SERVO_LOST.text(what="homography", error=err)] if events else []))
        h13, h33 = float(H[0, 2]), float(H[2, 2])
        if self.init is None:
            phi0 = self.heading(heading_from_h(H, np.asarray(p.plane_normal), ax, ay))
            gt = p.gt if p.gt is not None else choose_gt(phi0, h13, h33, ax, self.T1, self.T2)
            if p.stretch:
                self.T1, self.T2 = stretched_times(h13, h33, gt, ax, p.d_over_nz, p.T1, p.T2, p.v_frac * p.v_max)
                gt = p.gt if p.gt is not None else choose_gt(phi0, h13, h33, ax, self.T1, self.T2)
            self.init = (h13, h33, phi0, gt)
        else:
            phi_now = self.heading(heading_from_h(H, np.asarray(p.plane_normal), ax, ay))
        h13_0, h33_0, phi0, gt = self.init
        T1, T2 = self.T1, self.T2
        if p.gt is None and p.replan and 0.0 < t < T1:
            # feedback on the remaining degree of freedom: re-plan g_t from the heading measured now
            gt = choose_gt(phi_now, h13_0, h33_0, ax, T1, T2, t)
            self.init = (h13_0, h33_0, phi0, gt)
        h13d, dh13d, h33d, dh33d, stage = desired_h(t, h13_0, h33_0, gt, T1, T2)
        nu13 = dh13d - p.k13 * (h13 - h13d)
        nu33 = dh33d - p.k33 * (h33 - h33d)
        v, w = homography_control(nu13, nu33, h13, h33, ax, p.d_over_nz)
        events = self.modes.set(stage, obs.t)
        a = clip_action(v, w, p.v_max, p.w_max)
        self.w_last = float(a[1])
        info.update(h11=float(H[0, 0]), h13=h13, h31=float(H[2, 0]), h33=h33, h13_d=h13d, h33_d=h33d, gt=gt,
                    inliers=float(n_in), mode=float(self.modes.code), v=float(a[0]), w=float(a[1]))
        return Decision(action=a, info=info, events=events)
