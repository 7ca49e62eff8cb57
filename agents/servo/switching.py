"""Trajectories and switching of the servo laws: the deck's desired cosine decays, the boundary-layer
sign, the target search before a pinhole law starts, the epipolar region test, and the mode log
behind ``Decision.info["mode"]`` (codes in agents/servo/modes.py).

Source: 000_591438af36df7527.txt, slides "Nonholonomic Epipolar Visual Servoing - FM based" to
"Visual control - TT based".
"""

from __future__ import annotations

import numpy as np

from agents import events as ev
from agents.geometry import clip_action
from agents.servo.frames import centred_pixels
from agents.servo.matching import correspond
from agents.servo.modes import MODES


def cosine_decay(x0: float, t: float, tau: float) -> tuple[float, float]:
    """x0/2 (1 + cos(pi t / tau)) for t <= tau, 0 after (the deck's desired epipole and tensor
    trajectories), and its time derivative."""
    if t >= tau:
        return 0.0, 0.0
    w = np.pi / tau
    return 0.5 * x0 * (1.0 + np.cos(w * t)), -0.5 * x0 * w * np.sin(w * t)


def sat(s: float, eps: float) -> float:
    """sign(s) with a boundary layer of half-width eps (eps = 0: the pure sign)."""
    if eps <= 0:
        return float(np.sign(s))
    return float(np.clip(s / eps, -1.0, 1.0))


class TargetSearch:
    """The start of a pinhole law whose first image does not show its target well: rotate in place
    until it does, then hand over to the law (which takes that image as its first).

    The test, from the robot's own image only: at least ``min_matches`` features matched with the
    goal image (descriptor matching, as the laws) and their centroid within ``start`` (fraction of
    the half-width) of the image centre in the first image, so a start that shows its target
    starts at once; once rotating, within ``centre`` (the robot then hands over with the target
    centred). While features are matched the robot turns towards their
    centroid, w = -gain atan(u_c / ax) bounded by ``w`` (turning left moves the scene right in the
    image), otherwise at ``w`` towards ``direction`` (a law that lost its target turns back towards
    the side where it was last seen). After ``max_turn`` rad of rotation without
    success it stops and says so once ("cannot start"): the target is not to be seen from here.
    """

    def __init__(self, w: float, min_matches: int, centre: float, start: float | None = None, gain: float = 2.0,
                 max_turn: float = 2.0 * np.pi + 0.5, direction: float = 1.0) -> None:
        self.w, self.min_matches, self.centre, self.gain, self.max_turn = w, min_matches, centre, gain, max_turn
        self.direction = 1.0 if direction >= 0 else -1.0   # the turn while nothing is matched (+1: left)
        self.start = centre if start is None else start
        self.turned = 0.0
        self.done = False
        self.failed = False

    def in_view(self, x_cur: np.ndarray, half_width: float) -> bool:
        """The hand-over test on the current image's matched points (centred pixels)."""
        frac = self.start if self.turned == 0.0 else self.centre
        return len(x_cur) >= self.min_matches and abs(float(np.mean(x_cur[:, 0]))) <= frac * half_width

    def step(self, x_cur: np.ndarray, half_width: float, ax: float, dt: float, t: float,
             who: str) -> tuple[float, list[str]]:
        """(w, events) of one search step; sets ``done`` when the target is in view."""
        if self.failed:
            return 0.0, []
        if self.in_view(x_cur, half_width):
            self.done = True
            return 0.0, ([ev.SEARCH_IN_VIEW.text(who=who, t=t, matches=len(x_cur))] if self.turned > 0 else [])
        if self.turned >= self.max_turn:
            self.failed = True
            return 0.0, [ev.CANNOT_START.text(who=who, matches=len(x_cur))]
        if len(x_cur):
            w = float(np.clip(-self.gain * np.arctan(float(np.mean(x_cur[:, 0])) / ax), -self.w, self.w))
        else:
            w = self.direction * self.w
        first = self.turned == 0.0
        self.turned += abs(w) * dt
        return w, ([ev.SEARCH_ROTATING.text(who=who, t=t)] if first else [])


def search_decision(search: TargetSearch, goal, cam, ratio: float, matcher, t: float, dt: float, who: str,
                    modes: "ModeLog", info: dict, v_max: float, w_max: float):
    """One step of ``search`` before a pinhole law starts: the Decision (v = 0, w of the search,
    mode ``search``) while the target is not in view, None once it is (the law then starts from
    this image). Imported lazily by the laws (agents.base.Decision)."""
    from agents.base import Decision

    _, xc = correspond(goal, cam, ratio, matcher)
    w, events = search.step(centred_pixels(xc, cam.K), 0.5 * cam.size[0], float(cam.K[0, 0]), dt, t, who)
    if search.done:
        return None
    events = modes.set("search", t) + events
    info.update(mode=float(modes.code), v=0.0, w=w)
    return Decision(action=clip_action(0.0, w, v_max, w_max), info=info, events=events)


def epipolar_region(e32: float, half_width: float, frac: float, ax: float, who: str) -> str | None:
    """The event (``outside_epipolar_region``) of ``who`` when an epipolar (FM) start cannot be
    served by a pinhole camera, or None.

    Step 1 of the FM laws drives e_23 (the target's centre in the current image) along with
    e_32 = -ax tan(psi) (the robot's centre in the target image, psi its bearing off the target's
    axis); from a start with the target centred, e_23^d(0) = -e_32(0) (``initial_e23_desired``), so
    the path needs the target |psi| off the optical axis: beyond the image's half-width it loses
    every match (measured with a 65 deg camera 45 deg off the axis: lost from 1 and 3 m; from 5 m
    the wide target kept enough features in view and the law converged, so the law says so once
    and carries on)."""
    if abs(e32) <= frac * half_width:
        return None
    return ev.OUTSIDE_EPIPOLAR_REGION.text(who=who, deg=np.degrees(np.arctan(abs(e32) / ax)), e32=abs(e32),
                                           limit=frac * half_width)


class ModeLog:
    """Remembers a law's current mode and turns each change into an event (``servo_switch``)."""

    def __init__(self, mode: str = "start") -> None:
        self.mode = mode

    def set(self, mode: str, t: float) -> list[str]:
        if mode == self.mode:
            return []
        old, self.mode = self.mode, mode
        return [ev.SERVO_SWITCH.text(old=old, new=mode, t=t)]

    @property
    def code(self) -> int:
        return MODES[self.mode]

