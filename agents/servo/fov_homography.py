"""Homography-based control with field-of-view constraints: the 3-step and the 5-step schemes.

Source: 000_591438af36df7527.txt, slides "Visual control with FoV constraints" (the planar-motion
homography h11 ... h33, "Goal: H = I", the particular homographies, "Switched control: three
sequential steps", "five sequential steps" with subgoals G1 ... G5 and the subgoal formula) after
G. Lopez-Nicolas, N. Gans, S. Bhattacharya, C. Sagues, J.J. Guerrero, S. Hutchinson, "An optimal
homography-based control scheme for mobile robots with nonholonomic and field-of-view
constraints" (IEEE T-SMC-B 2010): optimal paths made of rotations in place, straight lines and
T-curves (logarithmic spirals along which the target stays at the edge of the image).

Frames. The deck writes the robot pose (x, z, phi) in the goal camera's frame: x lateral right, z
forward, phi counter-clockwise seen from above (xdot = -v sin phi, zdot = v cos phi), and
p_cur ~ H p_goal in pixels centred on the principal point, OpenCV axes. ``centred_pixels``
(agents/servo/frames.py) is the one conversion from the framework's pixels; the derivation
of the H entries in that frame is in agents/vision/homography.py (``planar_motion_homography``):
H = K (R - t n^T/d) K^-1 for a plane n^T X_goal = -d, so a target plane ahead of the goal camera
has n = (0, 0, -1) and nz/d < 0. With dH/dphi = K S K^-1 H, S = [[0,0,1],[0,0,0],[-1,0,0]]:

    h11_dot = ax h31 w,  h13_dot = ax h33 w,  h33_dot = (nz/d) v - (h13/ax) w      (slide "H based")

Three steps (slide "three sequential steps"), f = h11^2 + h13^2/ax^2 - 1:
    1: v = 0,                     w = -k_w f         until f = 0               (point at the goal)
    2: v = -k_v (h11 - h33),      w = -k_w f         until |h11 - h33| < eps_v (drive to it)
    3: v = 0,                     w = -k_w h13       until |h13| < eps_13      (face the goal)
With a = x cos phi + z sin phi and b = -x sin phi + z cos phi (the robot's position along the
current camera's right and forward axes: the goal is at (-a, -b) in them) and a target plane
parallel to the goal image (n = (0, 0, nz)), the entries give e_a = h13/ax + ax h31 = a nz/d and

    f = e_a (e_a + 2 sin phi) = e_a (h13/ax - ax h31),

so f vanishes on two branches: e_a = 0 (the goal on the optical axis line, the step's aim) and the
mirror h13/ax = ax h31 (a = 2 d sin phi / (-nz)), which meets the first at sin phi = 0, i.e. when the
robot starts on the goal's optical axis (the singular start). The slide's w = -k_w f may settle on
the mirror branch (it does from a start 5 cm off the axis), so steps 1 and 2 drive the first factor:
with dH/dphi = K S K^-1 H, e_a_dot = (h33 - h11) w under rotation, and

    w = -k_w e_a (h33 - h11) / ((h33 - h11)^2 + mu^2)       (sign of -e_a/(de_a/dphi), damped)

so no division by a near-zero quantity (h33 - h11 = -(nz/d) b -> 0 only at the goal, where step 2
ends; on its last stretch, |h33 - h11| < ``freeze``, the robot drives straight without steering,
since there the lateral error is barely observable and the gain would amplify pixel noise). f is logged. With a = 0, h11 - h33 = -(nz/d) b, b_dot = v, so v = -k_v (h11 - h33) gives
b_dot = (nz/d) k_v b: stable for nz/d < 0, the target ahead (the slide's sign). Step 3 is the
slide's, written w = -k_w h13 / ax (k_w in 1/s); at the goal h13 = ax sin phi.

Five steps (slide "five sequential steps"): G1 rotate until the target reaches the image edge, G2
follow that T-curve forward, G3 rotate until the target reaches the other edge, G4 follow the
second T-curve (the one through the goal) backward, G5 rotate to the goal:
    1: v = 0,                          w = -k_w (h13 - h13^G1)
    2: v = k_v sn (h33 - h33^G2),      w = -k_w (h13 - h13^G2)
    3: v = 0,                          w = -k_w (h13 - h13^G3)
    4: v = k_v sn (h33 - h11),         w = -k_w (h13 - h13^G4)
    5: v = 0,                          w = -k_w h13
The slides print v2 = -k_v (h33 - h33^G2) and v4 = -k_v (h33 - h11), written for nz/d > 0 (their
v4 is the opposite of the three-step v2 for the same quantity); sn = -sign(nz/d) keeps both
stable for our sign (sn = +1 with the target ahead). Subgoal entries (slide "Subgoals",
"decomposition of the homography"): with rho = x/z and rho_z = z/z^G,

    h13^G = ax (h13/ax - sin phi)(rho^G cos phi^G + sin phi^G) / ((rho cos phi + sin phi) rho_z) + ax sin phi^G
    h33^G = (h33 - cos phi)(-rho^G sin phi^G + cos phi^G) / ((-rho sin phi + cos phi) rho_z) + cos phi^G

which is the planar-motion H at the subgoal pose with the unknown scale nz/d eliminated
(``subgoal_entries_slide``; we evaluate the same entries as ``planar_motion_homography`` at the
subgoal in units of d, ``subgoal_entries``, which has no 0/0 at z = 0; a test checks they agree).
The current (x/d, z/d, phi) come from the decomposition of H with the known normal
(``planar_motion_from_homography``); the target centre O is the goal image's feature centroid lifted
to the plane. T-curves are logarithmic spirals about O: at bearing +-beta of O from the heading,
ln r = ln r0 -+ cot(beta) (alpha - alpha0) (r, alpha polar about O); the two spirals (through the
start after G1 and through the goal) meet at alpha_I = (alpha0 + alpha_G)/2 + s (ln r_G - ln r0) /
(2 cot beta), s = sign(alpha0 - alpha_G) (``plan_five_step``). beta is the FoV half-angle minus the
target's angular half-size at the closest point of the path and a margin, so no target point leaves
the image. Step 2 ends where the robot meets the second T-curve (its
deviation ln r - ln r_2(alpha) changes sign: "G3: rotation on reaching the second T-curve") or
reaches the subgoal, |h33 - h33^G2| < eps_v, step 4
with |h11 - h33| < eps_v. On steps 2 and 4 the T-curve bearing is corrected in proportion to the
deviation from the planned spiral (``k_path``, bounded by the image margin), so the robot stays on
the spiral through the goal despite the discrete control, and w carries the feed-forward rate of
the line of sight to O (which needs the metric scale d of the decomposition: estimated online by
least squares from the robot's own commanded speed against the decomposed displacement).
The start (x, z) of the plan is the mean of its estimates over step 1 (a rotation in place), and
the plan is frozen when step 2 begins.

Both schemes: every -k_w h13 term is written -k_w (h13 - h13^G) / ax (k_w in 1/s); the measured H
(DLT on the descriptor matches with the goal image, centred pixels, h22 = 1) passes a first-order
low-pass (``smooth``, 1 = none) against pixel noise. Info: h11, h13, h31, h33, the subgoals,
the step, and the target points' pixels (for the FoV plots).

Start and region (default variant). ``search`` turns in place until the target is in view (as
agents/servo/epipolar.py; the FoV constraint applies from there). ``choose``: at the first H the
start (x, z) from the decomposition is tested against the 3-step's straight-line region
(``straight_line_region``): inside, the 3-step runs, outside the 5-step (each law hands over to
the other, one event line). ``approach``: where the 5-step's two spirals do not meet (a start
much farther from the target than the goal, or much nearer), the robot first drives along the
line of sight to the target (a T-curve of bearing 0: the target stays centred) until they do.

Variants (``VARIANTS``): ``paper`` the slides' steps from the first image, the 3-step's steps 1-2
with the printed w = -k_w f (it can settle on the mirror branch of f = 0, see above) and the step
1 end at f = 0, no choice of scheme; ``default`` the damped e_a law and the start above. The
printed signs of the 5-step's v2, v4 (for nz/d > 0) are kept as ``sn`` in both.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Annotated, ClassVar, Literal

import msgspec
import numpy as np

from agents import events as ev
from agents.base import AgentSpec, Behaviour, Decision
from agents.geometry import Pos, clip_action, wrap_atan2
from agents.observations import Observation
from agents.spec import Needs
from agents.servo.frames import centred_pixels
from agents.servo.law_setup import apply_variant, ground_needs
from agents.servo.matching import match_descriptors, target_homography
from agents.servo.switching import ModeLog, search_decision, TargetSearch
from agents.vision.homography import planar_motion_from_homography, planar_motion_homography
from comms.messages import Message


# paper: the slides' steps from the first image (w = -k_w f in the 3-step's steps 1-2, no choice
# of scheme); default: the project's (docstring "Variants")
VARIANTS: dict[str, dict[str, object]] = {
    "paper": {"search": False, "choose": False, "approach": False, "w12": "slide"},
    "default": {"search": True, "choose": True, "approach": True, "w12": "damped"},
}


# --- the deck's geometry in the goal camera frame (x lateral right, z forward, units of d) ----


def heading_vector(phi: float) -> np.ndarray:
    """Forward direction (x, z) of a robot with heading phi (xdot = -v sin phi, zdot = v cos phi)."""
    return np.array([-np.sin(phi), np.cos(phi)])


def bearing_of(p: np.ndarray, phi: float, O: np.ndarray) -> float:
    """Bearing of point O from a robot at p with heading phi, counter-clockwise (left) positive."""
    d = np.asarray(O, float) - np.asarray(p, float)
    return wrap_atan2(np.arctan2(d[1], d[0]) - (phi + np.pi / 2.0))


def t_curve_heading(p: np.ndarray, O: np.ndarray, bearing: float) -> float:
    """Heading phi at p that shows O at the given bearing (+beta: left image edge, -beta: right)."""
    d = np.asarray(O, float) - np.asarray(p, float)
    return wrap_atan2(np.arctan2(d[1], d[0]) - bearing - np.pi / 2.0)


def subgoal_entries(xz: np.ndarray, phi: float, n: np.ndarray, ax: float, ay: float) -> tuple[float, float, float]:
    """(h11, h13, h33) of the planar-motion H at pose (x/d, z/d, phi)."""
    H = planar_motion_homography(float(xz[0]), float(xz[1]), phi, n, 1.0, ax, ay)
    return float(H[0, 0]), float(H[0, 2]), float(H[2, 2])


def subgoal_entries_slide(h13: float, h33: float, x: float, z: float, phi: float,
                          xg: float, zg: float, phig: float, ax: float) -> tuple[float, float]:
    """(h13^G, h33^G) by the slide's formula, from the current entries and pose (needs z, z^G != 0)."""
    rho, rhog, rho_z = x / z, xg / zg, z / zg
    c, s, cg, sg = np.cos(phi), np.sin(phi), np.cos(phig), np.sin(phig)
    h13g = ax * (h13 / ax - s) * (rhog * cg + sg) / ((rho * c + s) * rho_z) + ax * sg
    h33g = (h33 - c) * (-rhog * sg + cg) / ((-rho * s + c) * rho_z) + cg
    return float(h13g), float(h33g)


@dataclass(frozen=True)
class FivePlan:
    """The 5-step path: start polar (r0, alpha0) about O, meeting point I, spiral sides, beta."""

    O: np.ndarray
    beta: float
    side1: float  # bearing sign of O on the first T-curve (-1: right edge, +1: left edge)
    alpha0: float
    alpha_I: float
    alpha_G: float
    r_I: float
    I: np.ndarray


def plan_five_step(p0: np.ndarray, O: np.ndarray, beta: float) -> FivePlan:
    """Meeting point of the forward T-curve from p0 and the backward T-curve into the goal (0, 0).

    ValueError if the spirals do not meet between the start and the goal (then the 3-step path,
    or a single T-curve, is the one to use)."""
    O = np.asarray(O, float)
    r0v, rGv = np.asarray(p0, float) - O, -O
    r0, rG = float(np.hypot(*r0v)), float(np.hypot(*rGv))
    a0, aG = float(np.arctan2(r0v[1], r0v[0])), float(np.arctan2(rGv[1], rGv[0]))
    a0 = aG + wrap_atan2(a0 - aG)
    s = 1.0 if a0 > aG else -1.0
    k = 1.0 / np.tan(beta)
    aI = 0.5 * (a0 + aG) + s * (np.log(rG) - np.log(r0)) / (2.0 * k)
    if not (s * (aI - aG) > 0 and s * (a0 - aI) > 0):
        raise ValueError("plan_five_step: the two T-curves do not meet between the start and the goal")
    rI = float(r0 * np.exp(s * k * (aI - a0)))
    I = O + rI * np.array([np.cos(aI), np.sin(aI)])
    return FivePlan(O=O, beta=float(beta), side1=-s, alpha0=a0, alpha_I=float(aI), alpha_G=aG, r_I=rI, I=I)


@dataclass(frozen=True)
class Phase:
    """One phase of a switched law (a table maps the info "step" to it): its name, its control law,
    its exit guard and, optionally, the sub-goals only its law needs and a line said on entering it.

    ``leave(behaviour, tick) -> next phase or None`` computes the sub-goals it tests into the
    tick; ``aim(behaviour, tick)`` those only the law needs; ``law(behaviour, tick) -> (v, w)``;
    ``entered(behaviour, tick) -> str``."""

    name: str
    law: Callable[..., tuple[float, float]]
    leave: Callable[..., int | None]
    aim: Callable[..., None] | None = None
    entered: Callable[..., str] | None = None


def _final(behaviour: object, tick: object) -> int | None:
    """The guard of a final phase: never left."""
    return None


class _FovBase(Behaviour):
    class Params(msgspec.Struct, forbid_unknown_fields=True):
        k_v: Pos = 0.6
        k_w: Pos = 1.0
        v_max: Pos = 0.3
        w_max: Pos = 0.6
        normal: tuple[float, float, float] = (0.0, 0.0, -1.0)  # plane normal in the goal camera (deck sign)
        eps_a: Pos = 1e-3
        mu: Pos = 0.05
        k_path: Annotated[float, msgspec.Meta(ge=0)] = 2.0
        scale_lag: Annotated[int, msgspec.Meta(ge=1)] = 10
        eps_v: Pos = 0.002
        eps_13: Pos = 0.3  # px, final rotation
        eps_rot: Pos = 2.0  # px, rotations onto a T-curve (steps 1 and 3 of five)
        margin_px: Annotated[float, msgspec.Meta(ge=0)] = 25.0
        ratio: Annotated[float, msgspec.Meta(gt=0, le=1)] = 0.8
        robust: bool = False
        smooth: Annotated[float, msgspec.Meta(gt=0, le=1)] = 0.5
        freeze: Annotated[float, msgspec.Meta(ge=0)] = 0.05
        camera: str = "camera"
        variant: Literal["paper", "default"] = "default"   # presets: VARIANTS; a field given here overrides
        search: bool | None = None      # rotate until the target is in view (TargetSearch)
        choose: bool | None = None      # 3-step or 5-step from the start region (``straight_line_region``)
        approach: bool | None = None    # 5-step: no plan from the start, along the line of sight first
        w12: Literal["slide", "damped"] | None = None   # 3-step, steps 1-2: the slide's -k_w f or the damped e_a law
        search_w: Pos = 0.5             # rad/s
        search_matches: Annotated[int, msgspec.Meta(ge=4)] = 12
        search_start: Annotated[float, msgspec.Meta(gt=0, le=1)] = 0.5    # first image: centroid within this of the half-width
        search_centre: Annotated[float, msgspec.Meta(gt=0, le=1)] = 0.05  # while rotating

        def __post_init__(self) -> None:
            apply_variant(self, VARIANTS)

    @classmethod
    def needs(cls, p: Params) -> Needs:
        return ground_needs(p.camera)

    def reset(self, spec: AgentSpec, rng: np.random.Generator) -> None:
        super().reset(spec, rng)
        p = self.params
        g = spec.goal_views[-1][p.camera]
        if len(g.uv) < 4:
            raise ValueError(f"{spec.id}: the goal image shows {len(g.uv)} target features, at least 4 needed")
        self.K = np.asarray(g.K, float)
        self.ax, self.ay = float(self.K[0, 0]), float(self.K[1, 1])
        self.size = tuple(g.size)
        self.goal_desc = np.asarray(g.desc)
        self.goal_p = centred_pixels(g.uv, self.K)
        n = np.asarray(p.normal, float)
        self.n = n / np.linalg.norm(n)
        self.sn = -float(np.sign(self.n[2])) if abs(self.n[2]) > 1e-9 else 1.0
        self.step_no = 1
        self.H: np.ndarray | None = None
        self.goal_view = g
        # the target centre O and half-width on the plane n^T X = -1 (units of d), from the goal image
        rays = np.column_stack([self.goal_p[:, 0] / self.ax, self.goal_p[:, 1] / self.ay, np.ones(len(self.goal_p))])
        den = rays @ self.n
        if np.any(den >= 0):
            raise ValueError(f"{spec.id}: params.normal: the goal image's rays do not meet the plane in front")
        X = rays * (-1.0 / den)[:, None]
        self.O = np.array([X[:, 0].mean(), X[:, 2].mean()])
        self.half_width = float(np.max(np.hypot(X[:, 0] - self.O[0], X[:, 2] - self.O[1])))
        self.search = TargetSearch(p.search_w, p.search_matches, p.search_centre, p.search_start) if p.search else None
        self.modes = ModeLog()
        self.chosen = not p.choose
        self.delegate: _FovBase | None = None

    # -- the start: search, then the scheme for the start region ---------------------------
    def straight_line_region(self, xz: np.ndarray) -> tuple[bool, float]:
        """(the 3-step keeps the target in view from (x, z), the worst margin in rad).

        The 3-step's path: rotate to face the goal, drive the straight line to it, rotate to the
        goal heading (000_591438af36df7527.txt, "three sequential steps"). On the line the heading
        is that of the line, so the target's angle off the optical axis grows towards the goal;
        the target (centre O, half-width w) stays in the image while angle(line, O - p) +
        asin(w / |O - p|) <= the half FoV minus ``margin_px``, checked at 41 points of the line
        (at the goal it is the start's bearing off the goal's axis plus the target's half size).
        Outside (the seed's region for the T-curves) the 5-step's spirals keep the target at the
        image edge instead (Lopez-Nicolas et al. 2010, cited above)."""
        half_fov = np.arctan((self.size[0] / 2.0 - self.params.margin_px) / self.ax)
        r = float(np.hypot(*xz))
        if r < 1e-9:
            return True, float(half_fov)
        u = -xz / r
        worst = np.inf
        for s in np.linspace(0.0, 1.0, 41):
            q = self.O - (1.0 - s) * xz
            dq = float(np.hypot(*q))
            ang = np.arccos(np.clip(float(q @ u) / max(dq, 1e-12), -1.0, 1.0)) + np.arcsin(min(1.0, self.half_width / max(dq, 1e-12)))
            worst = min(worst, float(half_fov - ang))
        return worst >= 0.0, worst

    def step(self, obs: Observation, inbox: list[Message]) -> Decision:
        """Search (the target in view), choose the scheme from the start region, then the law."""
        p = self.params
        if self.delegate is not None:
            return self.delegate.step(obs, inbox)
        if self.search is not None and not self.search.done:
            d = search_decision(self.search, self.goal_view, obs[p.camera], p.ratio, None, obs.t, self.spec.dt,
                                self.name, self.modes, {"step": 0}, p.v_max, p.w_max)
            if d is not None:
                return d
        H = self.homography(obs)
        if H is None:
            return Decision(action=np.zeros(2), info={"step": self.step_no}, events=[ev.TARGET_LOST.text(who=self.name)])
        if not self.chosen:
            self.chosen = True
            x, z, _ = planar_motion_from_homography(H, self.n, 1.0, self.ax, self.ay)
            ok, margin = self.straight_line_region(np.array([x, z]))
            other = FovHomography5 if (isinstance(self, FovHomography3) and not ok) else \
                FovHomography3 if (isinstance(self, FovHomography5) and ok) else None
            if other is not None:
                self.delegate = other()
                self.delegate.reset(self.spec, self.rng)
                self.delegate.search, self.delegate.chosen = None, True
                why = "inside" if ok else "outside"
                said = ev.HANDS_OVER.text(who=self.name, side=why, margin=np.degrees(margin), to=other.name)
                d = self.delegate.step(obs, inbox)
                return Decision(action=d.action, info=d.info, outbox=d.outbox, events=[said, *d.events])
        return self.law(obs, H)

    # -- the phases (each law's ``PHASES``) -------------------------------------------------
    PHASES: ClassVar[dict[int, Phase]] = {}

    def _advance(self, tick: _Tick3 | _Tick5) -> list[int]:
        """The phases entered this tick: the current phase's guard is tested and, while it fires,
        the next phase's (a tick may cross several); their ``entered`` lines go to the tick's events."""
        entered = []
        while (nxt := self.PHASES[self.step_no].leave(self, tick)) is not None:
            self.step_no = nxt
            entered.append(nxt)
            if (say := self.PHASES[nxt].entered) is not None:
                tick.events.append(say(self, tick))
        return entered

    # -- measurement ----------------------------------------------------------------------
    def homography(self, obs: Observation) -> np.ndarray | None:
        """H from the goal image to the current one; also keeps the matched target pixels in
        goal-feature order (``self.uv``, NaN where unmatched) for the logs and plots."""
        p = self.params
        cam = obs[p.camera]
        ig, ic = match_descriptors(self.goal_desc, cam.desc, p.ratio)
        self.uv = np.full((len(self.goal_p), 2), np.nan)
        self.uv[ig] = np.asarray(cam.uv)[ic]
        if len(ig) < 4:
            return None
        H = target_homography(self.goal_p[ig], centred_pixels(np.asarray(cam.uv)[ic], self.K), p.robust, rng=self.rng)
        # first-order low-pass of the measured entries (smooth = 1: none), against pixel noise
        self.H = H if self.H is None else self.H + p.smooth * (H - self.H)
        return self.H

    def _saturate(self, v: float, w: float) -> np.ndarray:
        return clip_action(v, w, self.params.v_max, self.params.w_max)

    def _entries(self, H: np.ndarray) -> dict[str, float]:
        return {"h11": float(H[0, 0]), "h13": float(H[0, 2]), "h31": float(H[2, 0]), "h33": float(H[2, 2]), "uv": self.uv}


@dataclass
class _Tick3:
    """What one tick of the 3-step law measures (its phases read it)."""

    t: float
    h11: float
    h13: float
    h33: float
    f: float       # h11^2 + h13^2/ax^2 - 1, the slide's
    e_a: float     # h13/ax + ax h31 = a nz/d, the factor of f driven by the damped law
    de: float      # h33 - h11 = d e_a / d phi
    w12: float     # steps 1-2: the slide's -k_w f or the damped -k_w e_a de / (de^2 + mu^2)
    events: list[str] = field(default_factory=list)


class FovHomography3(_FovBase):
    """Homography control with FoV constraints, three steps: rotate, straight line, rotate (000).

    Phases (``PHASES``; 000_591438af36df7527.txt, "Switched control: three sequential steps"; the
    quantities f, e_a and the sign conventions in the module docstring):

    1. point at the goal: v = 0, w = w12 (``w12``: the slide's -k_w f, or the damped e_a law).
       Left for 2 when |f| < eps_a (``paper``) or |e_a| < eps_a (``default``).
    2. straight line: v = -k_v (h11 - h33), w = w12 (0 on the last stretch, |h33 - h11| <
       ``freeze``). Left for 3 when |h11 - h33| < eps_v.
    3. final rotation: v = 0, w = -k_w h13 / ax (0 within eps_13 px). Final.

    A tick tests the guards from the current phase as long as they fire (``_advance``: 1 -> 2 -> 3
    in one tick is possible), says "step k (name)" for each phase entered, then runs the law of
    the phase it ends in."""

    name = "servo_fov_3step"

    def law(self, obs: Observation, H: np.ndarray) -> Decision:
        t = self._measure(obs, H)
        for k in self._advance(t):
            t.events.append(ev.FOV3_STEP.text(step=k, phase=self.PHASES[k].name, t=t.t))
        v, w = self.PHASES[self.step_no].law(self, t)
        info = {**self._entries(H), "f": float(t.f), "e_a": float(t.e_a), "step": self.step_no}
        return Decision(action=self._saturate(v, w), info=info, events=t.events)

    def _measure(self, obs: Observation, H: np.ndarray) -> _Tick3:
        p = self.params
        h11, h13, h31, h33 = H[0, 0], H[0, 2], H[2, 0], H[2, 2]
        f = h11**2 + h13**2 / self.ax**2 - 1.0
        e_a = h13 / self.ax + self.ax * h31
        de = h33 - h11  # d e_a / d phi
        gain = de / (de**2 + p.mu**2)
        w12 = -p.k_w * f if p.w12 == "slide" else -p.k_w * gain * e_a
        return _Tick3(t=obs.t, h11=h11, h13=h13, h33=h33, f=f, e_a=e_a, de=de, w12=w12)

    # -- phase 1: point at the goal --------------------------------------------------------
    def _law_point(self, t: _Tick3) -> tuple[float, float]:
        return 0.0, t.w12

    def _leave_point(self, t: _Tick3) -> int | None:
        """To 2 once the goal is on the optical axis line: the slide's f = 0, or e_a = 0."""
        return 2 if abs(t.f if self.params.w12 == "slide" else t.e_a) < self.params.eps_a else None

    # -- phase 2: the straight line ----------------------------------------------------------
    def _law_line(self, t: _Tick3) -> tuple[float, float]:
        v, w = -self.params.k_v * (t.h11 - t.h33), t.w12
        if abs(t.de) < self.params.freeze:  # the last stretch, b < freeze d / |nz|: straight on, no steering
            w = 0.0
        return v, w

    def _leave_line(self, t: _Tick3) -> int | None:
        """To 3 at the goal's position: h11 = h33 (b = 0)."""
        return 3 if abs(t.h11 - t.h33) < self.params.eps_v else None

    # -- phase 3: the final rotation ---------------------------------------------------------
    def _law_face(self, t: _Tick3) -> tuple[float, float]:
        if abs(t.h13) < self.params.eps_13:
            return 0.0, 0.0
        return 0.0, -self.params.k_w * t.h13 / self.ax

    PHASES: ClassVar[dict[int, Phase]] = {
        1: Phase("point at the goal", _law_point, _leave_point),
        2: Phase("straight line", _law_line, _leave_line),
        3: Phase("final rotation", _law_face, _final),
    }


@dataclass
class _Tick5:
    """What one tick of the 5-step law measures and derives; the phases read it and fill in the
    sub-goals (NaN where this tick did not compute them, as logged in "h13_goal", "h33_goal")."""

    t: float
    H: np.ndarray
    h11: float
    h13: float
    h33: float
    x: float       # decomposed pose in the goal frame, units of d
    z: float
    phi: float
    xz: np.ndarray
    no_plan: str = ""           # why this tick's re-planning failed (step 1)
    alpha: float = np.nan       # polar angle of the robot about O, wrapped near alpha_G
    b1: float = np.nan          # bearing of O on the first T-curve (side1 beta)
    b2: float = np.nan          # on the second (-side1 beta)
    goal13: float = np.nan
    goal33: float = np.nan
    events: list[str] = field(default_factory=list)


class FovHomography5(_FovBase):
    """Homography control with FoV constraints, five steps with T-curves G1 ... G5 (000).

    Phases (``PHASES``; 000_591438af36df7527.txt, "Switched control: five sequential steps", the
    subgoals G1 ... G5 and "Subgoals" formula; Lopez-Nicolas et al. 2010 for the T-curves; signs,
    sn and the plan in the module docstring). G(p, b) are the entries of H at position p with
    the heading that shows O at bearing b (``subgoal_entries``, ``t_curve_heading``):

    0. approach (``approach``, default variant): step 1 while there is no plan (the spirals from
       the mean start do not meet): along the line of sight to O, info step 0. Left for 1 as soon
       as the re-planned start has a plan (in the same tick). With ``approach`` off (``paper``):
       stands still and says why.
    1. G1, rotate onto the first T-curve: v = 0, w = -k_w (h13 - h13^G1) / ax, h13^G1 from
       G(p, b1). The plan is re-estimated every tick from the mean of the start estimates. Left
       for 2 when |h13 - h13^G1| < eps_rot.
    2. G2, forward along it (the plan frozen, said on entering: beta, I): v = k_v sn (h33 -
       h33^G2), w = LOS rate - k_w (h13 - h13^G2) / ax, h33^G2 from G(I, b1), h13^G2 from
       G(p, b1 (1 - correction)). Left for 3 when the deviation
       from the second T-curve changes sign (its sign latched at the first test) or
       |h33 - h33^G2| < eps_v.
    3. G3, rotate onto the second T-curve: v = 0, w = -k_w (h13 - h13^G3) / ax, h13^G3 from
       G(p, b2). Left for 4 when |h13 - h13^G3| < eps_rot.
    4. G4, backward along it into the goal: v = k_v sn (h33 - h11), w = LOS rate - k_w (h13 -
       h13^G4) / ax, h13^G4 from G(p, b2 (1 + correction)). Left for 5 when |h11 - h33| < eps_v.
    5. G5, rotate to the goal: v = 0, w = -k_w h13 / ax (0 within eps_13 px). Final.

    A tick re-plans (step 1), computes the current phase's ``aim`` (the sub-goal only its law
    needs: the corrected bearing of 2 and 4), tests the guards from it as long as they fire
    (``_advance``: a tick may cross several phases, e.g. 3 -> 4 -> 5) and, if it switched, says
    "step k" and computes the new phase's aim; then the law of the phase it ends in. The info
    logs the sub-goals last computed (NaN: none this tick; on leaving 4, h13^G4)."""

    name = "servo_fov_5step"

    def reset(self, spec: AgentSpec, rng: np.random.Generator) -> None:
        super().reset(spec, rng)
        self.plan: FivePlan | None = None
        self.dev2_sign: float | None = None
        self.p0_sum, self.p0_n = np.zeros(2), 0
        self.hist: list[tuple[np.ndarray, float]] = []
        self.prev_v = 0.0
        self.scale_num = self.scale_den = 0.0
        self.approaching = False

    def _plan(self, xz: np.ndarray) -> FivePlan:
        """beta: half FoV - angular half-size of the target at the closest point r_I - margin."""
        half_fov = np.arctan((self.size[0] / 2.0 - self.params.margin_px) / self.ax)
        beta = half_fov
        for _ in range(20):
            plan = plan_five_step(xz, self.O, beta)
            r_min = min(plan.r_I, float(np.hypot(*self.O)))
            beta_new = half_fov - np.arcsin(min(1.0, self.half_width / r_min))
            if beta_new <= 0.05:
                raise ValueError("servo_fov_5step: the target is too close to fit the image on a T-curve")
            if abs(beta_new - beta) < 1e-6:
                break
            beta = beta_new
        return plan_five_step(xz, self.O, beta)

    def _correction(self, xz: np.ndarray, alpha: float, which: int) -> float:
        """Relative change of the T-curve bearing that steers back onto the planned spiral.

        delta = ln r - ln r_spiral(alpha) (> 0: farther from O than the spiral). Forward on the first
        T-curve, pointing more at O (a smaller bearing) brings r down; backward on the second, a
        larger bearing slows the growth of r. Bounded by the image margin (``margin_px``)."""
        lim = np.arctan(self.params.margin_px / self.ax) / self.plan.beta
        return float(np.clip(self.params.k_path * self._deviation(xz, alpha, which), -lim, lim))

    def _los_rate(self, xz: np.ndarray, phi: float, v: float) -> float:
        """Feed-forward on a T-curve: the rate of the line of sight to O (the T-curve heading turns
        with it), v (O - p) x fwd / r^2 (counter-clockwise positive), from the decomposed pose."""
        d = self.plan.O - xz
        f = heading_vector(phi)
        if self.scale_den <= 0:
            return 0.0
        d_hat = self.scale_num / self.scale_den  # metres per unit of d
        return float(v / d_hat * (d[1] * f[0] - d[0] * f[1]) / max(float(d @ d), 1e-9))

    def _update_scale(self, xz: np.ndarray) -> None:
        """Least-squares d from the distance the robot commanded over the last ``scale_lag`` steps
        against the decomposed displacement |dp| over them (units of d): d = sum s |dp| / sum |dp|^2."""
        if self.hist:
            self.hist[-1] = (self.hist[-1][0], abs(self.prev_v) * self.spec.dt)
        self.hist.append((xz, 0.0))
        if len(self.hist) > self.params.scale_lag:
            x0, _ = self.hist.pop(0)
            run = sum(r for _, r in self.hist)
            if run > 1e-3:
                dp = float(np.hypot(*(xz - x0)))
                self.scale_num += run * dp
                self.scale_den += dp * dp

    def _deviation(self, xz: np.ndarray, alpha: float, which: int) -> float:
        """ln r - ln r_spiral(alpha) for the first (1) or the second (2, through the goal) T-curve."""
        pl = self.plan
        s = 1.0 if pl.alpha0 > pl.alpha_G else -1.0
        k = 1.0 / np.tan(pl.beta)
        if which == 1:
            ln_ref = np.log(pl.r_I) + s * k * (alpha - pl.alpha_I)
        else:
            ln_ref = np.log(np.hypot(*pl.O)) - s * k * (alpha - pl.alpha_G)
        return float(np.log(np.hypot(*(xz - pl.O))) - ln_ref)

    # -- the tick: measure, re-plan (step 1), the guards, the phase's sub-goals and law ------
    def law(self, obs: Observation, H: np.ndarray) -> Decision:
        t = self._measure(obs, H)
        if self.step_no == 1:
            self._estimate_start(t)
            if self.PHASES[0].leave(self, t) is None:
                return self._approach_decision(t)
        self._locate(t)
        self._aim(t)
        if self._advance(t):
            t.events.append(ev.FOV_STEP.text(step=self.step_no, t=t.t))
            self._aim(t)
        v, w = self.PHASES[self.step_no].law(self, t)
        u = self._saturate(v, w)
        self.prev_v = float(u[0])
        info = {**self._entries(H), "step": self.step_no, "h13_goal": float(t.goal13), "h33_goal": float(t.goal33),
                "x_d": t.x, "z_d": t.z, "phi": t.phi}
        return Decision(action=u, info=info, events=t.events)

    def _aim(self, t: _Tick5) -> None:
        """The current phase's ``aim``, if it has one."""
        if (aim := self.PHASES[self.step_no].aim) is not None:
            aim(self, t)

    def _measure(self, obs: Observation, H: np.ndarray) -> _Tick5:
        """The entries, the decomposed pose (x/d, z/d, phi) and the scale estimate's update."""
        x, z, phi = planar_motion_from_homography(H, self.n, 1.0, self.ax, self.ay)
        xz = np.array([x, z])
        self._update_scale(xz)
        return _Tick5(t=obs.t, H=H, h11=H[0, 0], h13=H[0, 2], h33=H[2, 2], x=x, z=z, phi=phi, xz=xz)

    def _estimate_start(self, t: _Tick5) -> None:
        """Step 1: the position does not change while rotating, so the plan is made from the mean of
        its estimates; a start without a plan keeps the previous plan (if any) and says why."""
        self.p0_sum, self.p0_n = self.p0_sum + t.xz, self.p0_n + 1
        try:
            self.plan = self._plan(self.p0_sum / self.p0_n)
        except ValueError as e:
            t.no_plan = str(e)

    def _locate(self, t: _Tick5) -> None:
        """The robot's polar angle about O (wrapped near the goal's) and the two T-curve bearings."""
        pl = self.plan
        t.b1, t.b2 = pl.side1 * pl.beta, -pl.side1 * pl.beta
        alpha = float(np.arctan2(t.z - pl.O[1], t.x - pl.O[0]))
        t.alpha = pl.alpha_G + wrap_atan2(alpha - pl.alpha_G)

    def _h13_at(self, t: _Tick5, bearing: float) -> float:
        """h13 of G(p, bearing): the current position with the heading that shows O at ``bearing``."""
        _, h13, _ = subgoal_entries(t.xz, t_curve_heading(t.xz, self.plan.O, bearing), self.n, self.ax, self.ay)
        return h13

    # -- phase 0: approach along the line of sight (no plan yet) -----------------------------
    def _leave_approach(self, t: _Tick5) -> int | None:
        """To 1 once the (re-planned) start has a plan."""
        return 1 if self.plan is not None else None

    def _law_approach(self, t: _Tick5) -> tuple[float, float]:
        """No 5-step plan from here (``plan_five_step``: the spirals meet only if |ln(r0/r_G)| <
        cot(beta) |alpha0 - alpha_G|): drive along the line of sight to O (a T-curve of bearing 0,
        the target centred: it stays in view) towards O when the start is farther from it than
        the goal, away from it when nearer, until they meet; the plan's start is then the
        current position (averaged again from here)."""
        p = self.params
        self.p0_sum, self.p0_n = t.xz.copy(), 1
        sgn = 1.0 if np.hypot(*(t.xz - self.O)) > np.hypot(*self.O) else -1.0
        b = bearing_of(t.xz, t.phi, self.O)
        w = p.k_w * b
        v = sgn * p.v_max * float(np.clip(1.0 - abs(b) / 0.1, 0.0, 1.0))
        return v, w

    def _approach_decision(self, t: _Tick5) -> Decision:
        """Phase 0's decision (info step 0, said once), or with ``approach`` off a stop that says why."""
        if not self.params.approach:
            return Decision(action=np.zeros(2), info={"step": self.step_no}, events=[ev.FOV_NO_PLAN.text(why=t.no_plan)])
        v, w = self._law_approach(t)
        events = [] if self.approaching else [ev.FOV_APPROACH.text(why=t.no_plan)]
        self.approaching = True
        return Decision(action=self._saturate(v, w), info={**self._entries(t.H), "step": 0}, events=events)

    # -- phase 1 (G1): rotate onto the first T-curve ------------------------------------------
    def _law_rotation(self, t: _Tick5) -> tuple[float, float]:
        """Steps 1 and 3: rotation in place to the sub-goal h13^G."""
        return 0.0, -self.params.k_w * (t.h13 - t.goal13) / self.ax

    def _leave_rotation_1(self, t: _Tick5) -> int | None:
        """To 2 when h13 reaches h13^G1 (O at bearing b1: the first T-curve's heading)."""
        t.goal13 = self._h13_at(t, t.b1)
        return 2 if abs(t.h13 - t.goal13) < self.params.eps_rot else None

    # -- phase 2 (G2): forward along the first T-curve ----------------------------------------
    def _said_plan(self, t: _Tick5) -> str:
        pl = self.plan
        return ev.FOV_PLAN.text(beta=np.degrees(pl.beta), x=pl.I[0], z=pl.I[1])

    def _aim_curve_1(self, t: _Tick5) -> None:
        """h13^G2: the first T-curve's bearing, corrected towards the planned spiral."""
        t.goal13 = self._h13_at(t, t.b1 * (1.0 - self._correction(t.xz, t.alpha, 1)))

    def _law_curve_1(self, t: _Tick5) -> tuple[float, float]:
        p = self.params
        v = float(np.clip(p.k_v * self.sn * (t.h33 - t.goal33), -p.v_max, p.v_max))
        return v, self._los_rate(t.xz, t.phi, v) - p.k_w * (t.h13 - t.goal13) / self.ax

    def _leave_curve_1(self, t: _Tick5) -> int | None:
        """To 3 on the second T-curve (the deviation from it changes sign: "G3: rotation on reaching
        the second T-curve"; its sign is latched at the first test) or at I, h33 = h33^G2."""
        pl = self.plan
        _, _, t.goal33 = subgoal_entries(pl.I, t_curve_heading(pl.I, pl.O, t.b1), self.n, self.ax, self.ay)
        dev2 = self._deviation(t.xz, t.alpha, 2)
        if self.dev2_sign is None:
            self.dev2_sign = np.sign(dev2)
        return 3 if np.sign(dev2) != self.dev2_sign or abs(t.h33 - t.goal33) < self.params.eps_v else None

    # -- phase 3 (G3): rotate onto the second T-curve (the law: ``_law_rotation``) -----------
    def _leave_rotation_2(self, t: _Tick5) -> int | None:
        """To 4 when h13 reaches h13^G3 (O at bearing b2: the second T-curve's heading)."""
        t.goal13 = self._h13_at(t, t.b2)
        return 4 if abs(t.h13 - t.goal13) < self.params.eps_rot else None

    # -- phase 4 (G4): backward along the second T-curve into the goal --------------------------
    def _aim_curve_2(self, t: _Tick5) -> None:
        """h13^G4: the second T-curve's bearing, corrected towards the planned spiral."""
        t.goal13 = self._h13_at(t, t.b2 * (1.0 + self._correction(t.xz, t.alpha, 2)))

    def _law_curve_2(self, t: _Tick5) -> tuple[float, float]:
        p = self.params
        v = float(np.clip(p.k_v * self.sn * (t.h33 - t.h11), -p.v_max, p.v_max))
        return v, self._los_rate(t.xz, t.phi, v) - p.k_w * (t.h13 - t.goal13) / self.ax

    def _leave_curve_2(self, t: _Tick5) -> int | None:
        """To 5 at the goal's position: h11 = h33."""
        return 5 if abs(t.h11 - t.h33) < self.params.eps_v else None

    # -- phase 5 (G5): rotate to the goal -------------------------------------------------------
    def _law_final(self, t: _Tick5) -> tuple[float, float]:
        return 0.0, (-self.params.k_w * t.h13 / self.ax if abs(t.h13) >= self.params.eps_13 else 0.0)

    PHASES: ClassVar[dict[int, Phase]] = {
        0: Phase("approach", _law_approach, _leave_approach),
        1: Phase("G1 rotate onto the first T-curve", _law_rotation, _leave_rotation_1),
        2: Phase("G2 forward along the first T-curve", _law_curve_1, _leave_curve_1, aim=_aim_curve_1, entered=_said_plan),
        3: Phase("G3 rotate onto the second T-curve", _law_rotation, _leave_rotation_2),
        4: Phase("G4 backward along the second T-curve", _law_curve_2, _leave_curve_2, aim=_aim_curve_2),
        5: Phase("G5 rotate to the goal", _law_final, _final),
    }
