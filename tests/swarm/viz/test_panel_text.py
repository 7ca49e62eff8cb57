"""The panel's text: values and messages, no ``-0`` anywhere, the phase of a named composite."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from swarm.viz.panel import SPEEDS, speed_choices, speed_label
from swarm.viz.panel_text import agent_label, info_markdown, messages_markdown, number, phase_of, value_text


def test_panel_text_shows_values_and_messages():
    from agents.multi.heading_consensus import HeadingMsg

    md = info_markdown({"e23": 0.25, "H": np.eye(3), "labels": np.arange(300.0), "mode": 2})
    assert "| `e23` | 0.25 |" in md and "[1, 0, 0]<br>[0, 1, 0]" in md and "array(300,) 0..299" in md
    msg = messages_markdown([HeadingMsg(heading=0.5), HeadingMsg(heading=1.0, to="robot_2")])
    assert "HeadingMsg** → neighbours: heading=0.5" in msg and "→ robot_2" in msg
    assert "not in the run log" in messages_markdown(None)


@given(st.floats(-1e-3, 1e-3, allow_nan=False), st.sampled_from([".4g", ".3g", ".2f", ".1f", ".0f"]))
def test_no_negative_zero(x, fmt):
    s = number(x, fmt)
    assert not (s.startswith("-") and float(s) == 0.0), s
    assert float(s) == float(format(x, fmt))  # the same number, only the sign of zero dropped


def test_no_negative_zero_in_values_and_tables():
    for v in (-0.0, np.float32(-0.0), np.array([-0.0, -1e-9, 1.0]), np.array([[-0.0, 2.0], [0.5, -0.0]]), np.full(20, -0.0)):
        assert "-0" not in value_text(v).replace("e-0", ""), value_text(v)
    assert "-0" not in info_markdown({"w": -0.0, "v": -1e-12})  # -1e-12 prints as -1e-12, not -0


def test_phase_names_come_from_the_composites_index():
    phases = ("align", "servo")
    assert phase_of({"phase": 1}, phases) == "servo" and phase_of({"phase": np.float64(0.0)}, phases) == "align"
    assert phase_of({"phase": np.nan}, phases) is None and phase_of({"phase": 5}, phases) is None
    assert phase_of({"phase": 1}, None) is None and phase_of(None, phases) is None
    assert agent_label("robot_3", {"phase": 1, "x.w": 0.2}, phases) == "robot_3 · servo"
    assert agent_label("robot_3", {"phase": 1}, None) == "robot_3"  # a plain behaviour's own "phase" is not a composite's
    md = info_markdown({"phase": 0, "epipole_consensus.w_i": 0.1}, phases)
    assert "| **phase** | **align** (1 of 2) |" in md and "| `epipole_consensus.w_i` | 0.1 |" in md


def test_the_speed_control_reads_like_the_status_line():
    assert [speed_label(s) for s in speed_choices(1.0)] == [speed_label(s) for s in SPEEDS]
    assert speed_label(1.0) == "1x" and speed_label(0.0) == "max" and speed_label(0.25) == "0.25x"
    assert speed_label(3.0) in [speed_label(s) for s in speed_choices(3.0)]  # a scenario's own factor is offered
    assert speed_choices(3.0)[-1] == 0.0 and speed_choices(3.0)[:-1] == sorted(speed_choices(3.0)[:-1])
