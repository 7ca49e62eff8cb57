"""Fuzzy follower controllers FLC1 (distance) and FLC2 (angle) of 003_15bc755234cb4f6e.txt,
section VII.b, eqs. (51)-(55) and its Table 1 (rule table).

Inputs (paper frame, see agents/multi/stereo_follower.paper_frame):

* FLC1: e_fv = d - d_d (eq. 51), metres, > 0 when the leader is farther than wanted;
  output v (m/s, > 0 forward), eq. (53).
* FLC2: e_fw = phi_d - phi = -phi (eq. 52), radians, phi > 0 when the target is to the right of
  the optical axis, so e_fw > 0 when the target is to the left; output w (rad/s, > 0
  counter-clockwise = turn left), eq. (54) (the extracted text writes FLC2(e_fv); the rule table
  and the inputs' definition make it FLC2(e_fw)).

Rules (Table 1): one rule per input set, the output set carries the same label ("if e is PS then
v is PS"): FLC1 has the 8 labels NS, VNS, ZE, VPS, PS, PM, PB, VPB (ordered from most negative;
only two negative labels because the distance error is bounded below by -d_d, while a leader can
run far ahead), FLC2 the 7 labels NB, NM, NS, ZE, PS, PM, PB.

Membership sets: the project's design, not the paper's. Its Fig. 28 (the sets of both inputs and
outputs) is missing from the extracted text, so both variants of the follower (paper and project)
use the sets below, and any Lyapunov/fuzzy comparison is a comparison with them
(benchmarks/bench_stereo_follow.py). Every number is configurable through :class:`FuzzySets`.
Triangular sets on increasing centres c_1 < ... < c_n; set j rises from c_{j-1} to 1 at c_j and
falls to 0 at c_{j+1}; the first and last sets are shoulders (membership 1 beyond their
centre). Adjacent sets cross at 0.5, the memberships of any input sum to 1 (a Ruspini
partition), and at most two rules fire. Output sets are singletons u_j (the "support" of eq.
55). Weighted-average defuzzification (eq. 55)

    u = sum_j mu_j(e) u_j / sum_j mu_j(e)

is then the piecewise-linear interpolation of the points (c_j, u_j), held constant outside
[c_1, c_n]: monotonic when the u_j are, zero at ZE when u_ZE = 0.

Default sets (SI; the paper works in mm and deg):

=====  ======  ======  =====  =====  =====  =====  =====  =====
FLC1   NS      VNS     ZE     VPS    PS     PM     PB     VPB
e [m]  -0.20   -0.08   0.00   0.05   0.12   0.25   0.50   1.00
v      -0.20   -0.08   0.00   0.10   0.20   0.30   0.40   0.50   (m/s)
=====  ======  ======  =====  =====  =====  =====  =====  =====

=====  =====  =====  =====  =====  =====  =====  =====
FLC2   NB     NM     NS     ZE     PS     PM     PB
e      -30    -15    -5     0      5      15     30     (deg)
w      -30    -18    -7     0      7      18     30     (deg/s)
=====  =====  =====  =====  =====  =====  =====  =====

Rationale: the leader drives at 200 mm/s, so FLC1 reaches 0.2 m/s at PS (12 cm of error) and
saturates at 0.5 m/s (Pioneer-safe), with a gain of 2 /s (slightly above the Lyapunov law's
k_ev lambda_ev = 1.8 /s) near zero; FLC2 spans the rig's half field of view (33 deg) with a
gain of 1.4 /s near zero (the Lyapunov law's is 1 /s) and turns up to 30 deg/s. Without the
feed-forward (paper variant) the follower therefore trails where FLC1 gives the leader's speed,
about 120 mm behind (eq. 46: 125 mm); the paper's "without static error" cannot hold for any
sets with u_ZE = 0 behind a moving leader.
"""

from __future__ import annotations

import math
import msgspec
import numpy as np

__all__ = ["FLC1_LABELS", "FLC2_LABELS", "FuzzySets", "FuzzyFollowParams", "memberships", "defuzzify", "flc"]

FLC1_LABELS: tuple[str, ...] = ("NS", "VNS", "ZE", "VPS", "PS", "PM", "PB", "VPB")
FLC2_LABELS: tuple[str, ...] = ("NB", "NM", "NS", "ZE", "PS", "PM", "PB")


class FuzzySets(msgspec.Struct, forbid_unknown_fields=True):
    """Triangular input sets (peak centres, strictly increasing) and output singletons, one each
    per label in the labels' order; the ZE set must be centred on 0. Either may be left out
    (None) to keep the default of its controller."""

    centres: list[float] | None = None
    outputs: list[float] | None = None

    def check(self, labels: tuple[str, ...]) -> None:
        n = len(labels)
        if len(self.centres) != n:
            raise ValueError(f"centres: expected {n} numbers (one per label {', '.join(labels)}), got {len(self.centres)}")
        if len(self.outputs) != n:
            raise ValueError(f"outputs: expected {n} numbers (one per label {', '.join(labels)}), got {len(self.outputs)}")
        if not all(math.isfinite(c) for c in self.centres + self.outputs):
            raise ValueError("centres and outputs must be finite numbers")
        if any(b <= a for a, b in zip(self.centres, self.centres[1:])):
            raise ValueError(f"centres: must be strictly increasing, got {self.centres}")
        if self.centres[labels.index("ZE")] != 0.0:
            raise ValueError(f"centres: the ZE set must be centred on 0, got {self.centres[labels.index('ZE')]}")


def _flc1_default() -> FuzzySets:
    return FuzzySets(centres=[-0.20, -0.08, 0.0, 0.05, 0.12, 0.25, 0.50, 1.00],
                     outputs=[-0.20, -0.08, 0.0, 0.10, 0.20, 0.30, 0.40, 0.50])


def _flc2_default() -> FuzzySets:
    deg = math.pi / 180.0
    return FuzzySets(centres=[-30 * deg, -15 * deg, -5 * deg, 0.0, 5 * deg, 15 * deg, 30 * deg],
                     outputs=[-30 * deg, -18 * deg, -7 * deg, 0.0, 7 * deg, 18 * deg, 30 * deg])


class FuzzyFollowParams(msgspec.Struct, forbid_unknown_fields=True):
    """FLC1 (distance error, m -> v, m/s) and FLC2 (angle error, rad -> w, rad/s)."""

    flc1: FuzzySets = msgspec.field(default_factory=_flc1_default)
    flc2: FuzzySets = msgspec.field(default_factory=_flc2_default)

    def __post_init__(self) -> None:
        for name, sets, labels, default in (("flc1", self.flc1, FLC1_LABELS, _flc1_default()),
                                            ("flc2", self.flc2, FLC2_LABELS, _flc2_default())):
            if sets.centres is None:
                sets.centres = default.centres
            if sets.outputs is None:
                sets.outputs = default.outputs
            try:
                sets.check(labels)
            except ValueError as e:
                raise ValueError(f"{name}.{e}") from None


def memberships(e: float, centres: list[float] | np.ndarray) -> np.ndarray:
    """Membership of ``e`` in each triangular set on ``centres`` (shoulders at both ends)."""
    c = np.asarray(centres, dtype=float)
    mu = np.zeros(len(c))
    if e <= c[0]:
        mu[0] = 1.0
        return mu
    if e >= c[-1]:
        mu[-1] = 1.0
        return mu
    j = int(np.searchsorted(c, e, side="right")) - 1  # c[j] <= e < c[j+1]
    t = (e - c[j]) / (c[j + 1] - c[j])
    mu[j], mu[j + 1] = 1.0 - t, t
    return mu


def defuzzify(mu: np.ndarray, outputs: list[float] | np.ndarray) -> float:
    """Weighted average of the rules' output singletons (003 eq. 55)."""
    mu = np.asarray(mu, dtype=float)
    s = float(mu.sum())
    if s <= 0.0:
        raise ValueError("no rule fires: the membership sets do not cover the input")
    return float(mu @ np.asarray(outputs, dtype=float) / s)


def flc(e: float, sets: FuzzySets) -> float:
    """One fuzzy controller: fuzzify ``e``, fire the rules of Table 1 (label -> same label),
    defuzzify by eq. (55)."""
    return defuzzify(memberships(float(e), sets.centres), sets.outputs)
