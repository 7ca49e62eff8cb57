"""UAV visual tracking with adaptive depth: homography backstepping on the rigid-body dynamics.

Source: seed 001_36124d192e7166e5.txt, sec. II-V and the appendix. Sign convention: the paper's,
E_z down (see agents/servo/uav_homography_errors.py for the frames and the one conversion
function ``framework_to_paper``); errors are "current - desired", gains positive.

Observation: ``imu`` (R, Omega, V: the paper's INS data) and a ``pinhole`` camera mounted
``look: down`` (its frame is the paper's body frame) seeing the five target points. The reference
image at F* is the scenario's ``goal.reference`` (AgentSpec.reference_view); the goal views
(``goal.path``) are the desired image sequence over one ``period`` (s). The behaviour never sees
position or depth.

Params: ``variant`` (paper | default) presets every setting of the law (``VARIANTS``); a field
given (not None) overrides its variant's value: the gains k1..k5, gamma1, gamma2 of sec. V and
``gamma1_boost``, ``gamma2_boost`` (adaptation gains once |delta1| < ``boost_below``),
``eq26_sign``, ``omega_v_feedforward``, ``x_term`` (derived | printed), ``eps_estimate`` (eq10 |
attitude) and ``eps_filter`` (the observer gain L, 1/s); also rho_hat0 (b_hat0 = 1 / rho_hat0
unless given) and ``period``, ``harmonics`` of the desired sequence's Fourier model.
Info logged per step: rho_hat, b_hat, |delta1|, eps, eps_d, thrust, uv (the five points in
reference order, NaN when unseen) and uv_desired (p_d ~ (I + eps_d n*^T) p*).

The law, with D x := x_dot + Omega x x for body vectors (so D(R^T a) = R^T a_dot, D V = F/m):

    delta1 = eps - R^T eps_d,   w = k1/m delta1 - R^T eps_d',   V^v = b^ w          (sec. IV)
    b^'    = gamma1 delta1^T w                                                      (15)
    delta2 = V - V^v,  F^v/m = B^ + rho^ delta1 - k2/m delta2,                       (17)
           B^ = b^' w - k1/m b^ rho^ V - k1/m b^ R^T eps_d' - b^ R^T eps_d''
    delta3 = F/m - F^v/m,   D delta3 = u/m - Y - X rho~ - A rho^',  u = -T' e3 + T sk(e3) Omega  (19)
    rho^'  = gamma2 [k1/m b^ delta2^T V - delta1^T delta2 - delta3^T X]             (25)
    [u/m]^v = A rho^' + Y - delta2 - k3 delta3                                      (20)
    T' = -m e3^T [u/m]^v                                                            (21)
    T sk(e3) Omega^v = m pi_e3 [u/m]^v   ->  Omega1^v = m u2^v / T, Omega2^v = -m u1^v / T   (22)
    Omega_{1,2}' = (-k4 + s T'/T)(Omega - Omega^v)_{1,2}, s = +1 printed, -1 default       (26)
    Omega_3' = -k5 Omega_3                                                          (28)
    Gamma = I Omega' + Omega x I Omega                                              (27)

Where the extracted text is garbled we derived it again (by hand; tests/agents/servo/uav/test_uav_terms.py
checks every term against finite differences of the closed loop):

* eq (17) is printed "F^v / k1": it is F^v / m (an acceleration; otherwise eq (16) does not
  follow). The paper moves the mass in and out between force and acceleration in eqs (16)-(24);
  we write stage 3 per unit mass (delta3 = (F - F^v)/m), the only reading in which the cross
  terms of (24) cancel, and keep the printed gains (k1/m, k2/m in stages 1-2, k3 and k4 in
  (20), (26)).
* Appendix. With rho = rho^ + rho~, D delta1 = -rho^ V - R^T eps_d' - rho~ V and
  b^'' = gamma1 (D delta1^T w + delta1^T D w) = (b^'')^k + rho~ (b^'')^u,
  (b^'')^u = -gamma1 (V^T w + k1/m delta1^T V). Collecting D(F^v/m):
      A = -k1/m b^ V + delta1                                         (as printed)
      X = (b^'')^u w - (k1/m b^' + rho^ + k1 k2/m^2 b^) V            (printed: -(k1/m b^' - rho^ - k1 k2/m b^) V)
      Y = (b^'')^k w + b^' Dw^k - k1/m b^' rho^ V - k1/m b^ rho^ F/m
          - k1/m (b^' R^T eps_d' + b^ R^T eps_d'') - b^' R^T eps_d'' - b^ R^T eps_d'''
          + rho^ (-rho^ V - R^T eps_d') - k2/m (F/m - b^' w - b^ Dw^k),
      Dw^k = k1/m (-rho^ V - R^T eps_d') - R^T eps_d''.
  The printed X has the opposite sign on its rho^ and b^ terms (and m for m^2); the paper
  variant runs it (``x_term: printed``). The printed Y has no eps_d''' term (assumption 1 says
  one is needed) and a b^'^2 term with no origin in the derivation: both variants use the
  derived Y.
* eq (26) is printed with +T'/T. Since delta4 = T sk(e3)(Omega - Omega^v), that gives
  d/dt delta4 = (2 T'/T - k4) delta4 (Omega^v' neglected, "high gain"); -k4 delta4 needs -T'/T.
* Stability (29)-(33): k1, k2, k3 > 0 and k4 > m^2 / (2 k3), checked at reset (ValueError naming
  the gain). In the per-unit-mass form the quadratic form of (29) needs only k3 k4 > 1/4; (33)
  is stricter and is what we check. The yaw gain k5 is not given in the paper (default 1).

``variant: paper`` - sec. IV-V as printed: k1 = 2.5, gamma1 = 1/400, gamma2 = 1/80, eq (26) with
+T'/T, the printed X, eps from eq (10), no observer, no gain step. Its limits, derived here and
tabulated by benchmarks/bench_uav.py: from the sec. V start (5, 4, 12), 9 m from the circle, the
first stage asks V^v = b^ k1/m delta1 of about 20 m/s, more than the attitude loop can give
without tilting past 90 deg (the world halts a flipped vehicle), so k1 = 2.5 is infeasible from
that start. Near the path delta1 ~ (m/k1) rho b~ w, so (15) reads b~' = -gamma1 (m/k1) rho
|eps_d'|^2 b~: b^ adapts with the time constant 1 / (gamma1 (m/k1) rho |eps_d'|^2), about
4.6e4 s with gamma1 = 1/400, and the printed law tracks the circle with a standing error. A, X, Y
and (24) are exact (tests/agents/servo/uav/test_uav_terms.py).

``variant: default`` - the paper's law with these changes (the effect of each alone is tabulated
by benchmarks/bench_uav.py):

- k1 = 1.0: T > 0 and the tilt below 90 deg in the transient;
- once |delta1| first falls below ``boost_below``, the adaptation gains step up to 8 and 0.1; a
  gain that only increases keeps S3 of (23) non-increasing (d/dt of rho b~^2 / (2 gamma1) gains
  a term -rho b~^2 gamma1' / (2 gamma1^2) <= 0), so (24) still holds;
- eq (26) with -T'/T, as the derivation gives it;
- Omega^v' fed forward in (26) by a backward difference over the control period, so that
  d/dt delta4 = -k4 delta4 exactly;
- the derived X (the printed one flips the vehicle);
- eps from the image with the INS attitude (``epsilon_known_attitude``: 3 unknowns instead of
  the homography's 8; eq (10) takes the attitude from the INS anyway);
- an observer of eps on the kinematics (12) with the INS Omega and V, gain L = 2/s, so that the
  per-frame noise does not bias b^' = gamma1 delta1^T w upwards (a gamma1 k1/m |noise|^2 term).
"""

from __future__ import annotations

from typing import Annotated, Literal

import msgspec
import numpy as np

from agents import events as ev
from agents.base import AgentSpec, Behaviour, Decision
from agents.geometry import NonNeg, Pos
from agents.observations import Observation
from agents.spec import BodySpec, CameraSpec, GoalNeed, ImuSpec, Needs, SensorNeed
from agents.servo.uav_homography_errors import (
    E3,
    DesiredErrorModel,
    M_DOWN,
    calibrated,
    epsilon_eq10,
    epsilon_known_attitude,
    euclidean_homography,
    framework_to_paper,
    match_to_reference,
    paper_torque_to_framework,
)
from comms.messages import Message


def check_stability(k1: float, k2: float, k3: float, k4: float, k5: float, m: float) -> None:
    """Conditions (30)-(33) of 001 (and k5 > 0 of eq 28); ValueError naming the gain."""
    for name, k, eq in (("k1", k1, 30), ("k2", k2, 31), ("k3", k3, 32), ("k5", k5, 28)):
        if not k > 0:
            raise ValueError(f"{name}: must be > 0 (stability condition, eq {eq} of 001), got {k}")
    bound = m * m / (2.0 * k3)
    if not k4 > bound:
        raise ValueError(f"k4: must exceed m^2/(2 k3) = {bound:.4g} (stability condition, eq 33 of 001), got {k4}")


class Gains(msgspec.Struct, frozen=True):
    k1: float
    k2: float
    k3: float
    m: float
    g: float
    gamma1: float
    gamma2: float
    x_term: str = "derived"


def sk(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def backstepping(R: np.ndarray, Omega: np.ndarray, V: np.ndarray, T: float, eps: np.ndarray,
                 eps_d: np.ndarray, b_hat: float, rho_hat: float, gn: Gains) -> dict[str, np.ndarray | float]:
    """Every quantity of eqs (14)-(25) at one instant, in the paper's frames.

    ``eps_d`` is (4, 3): eps_d and its first three derivatives (in F*). Returns delta1..3, w, V^v,
    F^v/m (``fv``), A, X, Y, b^' (``b_dot``), rho^' (``rho_dot``), [u/m]^v (``uv``), T' (``T_dot``)
    and Omega^v_{1,2} (``omega_v``, third entry 0).
    """
    k1m, k2m, m = gn.k1 / gn.m, gn.k2 / gn.m, gn.m
    e1d, e2d, e3d = R.T @ eps_d[1], R.T @ eps_d[2], R.T @ eps_d[3]
    f = gn.g * (R.T @ E3) - (T / m) * E3  # F/m, eq (5) with E_z down
    d1 = eps - R.T @ eps_d[0]
    w = k1m * d1 - e1d
    Vv = b_hat * w
    d2 = V - Vv
    b_dot = gn.gamma1 * float(d1 @ w)  # (15)
    Bh = b_dot * w - k1m * b_hat * rho_hat * V - k1m * b_hat * e1d - b_hat * e2d
    fv = Bh + rho_hat * d1 - k2m * d2  # (17), F^v / m
    d3 = f - fv
    Dd1k = -rho_hat * V - e1d
    Dwk = k1m * Dd1k - e2d
    bdd_k = gn.gamma1 * float(Dd1k @ w + d1 @ Dwk)
    bdd_u = -gn.gamma1 * float(V @ w + k1m * (d1 @ V))
    Dd2k = f - b_dot * w - b_hat * Dwk
    A = -k1m * b_hat * V + d1
    if gn.x_term == "printed":
        X = bdd_u * w - (k1m * b_dot - rho_hat - gn.k1 * gn.k2 / m * b_hat) * V
    else:
        X = bdd_u * w - (k1m * b_dot + rho_hat + k1m * k2m * b_hat) * V
    Y = (bdd_k * w + b_dot * Dwk - k1m * b_dot * rho_hat * V - k1m * b_hat * rho_hat * f
         - k1m * (b_dot * e1d + b_hat * e2d) - b_dot * e2d - b_hat * e3d
         + rho_hat * Dd1k - k2m * Dd2k)
    rho_dot = gn.gamma2 * (k1m * b_hat * float(d2 @ V) - float(d1 @ d2) - float(d3 @ X))  # (25)
    uv = A * rho_dot + Y - d2 - gn.k3 * d3  # (20), per unit mass
    T_dot = -m * float(E3 @ uv)  # (21)
    omega_v = np.array([m * uv[1] / T, -m * uv[0] / T, 0.0])  # (22): T sk(e3) Omega^v = m pi uv
    return {"delta1": d1, "delta2": d2, "delta3": d3, "w": w, "Vv": Vv, "fv": fv, "f": f, "A": A, "X": X, "Y": Y,
            "b_dot": b_dot, "rho_dot": rho_dot, "uv": uv, "T_dot": T_dot, "omega_v": omega_v}


def omega_rate(Omega: np.ndarray, omega_v: np.ndarray, T: float, T_dot: float, k4: float, k5: float,
               sign: float = 1.0, omega_v_dot: np.ndarray | None = None) -> np.ndarray:
    """Eqs (26) and (28): Omega' with (-k4 + sign T'/T)(Omega - Omega^v) on axes 1, 2 (printed
    sign = +1, default = -1), -k5 Omega_3 on axis 3, plus Omega^v' when given."""
    out = (-k4 + sign * T_dot / T) * (Omega - omega_v)
    if omega_v_dot is not None:
        out = out + omega_v_dot
    out[2] = -k5 * Omega[2]
    return out


#: The two named variants (module docstring): every setting of the law, as printed in sec. IV-V
#: (``paper``) and as the project runs it (``default``); benchmarks/bench_uav.py measures each
#: difference (benchmarks/out/uav_tables.md). A Params field that is not None overrides its variant's value.
VARIANTS: dict[str, dict[str, object]] = {
    "paper": {"k1": 2.5, "k2": 1.2, "k3": 2.0, "k4": 2.5, "k5": 1.0, "gamma1": 1.0 / 400.0, "gamma2": 1.0 / 80.0,
              "gamma1_boost": 1.0 / 400.0, "gamma2_boost": 1.0 / 80.0, "eq26_sign": 1, "omega_v_feedforward": False,
              "x_term": "printed", "eps_estimate": "eq10", "eps_filter": 0.0},
    "default": {"k1": 1.0, "k2": 1.2, "k3": 2.0, "k4": 2.5, "k5": 1.0, "gamma1": 1.0 / 400.0, "gamma2": 1.0 / 80.0,
                "gamma1_boost": 8.0, "gamma2_boost": 0.1, "eq26_sign": -1, "omega_v_feedforward": True,
                "x_term": "derived", "eps_estimate": "attitude", "eps_filter": 2.0},
}


def resolve(params) -> dict[str, object]:
    """The law's settings: the variant's values, overridden by the Params fields given (not None)."""
    out = dict(VARIANTS[params.variant])
    out.update({k: getattr(params, k) for k in out if getattr(params, k) is not None})
    return out


class UavAdaptiveTracking(Behaviour):
    """UAV tracks a prerecorded image sequence above a planar target, estimating the depth (001)."""

    name = "uav_adaptive"

    class Params(msgspec.Struct, forbid_unknown_fields=True):
        variant: Literal["paper", "default"] = "default"  # presets: VARIANTS; a field given here overrides
        k1: float | None = None
        k2: float | None = None
        k3: float | None = None
        k4: float | None = None
        k5: float | None = None
        gamma1: Pos | None = None
        gamma2: Pos | None = None
        gamma1_boost: Pos | None = None  # gamma1 once |delta1| < boost_below
        gamma2_boost: Pos | None = None  # gamma2 once |delta1| < boost_below
        boost_below: Pos = 0.05
        eq26_sign: Literal[1, -1] | None = None  # s in (-k4 + s T'/T) of eq (26): +1 printed
        omega_v_feedforward: bool | None = None  # add Omega^v' (backward difference over dt), neglected in (26)
        x_term: Literal["derived", "printed"] | None = None  # X of the appendix
        eps_estimate: Literal["eq10", "attitude"] | None = None  # eps from eq (10), or with the INS attitude
        eps_filter: NonNeg | None = None  # L (1/s) of the eps observer, 0: none
        rho_hat0: Pos = 0.25
        b_hat0: float = 0.0  # 0: 1 / rho_hat0, as in sec. V
        period: Pos = 10.0  # duration of the desired image sequence (one turn), s
        harmonics: Annotated[int, msgspec.Meta(ge=1)] = 2
        reference_yaw: float = 0.0  # heading of F* (known with the reference image)
        camera: str = "camera"
        imu: str = "imu"

    @classmethod
    def needs(cls, p: Params) -> Needs:
        def body_check(body: BodySpec) -> str | None:
            if body.constant("input") != "thrust_rate":
                return "needs body.input: thrust_rate (eq 21 controls the thrust rate)"
            try:
                c = resolve(p)
                check_stability(c["k1"], c["k2"], c["k3"], c["k4"], c["k5"], float(body.constant("mass")))
            except ValueError as e:
                return f"params.{e}"
            return None

        n = 2 * p.harmonics + 1
        return Needs(sensors={p.camera: SensorNeed(CameraSpec, param="camera", look="down"),
                              p.imu: SensorNeed(ImuSpec, param="imu")},
                     body=("quadrotor",), body_check=body_check,
                     goal=GoalNeed(views=n, reference=True, path=True,
                                   hint=f"goal.path: one period of >= {n} desired poses, goal.reference: [x, y, z, yaw] at F*"))

    def reset(self, spec: AgentSpec, rng: np.random.Generator) -> None:
        super().reset(spec, rng)
        p = self.params
        body = spec.body
        self.m, self.g = float(body.constant("mass")), float(body.constant("gravity"))
        c = self.cfg = resolve(p)
        Ib = np.asarray(body.constant("inertia"), float)
        self.I = M_DOWN.T @ np.diag(Ib) @ M_DOWN  # inertia in the paper's body axes
        self.Tdot_max = float(body.constant("thrust_rate_max"))
        self.gains = Gains(c["k1"], c["k2"], c["k3"], self.m, self.g, c["gamma1"], c["gamma2"], c["x_term"])
        self.boost = c["gamma1_boost"] > c["gamma1"] or c["gamma2_boost"] > c["gamma2"]
        self.gains_boosted = Gains(c["k1"], c["k2"], c["k3"], self.m, self.g, max(c["gamma1"], c["gamma1_boost"]),
                                   max(c["gamma2"], c["gamma2_boost"]), c["x_term"])
        views = spec.goal_views
        ref = spec.reference_view[p.camera]
        self.desc_ref = np.asarray(ref.desc)
        self.p_ref = calibrated(ref.uv, ref.K)
        if len(self.p_ref) < 4:
            raise ValueError(f"{spec.id}: the reference image shows {len(self.p_ref)} points; need >= 4")
        samples = []
        for j, v in enumerate(views):
            eps_d, _ = self._epsilon(v[p.camera], np.eye(3))
            if eps_d is None:
                raise ValueError(f"{spec.id}: desired image {j} shows fewer than 4 reference points")
            samples.append(eps_d)
        self.desired = DesiredErrorModel(np.asarray(samples), p.period, p.harmonics)
        self.b_hat = p.b_hat0 if p.b_hat0 > 0 else 1.0 / p.rho_hat0
        self.rho_hat = p.rho_hat0
        self.T = self.m * self.g  # starts hovering (sec. V)
        self.boosted = self._announced = False
        self.omega_v_prev: np.ndarray | None = None
        self.eps_hat: np.ndarray | None = None  # the eps observer's state (eps_filter > 0)
        self._last: tuple[np.ndarray, np.ndarray] | None = None  # (Omega, V) of the previous step

    def _epsilon(self, cam, R: np.ndarray) -> tuple[np.ndarray | None, np.ndarray]:
        """eps of eq (10) (or (11) with R = R_d = I) from one image, or with the attitude R
        (``eps_estimate: attitude``); (None, idx) below 4 matches."""
        idx = match_to_reference(np.asarray(cam.desc), self.desc_ref)
        ok = idx >= 0
        if ok.sum() < 4:
            return None, idx
        p_cur = calibrated(np.asarray(cam.uv)[idx[ok]], cam.K)
        if self.cfg["eps_estimate"] == "attitude":
            return epsilon_known_attitude(p_cur, self.p_ref[ok], R), idx
        try:
            H = euclidean_homography(self.p_ref[ok], p_cur)
        except ValueError:  # e.g. the 4 points left include 3 collinear ones
            return None, idx
        eps, _r = epsilon_eq10(H, p_cur, self.p_ref[ok], R)
        return eps, idx

    def _observe(self, eps: np.ndarray | None, Om: np.ndarray, V: np.ndarray, dt: float) -> np.ndarray | None:
        """The eps the law uses: the measurement, or with ``eps_filter`` L > 0 the observer of eq (12)
        eps_hat' = -Omega x eps_hat - rho_hat V + L (eps - eps_hat) (INS Omega, V; predicted over
        the control period, then corrected by 1 - exp(-L dt) of the innovation)."""
        L = self.cfg["eps_filter"]
        if L <= 0:
            return eps
        if self.eps_hat is not None and self._last is not None:
            Om0, V0 = self._last
            self.eps_hat = self.eps_hat + dt * (-np.cross(Om0, self.eps_hat) - self.rho_hat * V0)
        self._last = (Om, V)
        if eps is not None:
            self.eps_hat = eps if self.eps_hat is None else self.eps_hat + (1.0 - np.exp(-L * dt)) * (eps - self.eps_hat)
        return self.eps_hat

    def desired_pixels(self, eps_d: np.ndarray, K: np.ndarray) -> np.ndarray:
        """Desired image points: p_d ~ H_d p* with H_d = I + eps_d n*^T (R_d = I, eps_d = t_d / d*)."""
        q = self.p_ref @ (np.eye(3) + np.outer(eps_d, E3)).T @ K.T
        return q[:, :2] / q[:, 2:3]

    def step(self, obs: Observation, inbox: list[Message]) -> Decision:
        p, c, dt = self.params, self.cfg, self.spec.dt
        imu, cam = obs[p.imu], obs[p.camera]
        R, Om, V = framework_to_paper(imu.R, imu.omega, imu.velocity, p.reference_yaw)
        measured, idx = self._epsilon(cam, R)
        eps = self._observe(measured, Om, V, dt)
        eps_d = self.desired.derivatives(obs.t)
        uv_log = np.full((len(self.p_ref), 2), np.nan)
        ok = idx >= 0
        uv_log[ok] = np.asarray(cam.uv)[idx[ok]]
        if measured is None:  # fewer than 4 points: hover-hold (keep thrust, damp rates)
            self.omega_v_prev = None
            gamma = self.I @ (-c["k4"] * Om) + np.cross(Om, self.I @ Om)
            return Decision(action=np.concatenate([[0.0], paper_torque_to_framework(gamma)]),
                            events=[ev.FEW_TARGET_POINTS.text(seen=int(ok.sum()), t=obs.t)],
                            info={**self._info(self.rho_hat, self.b_hat, np.full(3, np.nan), np.full(3, np.nan), uv_log, cam.K, eps_d[0]),
                                  "thrust": float(self.T)})
        if self.T <= 1e-3 * self.m * self.g:
            raise RuntimeError(f"eq (22) is singular: thrust T = {self.T:.3g} N <= 0 at t = {obs.t:.2f} s "
                               f"(the gains demand a downward acceleration above g)")
        d1 = float(np.linalg.norm(eps - R.T @ eps_d[0]))
        if self.boost and not self.boosted and d1 < p.boost_below:
            self.boosted = True  # gamma only increases: S3 of (23) stays non-increasing
        gains = self.gains_boosted if self.boosted else self.gains
        with np.errstate(over="raise", invalid="raise", divide="raise"):
            try:
                q = backstepping(R, Om, V, self.T, eps, eps_d, self.b_hat, self.rho_hat, gains)
            except FloatingPointError as e:
                raise RuntimeError(f"the law's terms overflow at t = {obs.t:.2f} s ({e}; b_hat = {self.b_hat:.3g}, "
                                   f"rho_hat = {self.rho_hat:.3g}, |V| = {np.linalg.norm(V):.3g} m/s)") from None
        T_dot = float(np.clip(q["T_dot"], -self.Tdot_max, self.Tdot_max))
        ov_dot = None
        if c["omega_v_feedforward"] and self.omega_v_prev is not None:
            ov_dot = (q["omega_v"] - self.omega_v_prev) / dt
        self.omega_v_prev = q["omega_v"]
        om_dot = omega_rate(Om, q["omega_v"], self.T, T_dot, c["k4"], c["k5"], float(c["eq26_sign"]), ov_dot)
        gamma = self.I @ om_dot + np.cross(Om, self.I @ Om)  # (27)
        info = self._info(self.rho_hat, self.b_hat, q["delta1"], eps, uv_log, cam.K, eps_d[0])
        info["thrust"] = float(self.T)
        # explicit Euler on the controller's own states over the control period
        self.b_hat += dt * q["b_dot"]
        self.rho_hat += dt * q["rho_dot"]
        self.T += dt * T_dot
        events = [ev.GAINS_BOOSTED.text()] if self.boosted and not self._announced else []
        self._announced = self.boosted
        return Decision(action=np.concatenate([[T_dot], paper_torque_to_framework(gamma)]), info=info, events=events)

    def _info(self, rho_hat, b_hat, d1, eps, uv, K, eps_d) -> dict:
        return {"rho_hat": float(rho_hat), "b_hat": float(b_hat), "delta1": float(np.linalg.norm(d1)),
                "eps": np.asarray(eps, float), "eps_d": np.asarray(eps_d, float), "uv": uv,
                "uv_desired": self.desired_pixels(eps_d, K)}
