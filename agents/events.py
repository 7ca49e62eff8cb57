"""Event kinds: the one place where the texts of ``Decision.events`` are defined.

An event is one line of prose (written to the run's events.jsonl, shown by the viewer) made by a
kind. An :class:`EventKind` has a key (documented in docs/framework.md, "Events"), a text
template in ``str.format`` syntax and the fields it is made of. Code that emits an event calls
``KIND.text(**fields)``; code that reads one (tests, tools) asks :func:`kind` or
``KIND.fields(event)`` and never parses the prose itself. A field's format gives its type:
``d`` an int, ``e``/``f``/``g`` a float, anything else a string.

:data:`KINDS` holds the behaviours' kinds; the framework's own (agent failed, body halted) are
in swarm/runtime/events.py. Where a behaviour logs the same fact as a typed ``Decision.info``
value (the servo laws' ``mode``, the FoV laws' ``step``, the visual memory's ``key``, the
association's ``done``, a formation robot's ``waiting``, a composite's ``phase``), read that; the
event is its statement for people.
"""

from __future__ import annotations

import re
import string
from dataclasses import dataclass, field
from typing import Any

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|[-+]?(?:nan|inf)"


@dataclass(frozen=True)
class EventKind:
    """A kind of event: ``key`` (its documented name), ``template`` (``str.format``), ``doc``."""

    key: str
    template: str
    doc: str
    _pattern: re.Pattern = field(init=False, repr=False, compare=False)
    _types: dict[str, type] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        parts, types = [], {}
        for literal, name, spec, _ in string.Formatter().parse(self.template):
            parts.append(re.escape(literal))
            if name is None:
                continue
            if not name.isidentifier() or name in types:
                raise ValueError(f"event kind {self.key}: field {name!r} must be a new plain name")
            kind = spec[-1:] if spec else ""
            types[name] = int if kind == "d" else float if kind in ("e", "f", "g") else str
            body = r"[-+]?\d+" if types[name] is int else _NUMBER if types[name] is float else ".*?"
            parts.append(f"(?P<{name}>{body})")
        object.__setattr__(self, "_pattern", re.compile("".join(parts) + r"\Z", re.S))
        object.__setattr__(self, "_types", types)

    @property
    def field_types(self) -> dict[str, type]:
        """The fields of the template and their types, in template order."""
        return dict(self._types)

    def text(self, **fields: Any) -> str:
        """The event of this kind with these fields."""
        return self.template.format(**fields)

    def matches(self, event: str) -> bool:
        """Whether ``event`` is of this kind."""
        return self._pattern.match(event) is not None

    def fields(self, event: str) -> dict[str, Any] | None:
        """The typed fields of ``event``, None if it is not of this kind."""
        m = self._pattern.match(event)
        return None if m is None else {k: self._types[k](v) for k, v in m.groupdict().items()}


KINDS: dict[str, EventKind] = {}


def _kind(key: str, template: str, doc: str) -> EventKind:
    KINDS[key] = k = EventKind(key, template, doc)
    return k


def kind(event: str, kinds: dict[str, EventKind] | None = None) -> EventKind | None:
    """The kind of ``event`` among ``kinds`` (default :data:`KINDS`), None if none matches."""
    return next((k for k in (KINDS if kinds is None else kinds).values() if k.matches(event)), None)


# -- servo laws (agents/servo) ------------------------------------------------------------------
SERVO_SWITCH = _kind("servo_switch", "servo switch {old} -> {new} at t={t:.3f}",
                     "a ground law changed mode (agents/servo/modes.py names; info['mode'] holds the code)")
SEARCH_ROTATING = _kind("search_rotating", "{who}: search: rotating to find the target at t={t:.2f}",
                        "a pinhole law's start does not show its target: it turns in place")
SEARCH_IN_VIEW = _kind("search_in_view", "{who}: search: target in view at t={t:.2f} ({matches:d} matches)",
                       "the search found the target; the law starts from this image")
CANNOT_START = _kind("cannot_start", "{who}: cannot start: the goal image's features are not seen from here "
                                     "(at most {matches:d} matches, a full turn)",
                     "a full turn of search without the target: the robot stops")
OUTSIDE_EPIPOLAR_REGION = _kind(
    "outside_epipolar_region",
    "{who}: outside the epipolar region: {deg:.0f} deg off the target's axis (|e_32| = {e32:.0f} px > "
    "{limit:.0f} px), the target's centre leaves the image on the way",
    "an epipolar (FM) start the pinhole camera may not serve; the law carries on")
# (a searching variant before its plain kind: kind() takes the first match)
SERVO_LOST_SEARCHING = _kind("servo_lost_searching", "servo {what} lost: {error}; searching again (restart {restart:d})",
                             "a ground law lost its measurement (what: epipoles, depth, homography) and searches again")
SERVO_LOST = _kind("servo_lost", "servo {what} lost: {error}",
                   "a ground law lost its measurement (what: epipoles, depth, homography, tensor) and stops")
EH_LOST_SEARCHING = _kind("eh_lost_searching", "servo lost: {error}; searching again (restart {restart:d})",
                          "the epipoles + homography law lost its measurement and searches again")
EH_LOST = _kind("eh_lost", "servo lost: {error}", "the epipoles + homography law lost its measurement and stops")
TARGET_LOST = _kind("target_lost", "{who}: target lost", "a servo law sees too few target points and stops")
HANDS_OVER = _kind("hands_over", "{who}: start {side} the straight-line region (margin {margin:+.1f} deg): "
                                 "hands over to {to}",
                   "an FoV homography law gives the run to the other one (side: inside, outside)")
FOV_STEP = _kind("fov_step", "servo_fov_5step: step {step:d} at t={t:.2f}",
                 "the 5-step FoV law entered step ``step`` (info['step'] holds it)")
FOV3_STEP = _kind("fov3_step", "servo_fov_3step: step {step:d} ({phase}) at t={t:.2f}",
                  "the 3-step FoV law entered step ``step`` (info['step'] holds it)")
FOV_PLAN = _kind("fov_plan", "servo_fov_5step: plan beta={beta:.1f} deg, I=({x:.3f}, {z:.3f}) d",
                 "the 5-step FoV law's plan: the T-curves' bearing beta and their meeting point I (units of d)")
FOV_NO_PLAN = _kind("fov_no_plan", "servo_fov_5step: no plan, stopping: {why}", "the 5-step FoV law has no plan from here and stops")
FOV_APPROACH = _kind("fov_approach", "servo_fov_5step: no plan: {why}; along the line of sight to the target first",
                     "the 5-step FoV law has no plan from here: along the line of sight first (info['step'] = 0)")
KEY_IMAGE = _kind("key_image", "visual_memory_nav: key image {key:d} at t={t:.2f}",
                  "the visual memory switched to key image ``key`` (info['key'] holds it)")
LAST_KEY_STOP = _kind("last_key_stop", "visual_memory_nav: stop at the last key image, t={t:.2f}",
                      "the visual memory reached its last key image and stopped")
FEW_TARGET_POINTS = _kind("few_target_points", "uav_adaptive: only {seen:d} target points seen at t={t:.2f}",
                          "the UAV law sees too few target points and holds")
GAINS_BOOSTED = _kind("gains_boosted", "uav_adaptive: adaptation gains boosted",
                      "the UAV law raised its adaptation gains (said once)")

# -- multi-robot behaviours (agents/multi) and composites (agents/compose.py) --------------------
ASSOCIATION_DONE = _kind("association_done", "association done at tick {tick:d}: {rounds:d} rounds, {peers:d} peers, "
                                             "{inconsistent:d} own features in inconsistent components",
                         "the robot's association is done (info['done'] becomes 1)")
ASSOCIATION_WITHDRAWN = _kind("association_withdrawn",
                              "association done withdrawn at tick {tick:d}: new information, waiting for {waiting}",
                              "new information reopened a done association (info['done'] back to 0)")
CAMERA_BLIND = _kind("camera_blind", "{seen:d} robot(s) in view at step {k:d}: no homography, no commands",
                     "the formation camera sees too few robots to command them (said once per blind spell)")
NO_COMMAND = _kind("no_command", "no command from the camera at step {k:d}: stopped, waiting",
                   "a formation robot heard no command and stops (info['waiting'] becomes 1)")
COMMAND_AGAIN = _kind("command_again", "command from the camera again at step {k:d}: moving",
                      "a waiting formation robot heard a command again (info['waiting'] back to 0)")
TARGET_ACQUIRED = _kind("target_acquired", "target acquired: d={d:.3f} m, phi={phi:.1f} deg",
                        "the stereo follower found its leader for the first time")
TARGET_REGAINED = _kind("target_regained", "target regained: d={d:.3f} m, phi={phi:.1f} deg",
                        "the stereo follower found its leader again after losing it")
LEADER_LOST = _kind("leader_lost", "target lost: {reason}; stopping", "the stereo follower lost its leader and stops")
PHASE = _kind("phase", "phase {old} -> {new} at step {k:d}",
              "a composite switched phase (info['phase'] holds the index)")
