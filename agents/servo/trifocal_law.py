"""1D trifocal tensor (TT) visual servoing of a unicycle with an omnidirectional (bearing) camera.

Source: 000_591438af36df7527.txt, slides "Visual control - TT based": C1 = (x1, y1, phi1)
initial, C2 = (x2, y2, phi2) current, C3 = (0, 0, 0) target; the tensor table; the time derivatives
of the elements; "position correction" with xi1 = T112 + T121, xi2 = T212 + T221, the error system
edot = M(T, phi1) u - xidot^d, the desired trajectories xi^d = xi^ini/2 (1 + cos(pi t/tau)), the
sliding surfaces, the decoupling-based controller, the bounded controller and the switch when
|det M| < T_h; then "orientation correction" with w = k_w T122/T112 and v = k_v sign(s1).
The switch back from the bounded to the decoupling controller waits for |det M| >= T_h_release T_h
(hysteresis, default 2): with noise det M hovers near T_h and the modes would chatter.

Frame (``frames.deck_bearings``; agents/vision/trifocal1d.py derives the tensor in it): x lateral
right of the target heading, y forward, phi counter-clockwise; a bearing is r = (lateral right,
forward) in the camera's own frame; the robot moves as xdot = -v sin(phi), ydot = v cos(phi).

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

Normalisation. The tensor is estimated linearly (agents.vision.trifocal1d, N >= 7 triplets) up to
scale and sign and divided by its own T121 (the slide's "T_N = T121"): T121 = -y1 > 0 at the start
and T121 = ty1 at the target, away from zero when the robot starts behind the target. The metric
value of T121 (metres) that the v column needs is an estimate ``T_N`` (a constant; the sliding
mode tolerates its error, which only scales v). phi1 (initial heading relative to the target)
is measured from the start move, unless given as ``phi1``: at C2 = C1 the slide's identities give
T111 = T112 = 0, and while w = 0 the derivative table gives T111dot = s1 v/T_N, T112dot =
-c1 v/T_N (constants), so after driving a distance D straight, T111 = s1 D/T_N and
T112 = -c1 D/T_N exactly: phi1 = atan2(T111, -T112) for D > 0 (``phi1_from_start``; T121 is constant
while w = 0, so the normalisation does not change the ratio). The calibrated 5-parameter fit
(agents.vision.trifocal1d) was tried first: with the short baseline of the start it often lands on a
wrong solution.

``normalise: T121`` is the slide's normalisation; it fails when T121 = ty1 cos(phi2) + tx2 sin(phi1)
crosses 0, i.e. when the robot turns ~90 deg away from the target heading on the way, which the
constant-bearing paths of xi^d do for lateral offsets above ~ half the depth. The default
``normalise: norm`` divides by the Frobenius norm with the sign kept by continuity (T121 > 0 at the
first estimate); T_N is then the metric norm of T, ~ sqrt(2) |t1| near the target.

Orientation step (t > tau): T122dot = -T112 w; the slide's w = k_w T122/T112 makes T122 -> 0
exponentially, i.e. phi2 -> n pi; ``orientation_error`` uses atan2(T122, -T112) = phi2 so that n = 0.

Near the goal position the current and target centres coincide and, as at the start, the linear
estimate loses rank: at C2 = C3 the table gives T_ijk = a_i B_jk, a = (ty1, -tx1), B = [[s2, -c2],
[c2, s2]], and every a' (x) B satisfies the triplets (a 2D null space). With noise the plain
estimate (the smallest singular vector) then wanders in it: the tensor's a part drifts, T122/T112
crosses 0/0 (the robot turns by pi) and the sign of xi1's response to v can flip (the robot drives
away). Three measures, each tested (tests/agents/servo/test_trifocal_law.py):

* ``estimate_with_prior``: the tensor is (S + prior e8 I)^-1 t_prev (S = A^T A / N of the design
  matrix, e8 its smallest eigenvalue, i.e. the residual level): one step of shifted inverse
  iteration from the previous tensor, which takes the directions the data fix from the data and
  keeps the previous tensor in the near-null space; noise-free (e8 = 0) it is the plain estimate.
* ``orientation_tracked``: in the orientation step phi2 comes from the rank-1 factor B of the
  2 x 4 unfolding T_i,(jk), whatever a', up to pi, resolved by continuity with the previous value
  advanced by the commanded w dt (started from ``orientation_error``).
* an estimate whose direction differs from the previous one (|cos| < ``min_consistency`` between
  the two 8-vectors) is rejected and the previous tensor kept, at most ``max_rejected`` times in a
  row (a tensor kept for ever froze the robot's view of itself: it then drove away).

With 0.0031 rad of bearing noise (0.5 px of 1024) this took the worst of 6 seeds from C from 53 cm
to 4.3 cm; over poses A-E x seeds 0-15 (80 runs) the worst final errors are 8.8 cm and 0.83 deg,
most under 3 cm (``prior`` 20; ``prior`` 3 left one of 30 at 49 cm).

Rendered panoramas (``features: image``, agents/servo/_omni_features.py): SIFT keypoints of the
bearing sensor's panoramas (``render: true``), matched target -> initial, target -> current with
an initial -> current cycle check, columns converted to bearings (``columns_to_bearings``), then a
seeded RANSAC on the transfer error into the current view (``ransac_px`` columns); the inlier
triplets feed ``estimate_with_prior``. The behaviour sees only its own panoramas and its goal
panorama (AgentSpec.goal_views); a tick without a panorama (``render_every`` > 1) holds the tensor.

Start. At t = 0 the current and initial views coincide and the linear estimate is rank deficient
(only the part of T symmetric in i, j is constrained), so the robot first drives straight for
``t_start`` s at ``v_start``; xi^ini is the first estimated value.

Variants (``VARIANTS``): ``paper`` the slides' law: normalisation by T121, the plain linear
tensor (``prior`` 0, every estimate accepted), no hysteresis on the switch, and the orientation
step's w = k_w T122/T112; ``default`` the project's measures above (``norm``, ``prior`` 20,
``min_consistency`` 0.9, ``T_h_release`` 2, ``orientation_tracked``). Both follow the derivative
table where the slide's M prints -sin(phi1)/T_N.

Start region (grid, benchmarks/out/servo_grid_tables.md): the law assumes T121 = -y1 > 0 (the
start behind the target) and a heading that lets the straight start move and step 1's decoupling
reach the axis; starts in front of the target or turned away from it end 0.1-1.2 m off or turned
by pi (the 1D tensor's sign and the phi2 branch, measured; not fixed here).
"""

from __future__ import annotations

from typing import Annotated, Literal

import msgspec
import numpy as np

from agents.base import AgentSpec, Behaviour, Decision
from agents.geometry import Pos, NonNeg
from agents.observations import Observation
from agents.spec import BearingSpec, Needs
from agents.geometry import clip_action
from agents.servo.frames import deck_bearings
from agents.servo.law_setup import apply_variant, ground_needs
from agents.servo.matching import match_descriptors
from agents.servo.switching import cosine_decay, ModeLog, sat
from agents.servo._omni_features import OmniTriplets, ransac_trifocal
from agents.vision.trifocal1d import estimate_trifocal1d_linear
from comms.messages import Message


# paper: the slides' normalisation by T121, the plain linear tensor, no hysteresis, the slide's
# orientation law; default: the project's measures (docstring)
VARIANTS: dict[str, dict[str, object]] = {
    "paper": {"normalise": "T121", "prior": 0.0, "min_consistency": 0.0, "T_h_release": 1.0, "orientation": "slide"},
    "default": {"normalise": "norm", "prior": 20.0, "min_consistency": 0.9, "T_h_release": 2.0, "orientation": "tracked"},
}


def normalise_tensor(T: np.ndarray, how: str = "T121", previous: np.ndarray | None = None,
                     min_T121: float = 1e-6) -> np.ndarray:
    """Fix the scale and sign of a linear estimate: ``T121`` divides by T121 (the slide's);
    ``norm`` divides by the Frobenius norm with the sign that keeps T121 > 0 at the first estimate
    and continuity (positive inner product with ``previous``) after."""
    T = np.asarray(T, dtype=float).reshape(2, 2, 2)
    if how == "T121":
        if abs(T[0, 1, 0]) < min_T121 * np.linalg.norm(T):
            raise ValueError("T121 ~ 0: the tensor cannot be normalised by T121 (robot turned ~90 deg from the target heading)")
        return T / T[0, 1, 0]
    Tn = T / np.linalg.norm(T)
    ref = previous if previous is not None else None
    sgn = np.sign(np.sum(Tn * ref)) if ref is not None else np.sign(Tn[0, 1, 0])
    return Tn * (sgn if sgn != 0 else 1.0)


def estimate_with_prior(r1: np.ndarray, r2: np.ndarray, r3: np.ndarray, previous: np.ndarray | None,
                        prior: float) -> np.ndarray:
    """Linear TT estimate kept continuous where the triplets leave it undetermined.

    With S = A^T A / N (A the linear design matrix of the bearing triplets, unit bearings,
    agents.vision.trifocal1d) and e8 its smallest eigenvalue (the residual level: 0 without noise,
    ~ sigma^2 with bearing noise sigma), returns (S + prior e8 I)^-1 t_prev normalised: one step
    of shifted inverse iteration from the previous tensor. Directions the data fix (eigenvalues
    >> e8) come from the data; in the near-null space (e.g. current and target centres
    coinciding, where the plain estimate picks an arbitrary vector of a 2D null space) the
    previous tensor's components are kept. ``previous`` None or ``prior`` 0: the plain estimate
    (the smallest eigenvector). Scale and sign as the plain one's (fixed by ``normalise_tensor``).
    """
    T0 = estimate_trifocal1d_linear(r1, r2, r3)
    if previous is None or prior <= 0:
        return T0
    r = [np.asarray(x, float) / np.linalg.norm(x, axis=1, keepdims=True) for x in (r1, r2, r3)]
    A = np.einsum("ni,nj,nk->nijk", *r).reshape(len(r[0]), 8)
    S = A.T @ A / len(A)
    e8 = max(float(np.linalg.eigvalsh(S)[0]), 0.0)
    if e8 <= 1e-15 * np.trace(S):
        return T0  # noise-free: the plain estimate is exact
    t = np.linalg.solve(S + prior * e8 * np.eye(8), np.asarray(previous, float).reshape(8))
    return (t / np.linalg.norm(t)).reshape(2, 2, 2)


def consistency(T: np.ndarray, previous: np.ndarray) -> float:
    """|cos| of the angle between two tensors (1: the same up to scale)."""
    return float(abs(np.sum(T * previous)) / (np.linalg.norm(T) * np.linalg.norm(previous)))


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


def orientation_error(T: np.ndarray) -> float:
    """phi2 at the position goal from T122 = ty1 s2, T112 = -ty1 c2 (ty1 > 0 with our sign):
    atan2(T122, -T112). The slide's w = k_w T122/T112 = -k_w tan(phi2) near phi2 = 0; the angle
    instead of the tangent converges to phi2 = 0 from |phi2| > 90 deg too (the tangent's law would
    settle at phi2 = pi there)."""
    return float(np.arctan2(T[0, 1, 1], -T[0, 0, 1]))


def orientation_tracked(T: np.ndarray, reference: float) -> float:
    """phi2 at the position goal, free of the part of T the data leave undetermined there.

    At C2 = C3 (t2 = 0) the table gives T_ijk = a_i B_jk with a = (ty1, -tx1) and B = [[s2, -c2],
    [c2, s2]] (j, k as rows, columns): the 2 x 4 unfolding T_i,(jk) has rank 1 and so has every
    tensor a' (x) B, whatever a', that the triplets satisfy there (the 2D null space of the linear
    estimate). The leading right singular vector gives B up to sign, hence phi2 = atan2(B11 + B22,
    B21 - B12) up to pi, which is resolved by taking the value nearest ``reference`` (the previous
    estimate advanced by the commanded w dt). ``orientation_error`` instead divides T122 by T112 =
    -a1 c2 and breaks when the undetermined a drifts through a1 = 0 (the robot then turns by pi)."""
    _, _, Vt = np.linalg.svd(np.asarray(T, dtype=float).reshape(2, 4))
    B = Vt[0].reshape(2, 2)
    c = float(np.arctan2(B[0, 0] + B[1, 1], B[1, 0] - B[0, 1]))
    c = reference + np.mod(c - reference + np.pi / 2, np.pi) - np.pi / 2
    return float(np.arctan2(np.sin(c), np.cos(c)))


def triplets(r1, r2, r3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bearing triplets (initial, current, target) matched by descriptor (through the target)."""
    a3, a1 = match_descriptors(r3.desc, r1.desc)
    b3, b2 = match_descriptors(r3.desc, r2.desc)
    common, ia, ib = np.intersect1d(a3, b3, return_indices=True)
    return (deck_bearings(r1.bearings[a1[ia]]), deck_bearings(r2.bearings[b2[ib]]), deck_bearings(r3.bearings[common]))


class TrifocalServo(Behaviour):
    """1D trifocal tensor visual servoing: position by sliding mode (decoupling/bounded), then orientation."""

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
        self.goal = spec.goal_views[0][p.sensor]
        self.omni = OmniTriplets(self.goal.image, ratio=p.ratio) if p.features == "image" else None
        self.initial = None
        self.start: dict | None = None     # t0, xi_ini, phi1
        self.T_prev: np.ndarray | None = None
        self.rejected = 0
        self.rejected_run = 0
        self.modes = ModeLog()
        self.phi2: float | None = None      # orientation step: tracked heading error
        self.w_last = 0.0

    def step(self, obs: Observation, inbox: list[Message]) -> Decision:
        p = self.params
        cur = obs[p.sensor]
        t = obs.t
        nan = float("nan")
        info = {f"T{i}{j}{k}": nan for i in (1, 2) for j in (1, 2) for k in (1, 2)}
        info.update(xi1=nan, xi2=nan, xi1_d=nan, xi2_d=nan, detM=nan, phi1=nan, phi2=nan, triplets=nan, inliers=nan)
        if self.initial is None:
            self.initial = cur
            if self.omni is not None:
                self.omni.set_initial(cur.image)
        T = None
        if t >= p.t_start:
            try:
                trip = self._triplets(cur, info)
                if trip is None:  # no panorama this tick (render_every > 1): hold the last tensor
                    if self.T_prev is None:
                        raise ValueError("no panorama yet")
                    T_raw = self.T_prev
                else:
                    T_raw = estimate_with_prior(*trip, self.T_prev, p.prior)
                T = normalise_tensor(T_raw, p.normalise, self.T_prev)
                if self.T_prev is not None and consistency(T, self.T_prev) < p.min_consistency:
                    if self.rejected_run < p.max_rejected:
                        T = self.T_prev  # an outlier estimate: keep the previous tensor
                        self.rejected += 1
                        self.rejected_run += 1
                    else:
                        self.rejected_run = 0  # the previous tensor is stale: start again from the data
                else:
                    self.rejected_run = 0
                self.T_prev = T
                if self.start is None:
                    phi1 = p.phi1 if p.phi1 is not None else phi1_from_start(T, p.v_start)
                    self.start = {"t0": t, "xi": tt_outputs(T), "phi1": phi1}
            except ValueError as err:
                if self.start is not None:
                    events = self.modes.set("lost", t)
                    info.update(mode=float(self.modes.code), v=0.0, w=0.0)
                    return Decision(action=np.zeros(2), info=info, events=events + ([f"servo tensor lost: {err}"] if events else []))
        if self.start is None:
            events = self.modes.set("start", t)
            info.update(mode=float(self.modes.code), v=p.v_start, w=0.0)
            return Decision(action=clip_action(p.v_start, 0.0, p.v_max, p.w_max), info=info, events=events)
        for i in (1, 2):
            for j in (1, 2):
                for k in (1, 2):
                    info[f"T{i}{j}{k}"] = float(T[i - 1, j - 1, k - 1])
        st = self.start
        tr = t - st["t0"]
        xi1, xi2 = tt_outputs(T)
        d1, dd1 = cosine_decay(st["xi"][0], tr, p.tau)
        d2, dd2 = cosine_decay(st["xi"][1], tr, p.tau)
        s1, s2 = xi1 - d1, xi2 - d2
        M = tt_matrix(T, st["phi1"], p.T_N)
        det = float(np.linalg.det(M))
        info.update(xi1=xi1, xi2=xi2, xi1_d=d1, xi2_d=d2, detM=det, phi1=st["phi1"], rejected=float(self.rejected))
        if tr < p.tau:
            # hysteresis: the bounded controller hands back only well above the threshold, so
            # noise on det M near T_h does not make the modes chatter
            threshold = p.T_h * (p.T_h_release if self.modes.mode == "bounded" else 1.0)
            if abs(det) >= threshold:
                u = np.array([dd1 - p.lambda1 * s1 - p.kappa1 * sat(s1, p.boundary),
                              dd2 - p.lambda2 * s2 - p.kappa2 * sat(s2, p.boundary)])
                v, w = np.linalg.solve(M, u)
                events = self.modes.set("decoupling", t)
            else:
                v = p.k_v * sat(s1, p.boundary)
                w = -p.k_w * sat(s2 * (T[1, 1, 1] - T[1, 0, 0]), p.boundary * p.boundary)
                events = self.modes.set("bounded", t)
        else:
            if p.orientation == "slide":   # the slide's w = k_w T122 / T112 (= -k_w tan(phi2) near 0)
                w = p.k_w_orient * T[0, 1, 1] / T[0, 0, 1] if abs(T[0, 0, 1]) > 1e-12 else 0.0
                info["phi2"] = orientation_error(T)
            else:
                ref = orientation_error(T) if self.phi2 is None else self.phi2 + self.w_last * self.spec.dt
                self.phi2 = orientation_tracked(T, ref)
                w = -p.k_w_orient * self.phi2
                info["phi2"] = self.phi2
            v = p.k_v * sat(s1, p.boundary)
            events = self.modes.set("orientation", t)
        a = clip_action(float(v), float(w), p.v_max, p.w_max)
        self.w_last = float(a[1])
        info.update(mode=float(self.modes.code), v=float(a[0]), w=float(a[1]))
        return Decision(action=a, info=info, events=events)

    def _triplets(self, cur, info: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Bearing vector triplets (initial, current, target): descriptor matches of the
        BearingReadings, or (``features: image``) SIFT three-view matches of the panoramas, the
        inliers of a RANSAC on the transfer error (agents.servo._omni_features). None when the
        current reading carries no panorama."""
        p = self.params
        if self.omni is None:
            return triplets(self.initial, cur, self.goal)
        if cur.image is None:
            return None
        r1, r2, r3 = self.omni.triplets(cur.image)
        threshold = p.ransac_px * 2.0 * np.pi / self.omni.width
        _, inl = ransac_trifocal(r1, r2, r3, self.rng, threshold, p.ransac_iters)
        info.update(triplets=float(len(r1)), inliers=float(inl.sum()))
        return r1[inl], r2[inl], r3[inl]
