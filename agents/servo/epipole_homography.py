"""Epipoles + homography visual servoing: epipoles far from the target, homography near it.

Source: 000_591438af36df7527.txt, slides "Combination of Epipoles/Homographies for VS" (epipolar
control (v_F, w_F) = L_F^-1 (nu_c, nu_t) where the epipoles are good and the homography is not,
homography control (v_H, w_H) = L_H^-1 (nu13, nu33) where the homography is good and the epipoles
are not, and the combined law of "Visual Control of Nonholonomic Vehicles Exploiting Epipoles and
Homography", López-Nicolás, Guerrero, Sagüés):

    (v, w) = [ delta L_F^-1 | (1 - delta) L_H^-1 ] (nu_c, nu_t, nu13, nu33)

i.e. u = delta u_F + (1 - delta) u_H, the weight delta going from 1 (far) to 0 (near).

Frames and the two blocks are those of agents/servo/epipolar.py (``decoupling_control``,
``bounded_control``, sign conventions and derivation there: the slide's d is our -rho) and
agents/servo/homography_law.py (``homography_control``, the deck's planar-motion H from target to
current centred pixels).

Schedule (the slide gives the law, not delta(t); ours): for t < tau the epipolar block alone
(delta = 1) aligns the robot with the target's axis and heading (e_23, e_32 -> 0 along the cosine
trajectories, decoupling controller switching to the bounded one when |e_23| < e_switch). Then
delta falls from 1 to 0 as (1 + cos(pi (t - tau)/tau_blend))/2 while the homography block takes
over, where the epipoles, computed from a shrinking baseline, degrade. After tau + tau_blend,
delta = 0: the homography alone, which is well defined at the goal (H = I).

The homography block (``_homography``) is the H law of agents/servo/homography_law.py started at
t0 = tau: the slide's piecewise trajectories h13^d, h33^d ("Nonholonomic Homography based - H
based", tracking slide) from the values at tau, with T1 = tau_h / 2 and T2 = tau_h after t0, and
g_t = h13^d(T1) re-chosen at every step before T1 from the heading phi measured from H itself
(``homography_law.choose_gt``, ``heading_from_h`` with the plane's normal direction
``plane_normal``), so that the predicted heading at T2 is 0. tau_h (20 s) is long enough that
the H block does not run at the speed limit from the ~4 m behind the target where a noise-driven
sign change of e_23 can leave step 1 on the epipolar law's backward branch (agents/servo/epipolar.py,
"Noise"): saturated, h33 lags h33^d, which the heading prediction of g_t integrates.

Why g_t: h13 = 0 and h33 = 1 hold on the whole circle {(D sin phi, D (1 - cos phi), phi)} through
the goal (D the plane's distance), so a homography block that only drives h13 -> 0, h33 -> 1 along
cosines keeps whatever heading error phi step 1 leaves and ends D |sin phi| from the goal. Step 1
ends near the target, where the epipoles are noisiest (10-30 px within 1 m with 0.5 px pixel
noise), so that heading error is not small (about 1 deg: 9 cm at D = 5 m). Choosing g_t from the
heading measured from H removes that degree of freedom, as in the H law alone.

Estimation (agents.vision.planar_motion): F is ``planar_fundamental`` (RANSAC, linear fit,
Sampson refit on the inliers), H ``planar_homography`` (RANSAC, least squares on the inliers).

Start: the target search and the restarts after lost matches (too few for F or H) of every
pinhole ground law (agents/servo/law_setup.py, ``PinholeGroundLaw``). ``region``: a start more than
``region_frac`` of the half-width off the target's axis in epipole terms (|e_32(0)|, the robot's
bearing psi) is said once (``switching.epipolar_region``): with the target centred, step 1 drives
e_23 towards -e_32, i.e. the target |psi| off the optical axis, beyond the image.

Variants (``VARIANTS``): ``paper`` the slides' combination from the first image (no search,
restart or statement); ``default`` the above. The blocks are those of agents/servo/epipolar.py
and agents/servo/homography_law.py (their sign notes apply).
"""

from __future__ import annotations


import numpy as np

from agents import events as ev
from agents.base import AgentSpec, Decision
from agents.geometry import Pos, NonNeg
from agents.observations import Observation
from agents.geometry import clip_action
from agents.servo.frames import centred_pixels
from agents.servo.law_setup import Fraction, PinholeGroundLaw, PinholeLawParams, apply_variant
from agents.servo.matching import correspond
from agents.servo.switching import cosine_decay, epipolar_region, sat, search_decision, TargetSearch
from agents.servo.epipolar import bounded_control, decoupling_control, decoupling_allowed, epipole_angles, initial_e23_desired
from agents.servo.homography_law import choose_gt, desired_h, heading_from_h, homography_control
from agents.vision.planar_motion import planar_epipoles, planar_fundamental, planar_homography
from comms.messages import Message


# paper: the slides' law from the first image as it comes; default: the project's start (search,
# the epipolar region said at reset, restarts after lost matches; docstring "Variants")
VARIANTS: dict[str, dict[str, object]] = {
    "paper": {"search": False, "region": False},
    "default": {"search": True, "region": True},
}


def blend_weight(t: float, tau: float, tau_blend: float) -> float:
    """delta(t): 1 before tau, cosine down to 0 at tau + tau_blend, 0 after."""
    if t < tau:
        return 1.0
    return cosine_decay(1.0, t - tau, tau_blend)[0]


class EpipoleHomographyServo(PinholeGroundLaw):
    """Epipoles + homography visual servoing: delta-weighted epipolar and homography laws."""

    name = "servo_epipole_homography"

    class Params(PinholeLawParams):
        """The law's gains; matching, speed limits and start handling from PinholeLawParams."""

        tau: Pos = 20.0
        tau_blend: Pos = 6.0
        tau_h: Pos = 20.0               # s: T2 of the homography trajectories (T1 = tau_h / 2), from tau
        lambda_c: NonNeg = 0.5
        lambda_t: NonNeg = 0.5
        kappa_c: NonNeg = 2.0
        kappa_t: NonNeg = 2.0
        boundary: Pos = 10.0
        k_v: Pos = 0.2
        k_w: Pos = 0.1
        e_switch: Pos = 5.0
        rho_est: Pos = 4.0
        k13: Pos = 1.0
        k33: Pos = 1.0
        d_over_nz: float = -5.0
        plane_normal: tuple[float, float, float] = (0.0, 0.0, -1.0)
        region: bool | None = None      # say when the start's |e_32(0)| is beyond region_frac of the half-width
        region_frac: Fraction = 0.9     # of the half-width

        def __post_init__(self) -> None:
            apply_variant(self, VARIANTS)
            if self.d_over_nz == 0:
                raise ValueError("the plane ratio d_over_nz must not be 0")

    def reset(self, spec: AgentSpec, rng: np.random.Generator) -> None:
        super().reset(spec, rng)
        self.e0: tuple[float, float] | None = None
        self.h_start: tuple[float, float, float] | None = None
        self.gt = 0.0

    def step(self, obs: Observation, inbox: list[Message]) -> Decision:
        p = self.params
        cam = obs[p.camera]
        nan = float("nan")
        if self.search is not None and not self.search.done:
            info = {"e23": nan, "e32": nan, "e23_d": nan, "e32_d": nan, "h13": nan, "h33": nan, "h13_d": nan,
                    "h33_d": nan, "gt": nan, "delta": 1.0}
            d = search_decision(self.search, self.goal, cam, p.ratio, self.matcher, obs.t, self.spec.dt, self.name,
                                self.modes, info, p.v_max, p.w_max)
            if d is not None:
                return d
            self.t0 = obs.t
        t = obs.t - self.t0
        alpha = float(cam.K[0, 0])
        delta = blend_weight(t, p.tau, p.tau_blend)
        info = {"e23": nan, "e32": nan, "e23_d": nan, "e32_d": nan, "h13": nan, "h33": nan, "h13_d": nan,
                "h33_d": nan, "gt": nan, "delta": delta}
        xg, xc = correspond(self.goal, cam, p.ratio, self.matcher)
        xg, xc = centred_pixels(xg, cam.K), centred_pixels(xc, cam.K)
        if len(xc):
            self.last_u = float(np.mean(xc[:, 0]))
        v_F = w_F = v_H = w_H = 0.0
        events: list[str] = []
        try:
            if delta > 0:
                F, _ = planar_fundamental(xg, xc, self.rng, p.ransac_px)
                e32, e23 = planar_epipoles(F)
                info.update(e23=e23, e32=e32)
                why = epipolar_region(e32, 0.5 * cam.size[0], p.region_frac, alpha, self.name) \
                    if p.region and self.e0 is None and not self.restarted else None
                events += [why] if why else []
                v_F, w_F, mode = self._epipolar(t, e23, e32, alpha, info)
                events += self.modes.set(mode if delta == 1.0 else "blend", t)
            H, _ = planar_homography(xg, xc, self.rng, p.ransac_px)
            h13, h33 = float(H[0, 2]), float(H[2, 2])
            info.update(h13=h13, h33=h33)
            if delta < 1:
                v_H, w_H = self._homography(t, H, h13, h33, alpha, float(cam.K[1, 1]), info)
                if delta == 0.0:
                    events += self.modes.set("homography", t)
        except ValueError as err:
            events = self.modes.set("lost", t)
            info.update(mode=float(self.modes.code), v=0.0, w=0.0)
            if self.search is not None and self.restarted < p.restarts:
                # turn back towards where the target was last seen, restart from the image that shows it centred
                self.restarted += 1
                self.search = TargetSearch(p.search_w, p.search_matches, p.search_centre, p.search_centre,
                                           direction=-self.last_u)
                self.e0, self.h_start, self.gt = None, None, 0.0
                return Decision(action=np.zeros(2), info=info,
                                events=events + [ev.EH_LOST_SEARCHING.text(error=err, restart=self.restarted)])
            return Decision(action=np.zeros(2), info=info, events=events + ([ev.EH_LOST.text(error=err)] if events else []))
        a = clip_action(delta * v_F + (1 - delta) * v_H, delta * w_F + (1 - delta) * w_H, p.v_max, p.w_max)
        info.update(mode=float(self.modes.code), v=float(a[0]), w=float(a[1]))
        return Decision(action=a, info=info, events=events)

    def _homography(self, t: float, H: np.ndarray, h13: float, h33: float, ax: float, ay: float,
                    info: dict) -> tuple[float, float]:
        """The homography block: the H law's tracking (agents/servo/homography_law.py) from t0 = tau,
        with T1 = tau_h / 2, T2 = tau_h and g_t re-chosen from the heading measured from H until T1."""
        p = self.params
        if self.h_start is None:
            self.h_start = (h13, h33, t)
        h13_0, h33_0, t0 = self.h_start
        T1, T2 = 0.5 * p.tau_h, p.tau_h
        s = t - t0
        gt = choose_gt(heading_from_h(H, np.asarray(p.plane_normal), ax, ay), h13_0, h33_0, ax, T1, T2, s) \
            if s < T1 else self.gt
        self.gt = gt
        h13d, dh13d, h33d, dh33d, _ = desired_h(s, h13_0, h33_0, gt, T1, T2)
        info.update(h13_d=h13d, h33_d=h33d, gt=gt)
        return homography_control(dh13d - p.k13 * (h13 - h13d), dh33d - p.k33 * (h33 - h33d), h13, h33, ax, p.d_over_nz)

    def _epipolar(self, t: float, e23: float, e32: float, alpha: float, info: dict) -> tuple[float, float, str]:
        """The epipolar block: step 1 of agents/servo/epipolar.py, holding e^d = 0 after tau."""
        p = self.params
        if self.e0 is None:
            self.e0 = (initial_e23_desired(e23, e32, p.e_switch), e32)
        phi_psi, psi = epipole_angles(e23, e32, alpha)
        e23d, de23d = cosine_decay(self.e0[0], t, p.tau)
        e32d, de32d = cosine_decay(self.e0[1], t, p.tau)
        info.update(e23_d=e23d, e32_d=e32d)
        s_c, s_t = e23 - e23d, e32 - e32d
        if decoupling_allowed(e23, p.e_switch, self.modes.mode):
            u_c = de23d - p.lambda_c * s_c - p.kappa_c * sat(s_c, p.boundary)
            u_t = de32d - p.lambda_t * s_t - p.kappa_t * sat(s_t, p.boundary)
            v, w = decoupling_control(u_c, u_t, phi_psi, psi, alpha, p.rho_est)
            return v, w, "decoupling"
        v, w = bounded_control(s_c, s_t, e23, p.k_v, p.k_w, p.boundary)
        return v, w, "bounded"
