"""Epipolar (FM) visual servoing of a unicycle: sliding mode, decoupling and bounded controllers.

Source: 000_591438af36df7527.txt, slides "Nonholonomic Epipolar Visual Servoing - FM based"
(epipoles e_cx, e_tx, the matrix L, the singularity, the two steps "alignment with the target" and
"depth correction", the error system in xi_23 = e_23 - e_23^d, xi_32 = e_32 - e_32^d, the desired
cosine trajectories, the sliding surfaces, the decoupling-based controller u_db with its
singularity phi - psi = n pi, the bounded controller u_b, the switching between them).

Frame (``frames.deck_pose``): target camera at the origin looking along +z, the robot at
(x, z, phi), x lateral right, phi counter-clockwise from above, xdot = -v sin(phi),
zdot = v cos(phi). Image x-coordinates are centred pixels (``frames.centred_pixels``).

Derivation (the extracted slides mix two sign conventions, so we derive the law again and test it
against finite differences). Let rho = |(x, z)| and psi = atan2(x, -z) the heading that points the
robot at the target's centre (psi = 0 behind the target on its axis). Projecting the centres:

    e_23 (target centre in the current image) = ax tan(phi - psi)       [slide: phi-psi = arctan(e23/ax)]
    e_32 (current centre in the target image) = ax x / z = -ax tan(psi)
    psidot = -v sin(phi - psi) / rho

    d/dt [e_23, e_32] = L u,  L = [[ ax sin(phi-psi) / (rho cos^2(phi-psi)),  ax / cos^2(phi-psi)],
                                   [ ax sin(phi-psi) / (rho cos^2 psi),        0                ]]

This is the slide's L with its signed distance d = -rho. Inverting it gives the slide's
decoupling-based controller (with d_23e -> -rho_e, rho_e a rough constant estimate; the sliding mode
absorbs the error):

    v_db = rho_e cos^2(psi) u_t / (ax sin(phi - psi)),   w_db = (cos^2(phi-psi) u_c - cos^2(psi) u_t) / ax,
    u_c = de23d/dt - lambda_c s_c - kappa_c sign(s_c),   u_t = de32d/dt - lambda_t s_t - kappa_t sign(s_t),

and the bounded controller (the slide's with d -> -rho: the v sign flips)

    v_b = -k_v sign(s_t sin(phi - psi)),   w_b = -k_w sign(s_c).

``sign`` has a boundary layer (``switching.sat``) against chattering in discrete time.

Step 1 (alignment, t <= tau): e_23 and e_32 follow e^d(t) = e(0)/2 (1 + cos(pi t / tau)), e_23^d
multiplied by sigma = -sign(e_23(0) e_32(0)) so that the robot drives forward (the desired e_23 and
e_32 then have opposite signs; if the initial e_23 has the other sign the robot first crosses the
singularity under the bounded controller; ``initial_e23_desired`` also handles a singular start). The decoupling controller runs while
|e_23| > ``e_switch`` px, i.e. |sin(phi - psi)| >= sin(atan(e_switch / ax)); near the singularity
the bounded one takes over, so nothing is divided by a near-zero sine.

Step 2 (depth correction, t > tau): on the target's axis e_23 = e_32 = 0 whatever the depth, so
the third view gives the depth: the epipole e_12 (the current camera's centre in the initial image)
moves monotonically along the image of the axis and reaches e_13 (the target's centre in the
initial image, from the initial and target images) at the goal. v drives e_12 to e_13 along a
cosine trajectory, input-output linearised like the slide's second row of L written for the pair
(initial, current) instead of (target, current) (``depth_sensitivity``):

    de_12/dt = g v,   g = -ax sin(arctan(e_21/ax)) / (rho_e cos^2(arctan(e_12/ax))),
    v = (de_12^d/dt - lambda_depth s) / g,   s = e_12 - e_12^d,

with e_21 (the initial camera's centre in the current image) from the same F(initial, current)
and rho_e the rough distance ``rho_est`` (the initial-current distance, the slide's d_23e for
this pair). g is recomputed at every step, its sign from the measured e_21: a gain fixed at the
start of step 2 is wrong in size where noise leaves step 1 metres from the target (see below),
and one bad e_12 at that instant (SIFT matches) would fix the wrong sign, a positive feedback,
for the whole step. w keeps e_23 at 0 until e_12 is within ``e_near``
px of e_13, where F(current, target) loses its baseline. Limitation: an initial view on the
target's axis gives no depth information (e_12 = e_13 and e_21 = 0 along the whole axis); g is
floored by ``sin_min`` and the depth is then not corrected.

Estimation. Every F is the planar-motion F of agents.vision.planar_motion
(``planar_fundamental``): seeded RANSAC on 3-point samples, the linear fit on the inliers, then a
Sampson-distance refit on them (``refine_planar_fundamental``), which removes most of the linear
fit's bias of the epipoles towards the image centre (with 0.5 px, for the pair (pose A, target):
-11 px -> -1 px).

Noise (0.5 px, benchmarks/bench_servo_laws.py). Two effects bound the final error:

* Near the target F(current, target) loses its baseline: the translation direction psi, hence
  e_23 and e_32, carry 10-30 px of noise within 1 m (measured, 60 points), while their difference
  phi = arctan(e_23/ax) - arctan(e_32/ax) stays within 0.3 deg. A noise-driven sign change of e_23
  near the end of step 1 can put the sliding-mode law on its backward branch (e_23 and e_32 of the
  same sign: v < 0 reduces e_32), which is still a solution of step 1 but ends it up to ~2.5 m
  behind the target; step 2 then covers that distance.
* Step 2 stops where e_12 = e_13, on the initial camera's ray through the target. An error
  delta_e of e_13 - e_12 moves the stop by delta_e / |de_12/dz| along the axis, and a lateral
  error x left by step 1 by x / tan(gamma), gamma the angle between that ray and the target's
  axis. At the goal the initial image's noise is common to e_12 and e_13 and the current image's
  is averaged over the frames of the slow end of the cosine, but the goal image is one noisy
  image: its noise alone gives e_13 a standard deviation of 1.0-1.7 px (100 draws, 60 points),
  and |de_12/dz| = 42, 19, 29, 14 px/m from poses A, B, D, E (gamma = 21, 11, 14, 6 deg), a 1-sigma
  floor of 2.7, 5.3, 4.7, 12.5 cm along the axis. The measured final errors (2 seeds) lie within
  about twice that floor; more features, not a different control, would lower it.

Start: the target search and the restarts after lost matches (too few for F or H) of every
pinhole ground law (agents/servo/law_setup.py, ``PinholeGroundLaw``). ``region``: a start more than
``region_frac`` of the half-width off the target's axis in epipole terms (|e_32(0)|, the robot's
bearing psi) is said once (``switching.epipolar_region``): with the target centred, step 1 drives
e_23 towards -e_32, i.e. the target |psi| off the optical axis, beyond the image.

Variants (``VARIANTS``): ``paper`` the slides' law from the first image as it comes (no search,
no restart, nothing said); ``default`` the above. Printed inconsistencies (both variants follow
the derivation above): the slides' L and u_b are written with the signed distance d (= -rho here,
the v sign of u_b flips), and their depth step is not printed (the third-view depth correction is
the project's, see "Step 2").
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
from agents.servo.matching import correspond, ImageMatcher
from agents.servo.switching import cosine_decay, epipolar_region, sat, search_decision, TargetSearch
from agents.vision.planar_motion import planar_epipoles, planar_fundamental
from comms.messages import Message


# paper: the slides' law from the first image as it comes; default: the project's start (search,
# the epipolar region said at reset, restarts after lost matches; docstring "Variants")
VARIANTS: dict[str, dict[str, object]] = {
    "paper": {"search": False, "region": False},
    "default": {"search": True, "region": True},
}


def epipole_angles(e23: float, e32: float, alpha: float) -> tuple[float, float]:
    """(phi - psi, psi) from the two epipoles (centred pixels): phi - psi = atan(e23/ax),
    psi = -atan(e32/ax)."""
    return float(np.arctan(e23 / alpha)), float(-np.arctan(e32 / alpha))


def epipole_jacobian(phi_psi: float, psi: float, alpha: float, rho: float) -> np.ndarray:
    """L with d/dt (e_23, e_32) = L (v, w) (see the module docstring)."""
    s, c2, cp2 = np.sin(phi_psi), np.cos(phi_psi) ** 2, np.cos(psi) ** 2
    return np.array([[alpha * s / (rho * c2), alpha / c2], [alpha * s / (rho * cp2), 0.0]])


def decoupling_control(u_c: float, u_t: float, phi_psi: float, psi: float, alpha: float, rho_e: float) -> tuple[float, float]:
    """u_db = L^-1 (u_c, u_t) with the estimated distance rho_e (the slide's u_db, d = -rho)."""
    s, c2, cp2 = np.sin(phi_psi), np.cos(phi_psi) ** 2, np.cos(psi) ** 2
    v = rho_e * cp2 * u_t / (alpha * s)
    w = (c2 * u_c - cp2 * u_t) / alpha
    return float(v), float(w)


def bounded_control(s_c: float, s_t: float, e23: float, k_v: float, k_w: float, eps: float) -> tuple[float, float]:
    """u_b = (-k_v sign(s_t sin(phi - psi)), -k_w sign(s_c)); sin(phi - psi) has the sign of
    e_23 = ax tan(phi - psi), and each sign has a boundary layer (eps px; eps^2 for the product)."""
    return -k_v * sat(s_t * e23, eps * eps), -k_w * sat(s_c, eps)


def decoupling_allowed(e23: float, e_switch: float, mode: str) -> bool:
    """Decoupling controller while |e_23| > e_switch; back from the bounded one only once
    |e_23| > 2 e_switch (hysteresis, so the switching does not chatter at the threshold)."""
    return abs(e23) > (2.0 * e_switch if mode == "bounded" else e_switch)


def initial_e23_desired(e23: float, e32: float, e_min: float) -> float:
    """sigma e_23(0) with sigma = -sign(e_23(0) e_32(0)): the desired e_23 starts with the sign
    opposite to e_32 (forward motion). At a singular start (|e_23(0)| < 4 e_min, beyond the
    hysteresis of ``decoupling_allowed``) we take e_23^d(0) = -e_32(0): then tan(phi - psi) = tan(psi),
    phi = 2 psi, the heading of the circle through the robot tangent to the target's axis at the
    target, and the bounded controller turns the robot off the singularity towards it. On the
    target's axis (e_32(0) = 0) e_23 keeps its own sign."""
    if e32 == 0.0:
        return e23
    if abs(e23) < 4.0 * e_min:
        return -e32
    return -float(np.sign(e32)) * abs(e23)


def depth_sensitivity(e12: float, e21: float, alpha: float, rho12: float, sin_min: float) -> float:
    """de_12/dv (px per m) of the initial/current pair: the slide's second row of L written for
    views 1 (initial) and 2 (current) instead of 3 and 2 (000_591438af36df7527.txt, FM error system:
    xi_32 dot = -ax sin(phi_2 - psi_2) v / (d_23 cos^2 psi_2) with phi_2 - psi_2 = arctan(e_23/ax)):

        de_12/dv = -ax sin(arctan(e_21/ax)) / (rho_12 cos^2(arctan(e_12/ax)))

    (for the pair (target, current) our ``epipole_jacobian`` has the opposite sign, d_23 = -rho;
    here camera 1 is behind the robot, so the slide's sign is kept; checked against finite
    differences in tests/agents/servo/test_epipolar.py). rho_12 (initial-current distance) is a rough
    estimate (``rho_est``); |sin| is floored at ``sin_min`` (the robot moving along the initial
    camera's ray carries no depth information)."""
    s = np.sin(np.arctan(e21 / alpha))
    s = (1.0 if s >= 0 else -1.0) * max(abs(s), sin_min)
    return float(-alpha * s / (rho12 * np.cos(np.arctan(e12 / alpha)) ** 2))


class EpipolarServo(PinholeGroundLaw):
    """Epipolar (FM) visual servoing: sliding-mode decoupling/bounded switching, then depth from a third view."""

    name = "servo_epipolar"

    class Params(PinholeLawParams):
        """The law's gains; matching, speed limits and start handling from PinholeLawParams."""

        tau: Pos = 20.0                 # duration of step 1 (s)
        tau_depth: Pos = 15.0           # duration of the desired trajectory of step 2 (s)
        lambda_c: NonNeg = 0.5
        lambda_t: NonNeg = 0.5
        kappa_c: NonNeg = 2.0           # px/s
        kappa_t: NonNeg = 2.0
        boundary: Pos = 10.0            # px, boundary layer of sign()
        k_v: Pos = 0.2                  # bounded controller (m/s, rad/s)
        k_w: Pos = 0.1
        e_switch: Pos = 5.0             # px: bounded controller while |e_23| < e_switch
        rho_est: Pos = 4.0              # m, rough distance to the target (the slide's d_23e)
        lambda_depth: Pos = 0.5         # 1/s
        sin_min: Pos = 0.05             # floor of |sin(arctan(e_21/ax))| in the depth gain
        k_w_depth: NonNeg = 0.5         # 1/s
        e_near: NonNeg = 3.0            # px
        region: bool | None = None      # say when the start's |e_32(0)| is beyond region_frac of the half-width
        region_frac: Fraction = 0.9     # of the half-width

        def __post_init__(self) -> None:
            apply_variant(self, VARIANTS)

    def reset(self, spec: AgentSpec, rng: np.random.Generator) -> None:
        super().reset(spec, rng)
        self.initial = None
        self.init_matcher = None
        self.e0: tuple[float, float] | None = None
        self.depth: dict | None = None

    # -- measurements -------------------------------------------------------------------------
    def _epipoles(self, ref, cur, matcher) -> tuple[float, float, int]:
        """(e in ref image, e in cur image, inliers) from the planar F of ref -> cur (RANSAC, then
        the Sampson refit of ``agents.vision.planar_motion.planar_fundamental``)."""
        xr, xc = correspond(ref, cur, self.params.ratio, matcher)
        K = cur.K
        if ref is self.goal and len(xc):
            self.last_u = float(np.mean(xc[:, 0]) - K[0, 2])
        F, inl = planar_fundamental(centred_pixels(xr, K), centred_pixels(xc, K), self.rng, self.params.ransac_px)
        e_ref, e_cur = planar_epipoles(F)
        return e_ref, e_cur, int(inl.sum())

    def step(self, obs: Observation, inbox: list[Message]) -> Decision:
        p = self.params
        cam = obs[p.camera]
        info = {"e23": np.nan, "e32": np.nan, "e23_d": np.nan, "e32_d": np.nan, "e12": np.nan, "e13": np.nan,
                "e12_d": np.nan, "e21": np.nan, "sin_phi_psi": np.nan, "inliers": 0.0}
        if self.search is not None and not self.search.done:
            d = search_decision(self.search, self.goal, cam, p.ratio, self.matcher, obs.t, self.spec.dt, self.name,
                                self.modes, dict(info, phase=0.0), p.v_max, p.w_max)
            if d is not None:
                return d
            self.t0 = obs.t
        t = obs.t - self.t0
        if self.initial is None:
            self.initial = cam
            if p.features == "image":
                self.init_matcher = ImageMatcher(cam.image)
        alpha = float(cam.K[0, 0])
        try:
            e32, e23, n_in = self._epipoles(self.goal, cam, self.matcher)
        except ValueError as err:
            return self._lost(t, info, 0.0, "epipoles", err)
        info.update(e23=e23, e32=e32, inliers=float(n_in))
        phi_psi, psi = epipole_angles(e23, e32, alpha)
        info["sin_phi_psi"] = float(np.sin(phi_psi))
        if self.e0 is None:
            why = epipolar_region(e32, 0.5 * cam.size[0], p.region_frac, alpha, self.name) \
                if p.region and not self.restarted else None
            region_event = [why] if why else []
            self.e0 = (initial_e23_desired(e23, e32, p.e_switch), e32)
        else:
            region_event = []
        if t < p.tau:
            phase = 1.0
            e23d, de23d = cosine_decay(self.e0[0], t, p.tau)
            e32d, de32d = cosine_decay(self.e0[1], t, p.tau)
            s_c, s_t = e23 - e23d, e32 - e32d
            info.update(e23_d=e23d, e32_d=e32d)
            if decoupling_allowed(e23, p.e_switch, self.modes.mode):
                u_c = de23d - p.lambda_c * s_c - p.kappa_c * sat(s_c, p.boundary)
                u_t = de32d - p.lambda_t * s_t - p.kappa_t * sat(s_t, p.boundary)
                v, w = decoupling_control(u_c, u_t, phi_psi, psi, alpha, p.rho_est)
                events = self.modes.set("decoupling", t)
            else:
                v, w = bounded_control(s_c, s_t, e23, p.k_v, p.k_w, p.boundary)
                events = self.modes.set("bounded", t)
        else:
            phase = 2.0
            try:
                v, w, events = self._depth_step(cam, t, e23, e32, alpha, info)
            except ValueError as err:
                return self._lost(t, info, phase, "depth", err)
        a = clip_action(v, w, p.v_max, p.w_max)
        info.update(mode=float(self.modes.code), phase=phase, v=float(a[0]), w=float(a[1]))
        return Decision(action=a, info=info, events=region_event + events)

    def _lost(self, t: float, info: dict, phase: float, what: str, err: Exception) -> Decision:
        """Too few matches: stop; with ``search`` (at most ``restarts`` times) turn back towards
        the side where the target was last seen and restart the law from the image that shows it
        centred (a new initial view, new desired trajectories)."""
        p = self.params
        events = self.modes.set("lost", t)
        info.update(mode=float(self.modes.code), phase=phase, v=0.0, w=0.0)
        if self.search is not None and self.restarted < p.restarts:
            self.restarted += 1
            self.search = TargetSearch(p.search_w, p.search_matches, p.search_centre, p.search_centre,
                                       direction=-self.last_u)
            self.initial, self.init_matcher, self.e0, self.depth = None, None, None, None
            return Decision(action=np.zeros(2), info=info,
                            events=events + [ev.SERVO_LOST_SEARCHING.text(what=what, error=err, restart=self.restarted)])
        return Decision(action=np.zeros(2), info=info, events=events + ([ev.SERVO_LOST.text(what=what, error=err)] if events else []))

    def _depth_step(self, cam, t: float, e23: float, e32: float, alpha: float, info: dict) -> tuple[float, float, list[str]]:
        """Step 2: v drives e_12 to e_13 (third view), w keeps e_23 = 0, then phi = 0 (see module docstring)."""
        p = self.params
        e12, e21, _ = self._epipoles(self.initial, cam, self.init_matcher)
        if self.depth is None:
            e13, _, _ = self._epipoles(self.initial, self.goal, self.init_matcher)
            self.depth = {"e13": e13, "e12_0": e12, "t0": t}
        d = self.depth
        off, doff = cosine_decay(d["e12_0"] - d["e13"], t - d["t0"], p.tau_depth)
        e12d = d["e13"] + off
        s = e12 - e12d
        g = depth_sensitivity(e12, e21, alpha, p.rho_est, p.sin_min)
        v = (doff - p.lambda_depth * s) / g
        if abs(e12 - d["e13"]) > p.e_near:
            w = -p.k_w_depth * np.arctan(e23 / alpha)       # point at the target's centre
        else:
            w = -p.k_w_depth * (np.arctan(e23 / alpha) - np.arctan(e32 / alpha))  # phi -> 0
        info.update(e12=e12, e13=d["e13"], e12_d=e12d, e21=e21)
        return v, w, self.modes.set("depth", t)
