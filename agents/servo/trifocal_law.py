"""1D trifocal tensor (TT) visual servoing of a unicycle with an omnidirectional (bearing) camera.

Source: 000_591438af36df7527.txt, slides "Visual control - TT based": C1 = (x1, y1, phi1)
initial, C2 = (x2, y2, phi2) current, C3 = (0, 0, 0) target; the tensor table; the time derivatives
of the elements; "position correction" with xi1 = T112 + T121, xi2 = T212 + T221, the error system
edot = M(T, phi1) u - xidot^d, the desired trajectories xi^d = xi^ini/2 (1 + cos(pi t/tau)), the
sliding surfaces, the decoupling-based controller, the bounded controller and the switch when
|det M| < T_h; then "orientation correction" with w = k_w T122/T112 and v = k_v sign(s1).
The tensor itself (triplets, estimate, normalisation, tracking) is agents.servo.trifocal_tracking.

Frame (``frames.deck_bearings``; agents/vision/trifocal1d.py derives the tensor in it): x lateral
right of the target heading, y forward, phi counter-clockwise; a bearing is r = (lateral right,
forward) in the camera's own frame; the robot moves as xdot = -v sin(phi), ydot = v cos(phi).
Sign convention: the errors are s = xi - xi^d (measured minus desired), driven to 0 by u = xidot^d
- lambda s - kappa sign(s) with positive gains.

Derivation of the dynamics (tested with finite differences). With t2 = (tx2, ty2) =
-R(phi2)^T (x2, y2): tx2dot = ty2 w, ty2dot = -v - tx2 w. Differentiating the table gives the
slide's derivative table (T111dot = s1 v + T121 w, T112dot = -c1 v + T122 w, T121dot = -T111 w,
T122dot = -T112 w, T211dot = c1 v + T221 w, T212dot = s1 v + T222 w, T221dot = -T211 w,
T222dot = -T212 w, for the metric tensor; the slide divides v by the normalisation T_N). Hence

    d/dt (xi1, xi2) = M u,  M = [[-c1/T_N, T122 - T111], [s1/T_N, T222 - T211]].

The slide's M prints -sin(phi1)/T_N in its second row, which contradicts its own derivative table
(T212dot + T221dot = sin(phi1)/T_N v + (T222 - T211) w); we follow the table. Identities of the
table: T222 - T211 = xi1 and T122 - T111 = -xi2, so det M = (-c1 xi1 + s1 xi2)/T_N vanishes at the
target (the slide's "singularity at the final location").

Scale. The tensor is known up to scale (normalised by T121, the slide's "T_N = T121", or by its
norm: trifocal_tracking.normalise_tensor); the metric value of that normaliser (metres), which the
v column of M needs, is an estimate ``T_N`` (a constant; the sliding mode tolerates its error,
which only scales v). With ``normalise: norm``, T_N is the metric norm of T, ~ sqrt(2) |t1| near
the target.

phi1 (initial heading relative to the target) is measured from the start move, unless given as
``phi1``: at C2 = C1 the slide's identities give T111 = T112 = 0, and while w = 0 the derivative
table gives T111dot = s1 v/T_N, T112dot = -c1 v/T_N (constants), so after driving a distance D
straight, T111 = s1 D/T_N and T112 = -c1 D/T_N exactly: phi1 = atan2(T111, -T112) for D > 0
(``phi1_from_start``; T121 is constant while w = 0, so the normalisation does not change the
ratio). Not from the calibrated 5-parameter fit (agents.vision.trifocal1d): with the short baseline
of the start move it can land on a wrong solution.

Phases (``TrifocalServo.PHASES``; the phase is the logged mode, agents/servo/modes.py). Each tick
the tensor is read first (``TensorTracker.update``, from t >= ``t_start``); the current phase's
exits are tested in order, the first that holds names the tick's phase, and that phase's function
gives (v, w). tr = t - t0 is the time since the first tensor.

    phase        command                                          exits (in order) -> next phase
    start        v = v_start, w = 0 (straight: at t = 0 the       tensor, |det M| >= T_h -> decoupling
                 current and initial views coincide and the       tensor -> bounded
                 estimate is rank deficient)
    decoupling   (v, w) = M^-1 u, u = xidot^d - lambda s          no tensor -> lost
                 - kappa sat(s) (the slide's decoupling-based     tr >= tau -> orientation
                 controller)                                      |det M| < T_h -> bounded
    bounded      v = k_v sat(s1), w = -k_w sat(s2 (T222 - T211))  no tensor -> lost
                 (the slide's bounded controller)                 tr >= tau -> orientation
                                                                  |det M| >= T_h_release T_h -> decoupling
    orientation  w = k_w T122/T112 (``orientation: slide``) or    no tensor -> lost
                 -k_w_orient phi2 (tracked); v = k_v sat(s1)
    lost         v = w = 0 (the tensor could not be estimated;    tensor, tr >= tau -> orientation
                 event "servo tensor lost: <reason>" on entry)    tensor, |det M| >= T_h -> decoupling
                                                                  tensor -> bounded

At the first tensor xi^ini = xi(T), t0 = t and phi1 are fixed (the start of tr). The exit from
bounded back to decoupling waits for |det M| >= T_h_release T_h (hysteresis): with bearing noise
det M hovers near T_h and without it the modes would chatter. Orientation step (tr >= tau):
T122dot = -T112 w; the slide's w = k_w T122/T112 makes T122 -> 0 exponentially, i.e.
phi2 -> n pi; ``orientation_error`` uses atan2(T122, -T112) = phi2 so that n = 0, and
``orientation: tracked`` reads phi2 from the part of T the data fix at the goal
(trifocal_tracking.HeadingTracker).

Rendered panoramas (``features: image``, agents/servo/_omni_features.py): the triplets come from
SIFT keypoints of the bearing sensor's panoramas (``render: true``) and the goal panorama
(AgentSpec.goal_views), the inliers of a seeded RANSAC (``ransac_px`` columns); a tick without a
panorama (``render_every`` > 1) holds the tensor.

Variants (``VARIANTS``): ``paper`` the slides' law: normalisation by T121, the plain linear
tensor (``prior`` 0, every estimate accepted), no hysteresis on the switch, and the orientation
step's w = k_w T122/T112; ``default`` the project's measures (trifocal_tracking: ``norm``,
``prior`` 20, ``min_consistency`` 0.9; ``T_h_release`` 2, ``orientation_tracked``), which hold
the final error within 6 cm and 1 deg under 0.5 px (0.0031 rad) of bearing noise
(tests/agents/servo/test_trifocal_law.py). Both follow the derivative table where the slide's M prints
-sin(phi1)/T_N.

Start region: the law assumes T121 = -y1 > 0 (the start behind the target) and a heading that
lets the straight start move and the decoupling step reach the axis; from starts in front of the
target or turned away from it it does not converge (the 1D tensor's sign and the phi2 branch;
the measured table: benchmarks/out/servo_grid_tables.md).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Annotated, ClassVar, Literal

import msgspec
import numpy as np

from agents import events as ev
from agents.base import AgentSpec, Behaviour, Decision
from agents.geometry import NonNeg, Pos
from agents.observations import Observation
from agents.geometry import clip_action
from agents.servo.law_setup import apply_variant, ground_needs
from agents.servo.switching import ModeLog, cosine_decay, sat
from agents.servo.trifocal_tracking import HeadingTracker, TensorTracker, TripletSource, orientation_error
from agents.spec import BearingSpec, Needs
from comms.messages import Message


# paper: the slides' normalisation by T121, the plain linear tensor, no hysteresis, the slide's
# orientation law; default: the project's measures (docstring)
VARIANTS: dict[str, dict[str, object]] = {
    "paper": {"normalise": "T121", "prior": 0.0, "min_consistency": 0.0, "T_h_release": 1.0, "orientation": "slide"},
    "default": {"normalise": "norm", "prior": 20.0, "min_consistency": 0.9, "T_h_release": 2.0, "orientation": "tracked"},
}


def tt_outputs(T: np.ndarray) -> tuple[float, float]:
    """(xi1, xi2) = (T112 + T121, T212 + T221)."""
    return float(T[0, 0, 1] + T[0, 1, 0]), float(T[1, 0, 1] + T[1, 1, 0])


def tt_matrix(T: np.ndarray, phi1: float, T_N: float) -> np.ndarray:
    """M with d/dt (xi1, xi2) = M (v, w) (see the module docstring)."""
    return np.array([[-np.cos(phi1) / T_N, T[0, 1, 1] - T[0, 0, 0]],
                     [np.sin(phi1) / T_N, T[1, 1, 1] - T[1, 0, 0]]])


def phi1_from_start(T: np.ndarray, v_start: float) -> float:
    """phi1 from the tensor after the straight start move (see the module docstring):
    T111 = s1 D / T_N, T112 = -c1 D / T_N with D the distance driven (sign of v_start)."""
    sg = 1.0 if v_start >= 0 else -1.0
    return float(np.arctan2(sg * T[0, 0, 0], -sg * T[0, 0, 1]))


@dataclass
class Tick:
    """What one tick reads before the phase is chosen: the tensor (None with the reason ``error``
    when there is none), and from it the law's quantities (NaN without a tensor): tr = t - t0, the
    outputs' desired rates xidot^d, the surfaces s = xi - xi^d, M and det M.
    ``info`` is the decision's info being filled."""

    t: float
    info: dict
    T: np.ndarray | None = None
    error: ValueError | None = None
    tr: float = float("nan")
    xi_d_rate: tuple[float, float] = (float("nan"), float("nan"))
    s: tuple[float, float] = (float("nan"), float("nan"))
    M: np.ndarray | None = None
    det: float = float("nan")


Command = tuple[np.ndarray, float, float]   # the action (v, w) and the v, w logged in info


@dataclass(frozen=True)
class Exit:
    """A transition: when ``test`` holds (``when`` says it in words) the tick's phase is ``to``."""

    when: str
    test: Callable[[TrifocalServo, Tick], bool]
    to: str


@dataclass(frozen=True)
class Phase:
    """A phase of the law: its command, its exits (tested in order) and the events on entering it."""

    run: Callable[[TrifocalServo, Tick], Command]
    exits: tuple[Exit, ...]
    on_enter: Callable[[Tick], list[str]] = field(default=lambda k: [])


# exit conditions (module docstring, "Phases")
def _has_tensor(law: TrifocalServo, k: Tick) -> bool:
    return k.T is not None


def _no_tensor(law: TrifocalServo, k: Tick) -> bool:
    return k.T is None


def _tau_elapsed(law: TrifocalServo, k: Tick) -> bool:
    """The position step's time tau has passed (xi^d has reached 0)."""
    return not k.tr < law.params.tau


def _regular(law: TrifocalServo, k: Tick) -> bool:
    """|det M| >= T_h: the decoupling controller is defined away from the singularity."""
    return abs(k.det) >= law.params.T_h


def _near_singular(law: TrifocalServo, k: Tick) -> bool:
    """|det M| < T_h (or undefined): M^-1 is too large, the bounded controller takes over."""
    return not _regular(law, k)


def _released(law: TrifocalServo, k: Tick) -> bool:
    """|det M| >= T_h_release T_h: the bounded controller hands back (the hysteresis)."""
    p = law.params
    return abs(k.det) >= p.T_h * p.T_h_release


def _tensor_and(test: Callable[[TrifocalServo, Tick], bool]) -> Callable[[TrifocalServo, Tick], bool]:
    return lambda law, k: k.T is not None and test(law, k)


class TrifocalServo(Behaviour):
    """1D trifocal tensor visual servoing: position by sliding mode (decoupling/bounded), then
    orientation; a phase table (``PHASES``, module docstring)."""

    name = "servo_trifocal"

    class Params(msgspec.Struct, forbid_unknown_fields=True):
        tau: Pos = 25.0
        lambda1: NonNeg = 0.5
        lambda2: NonNeg = 0.5
        kappa1: NonNeg = 0.01
        kappa2: NonNeg = 0.01
        boundary: Pos = 0.01            # boundary layer of sign() on the (dimensionless) surfaces
        k_v: Pos = 0.1
        k_w: Pos = 0.2
        T_h: Pos = 0.002                # switch to the bounded controller when |det M| < T_h
        T_h_release: Annotated[float, msgspec.Meta(ge=1)] | None = None  # back to decoupling at |det M| >= this * T_h
        T_N: Pos = 5.0                  # m, metric scale of the normalised tensor (see normalise)
        k_w_orient: Pos = 0.5
        phi1: float | None = None       # initial heading w.r.t. the target; None: estimated
        t_start: NonNeg = 4.0
        v_start: float = 0.15
        v_max: Pos = 0.5
        w_max: Pos = 0.6
        normalise: Literal["T121", "norm"] | None = None
        min_consistency: Annotated[float, msgspec.Meta(ge=0, le=1)] | None = None
        max_rejected: Annotated[int, msgspec.Meta(ge=0)] = 10   # consecutive rejections, then accept
        prior: NonNeg | None = None     # continuity weight of estimate_with_prior (0: plain estimate)
        sensor: str = "bearing"
        features: Literal["desc", "image"] = "desc"   # image: SIFT on the rendered panoramas
        ratio: Annotated[float, msgspec.Meta(gt=0, le=1)] = 0.8
        ransac_px: Pos = 2.0            # panorama columns, RANSAC transfer-error threshold
        ransac_iters: Annotated[int, msgspec.Meta(ge=1)] = 200
        orientation: Literal["slide", "tracked"] | None = None   # t > tau: w = k_w T122/T112, or the tracked phi2
        variant: Literal["paper", "default"] = "default"   # presets: VARIANTS; a field given here overrides

        def __post_init__(self) -> None:
            apply_variant(self, VARIANTS)

    @classmethod
    def needs(cls, p: Params) -> Needs:
        return ground_needs(p.sensor, BearingSpec, param="sensor", render=p.features == "image")

    def reset(self, spec: AgentSpec, rng: np.random.Generator) -> None:
        super().reset(spec, rng)
        p = self.params
        self.source = TripletSource(spec.goal_views[0][p.sensor], panoramas=p.features == "image", ratio=p.ratio,
                                    ransac_px=p.ransac_px, ransac_iters=p.ransac_iters, rng=self.rng)
        self.tracker = TensorTracker(self.source, normalise=p.normalise, prior=p.prior,
                                     min_consistency=p.min_consistency, max_rejected=p.max_rejected)
        self.heading = HeadingTracker()
        self.start: dict | None = None     # t0, xi_ini, phi1 (fixed at the first tensor)
        self.modes = ModeLog()              # the current phase
        self.w_last = 0.0                   # the last driven w (the heading tracker's advance)

    # --- the dispatch ---------------------------------------------------------------------------

    def step(self, obs: Observation, inbox: list[Message]) -> Decision:
        k = self._read(obs)
        phase = self.next_phase(self.modes.mode, k)
        events = self.modes.set(phase, k.t)
        if events:
            events += self.PHASES[phase].on_enter(k)
        a, v, w = self.PHASES[phase].run(self, k)
        k.info.update(mode=float(self.modes.code), v=v, w=w)
        return Decision(action=a, info=k.info, events=events)

    def next_phase(self, phase: str, k: Tick) -> str:
        """The tick's phase after ``phase``: the first of its exits that holds, else ``phase``."""
        for ex in self.PHASES[phase].exits:
            if ex.test(self, k):
                return ex.to
        return phase

    def _read(self, obs: Observation) -> Tick:
        """The tick's tensor (from t >= t_start) and the law's quantities from it; at the first
        tensor, the start values xi^ini, t0 and phi1."""
        p = self.params
        cur = obs[p.sensor]
        nan = float("nan")
        info = {f"T{i}{j}{k}": nan for i in (1, 2) for j in (1, 2) for k in (1, 2)}
        info.update(xi1=nan, xi2=nan, xi1_d=nan, xi2_d=nan, detM=nan, phi1=nan, phi2=nan, triplets=nan, inliers=nan)
        k = Tick(t=obs.t, info=info)
        if self.source.initial is None:
            self.source.set_initial(cur)
        if k.t < p.t_start:
            return k
        try:
            k.T = self.tracker.update(cur)
        except ValueError as err:
            k.error = err
        if self.source.matches is not None:
            info.update(triplets=self.source.matches[0], inliers=self.source.matches[1])
        if k.T is None:
            return k
        T = k.T
        if self.start is None:
            phi1 = p.phi1 if p.phi1 is not None else phi1_from_start(T, p.v_start)
            self.start = {"t0": k.t, "xi": tt_outputs(T), "phi1": phi1}
        for (i, j, m), x in np.ndenumerate(T):
            info[f"T{i + 1}{j + 1}{m + 1}"] = float(x)
        st = self.start
        k.tr = k.t - st["t0"]
        xi1, xi2 = tt_outputs(T)
        d1, dd1 = cosine_decay(st["xi"][0], k.tr, p.tau)
        d2, dd2 = cosine_decay(st["xi"][1], k.tr, p.tau)
        k.xi_d_rate, k.s = (dd1, dd2), (xi1 - d1, xi2 - d2)
        k.M = tt_matrix(T, st["phi1"], p.T_N)
        k.det = float(np.linalg.det(k.M))
        info.update(xi1=xi1, xi2=xi2, xi1_d=d1, xi2_d=d2, detM=k.det, phi1=st["phi1"], rejected=float(self.tracker.rejected))
        return k

    def _drive(self, v: float, w: float) -> Command:
        """(v, w) clipped to the body's limits; w is remembered for the heading tracker."""
        p = self.params
        a = clip_action(float(v), float(w), p.v_max, p.w_max)
        self.w_last = float(a[1])
        return a, float(a[0]), float(a[1])

    # --- the phases (module docstring, "Phases") -----------------------------------------------

    def _start(self, k: Tick) -> Command:
        """Start move: v = v_start, w = 0. At t = 0 the current and initial views coincide (the
        seed's "C2 = C1" values, 000_591438af36df7527.txt, "Values of the trifocal tensor in
        particular locations") and the linear estimate is rank deficient; driving straight
        separates them and gives phi1 (``phi1_from_start``). Exits at the first tensor (t >=
        t_start): to decoupling if |det M| >= T_h, else to bounded."""
        p = self.params
        return clip_action(p.v_start, 0.0, p.v_max, p.w_max), p.v_start, 0.0

    def _decoupling(self, k: Tick) -> Command:
        """Position correction, the decoupling-based controller (000_591438af36df7527.txt, "Visual
        control - TT based", position correction): (v, w) = M^-1 u, u_i = xidot_i^d - lambda_i s_i
        - kappa_i sat(s_i) (sign with a boundary layer), so that sdot = -lambda s - kappa sat(s).
        Exits: no tensor -> lost; tr >= tau -> orientation; |det M| < T_h (M near its singularity
        at the target) -> bounded."""
        p = self.params
        (s1, s2), (dd1, dd2) = k.s, k.xi_d_rate
        u = np.array([dd1 - p.lambda1 * s1 - p.kappa1 * sat(s1, p.boundary),
                      dd2 - p.lambda2 * s2 - p.kappa2 * sat(s2, p.boundary)])
        v, w = np.linalg.solve(k.M, u)
        return self._drive(v, w)

    def _bounded(self, k: Tick) -> Command:
        """Position correction, the bounded controller near the singularity of M (same slide):
        v = k_v sign(s1), w = -k_w sign(s2 (T222 - T211)) (signs with boundary layers). Exits: no
        tensor -> lost; tr >= tau -> orientation; |det M| >= T_h_release T_h -> decoupling (the
        hysteresis; the slide's switch is T_h_release = 1)."""
        p = self.params
        s1, s2 = k.s
        v = p.k_v * sat(s1, p.boundary)
        w = -p.k_w * sat(s2 * (k.T[1, 1, 1] - k.T[1, 0, 0]), p.boundary * p.boundary)
        return self._drive(v, w)

    def _orientation(self, k: Tick) -> Command:
        """Orientation correction (000_591438af36df7527.txt, "Visual control - TT based", t > tau):
        T122dot = -T112 w, driven to 0 by the slide's w = k_w T122/T112 (``orientation: slide``,
        k_w = k_w_orient) or by w = -k_w_orient phi2 with phi2 from ``HeadingTracker``
        (``tracked``); v = k_v sign(s1) holds the longitudinal position. The last phase: exits
        only when the tensor is lost (-> lost)."""
        p = self.params
        T = k.T
        if p.orientation == "slide":   # the slide's w = k_w T122 / T112 (= -k_w tan(phi2) near 0)
            w = p.k_w_orient * T[0, 1, 1] / T[0, 0, 1] if abs(T[0, 0, 1]) > 1e-12 else 0.0
            k.info["phi2"] = orientation_error(T)
        else:
            phi2 = self.heading.update(T, self.w_last * self.spec.dt)
            w = -p.k_w_orient * phi2
            k.info["phi2"] = phi2
        v = p.k_v * sat(k.s[0], p.boundary)
        return self._drive(v, w)

    def _lost(self, k: Tick) -> Command:
        """No tensor after the start (too few or degenerate triplets, T121 ~ 0): v = w = 0, and the
        event "servo tensor lost: <reason>" on entry. Not in the seed. Exits when the tracker has
        a tensor again: tr >= tau -> orientation, else decoupling if |det M| >= T_h, else
        bounded."""
        return np.zeros(2), 0.0, 0.0

    PHASES: ClassVar[dict[str, Phase]] = {
        "start": Phase(_start, (
            Exit("tensor, |det M| >= T_h", _tensor_and(_regular), "decoupling"),
            Exit("tensor", _has_tensor, "bounded"))),
        "decoupling": Phase(_decoupling, (
            Exit("no tensor", _no_tensor, "lost"),
            Exit("tr >= tau", _tau_elapsed, "orientation"),
            Exit("|det M| < T_h", _near_singular, "bounded"))),
        "bounded": Phase(_bounded, (
            Exit("no tensor", _no_tensor, "lost"),
            Exit("tr >= tau", _tau_elapsed, "orientation"),
            Exit("|det M| >= T_h_release T_h", _released, "decoupling"))),
        "orientation": Phase(_orientation, (
            Exit("no tensor", _no_tensor, "lost"),)),
        "lost": Phase(_lost, (
            Exit("tensor, tr >= tau", _tensor_and(_tau_elapsed), "orientation"),
            Exit("tensor, |det M| >= T_h", _tensor_and(_regular), "decoupling"),
            Exit("tensor", _has_tensor, "bounded")),
            on_enter=lambda k: [ev.SERVO_LOST.text(what="tensor", error=k.error)]),
    }
