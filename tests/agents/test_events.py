"""Event kinds (agents/events.py, swarm/runtime/events.py): each kind's text reads back as that
kind (the first that matches) with the same typed fields, and every kind is in the table of
docs/framework.md."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from agents.events import KEY_IMAGE, KINDS, SERVO_SWITCH, kind
from swarm.runtime import events as framework

ALL = {**framework.KINDS, **KINDS}
SAMPLE = {int: 7, float: 3.0, str: "robot_3 (x): y"}   # 3.0: printed exactly by every field format


@pytest.mark.parametrize("key", sorted(ALL))
def test_a_kinds_text_reads_back_as_that_kind_with_its_fields(key):
    k = ALL[key]
    fields = {name: SAMPLE[t] for name, t in k.field_types.items()}
    text = k.text(**fields)
    assert framework.kind(text) is k
    assert k.fields(text) == fields


def test_texts_are_the_ones_the_laws_wrote():
    """Two templates against the prose they replaced, byte for byte; prose is of no kind."""
    assert SERVO_SWITCH.text(old="start", new="decoupling", t=0.0) == "servo switch start -> decoupling at t=0.000"
    assert KEY_IMAGE.text(key=3, t=5.2) == "visual_memory_nav: key image 3 at t=5.20"
    assert kind("some prose") is None and KEY_IMAGE.fields("visual_memory_nav: key image x at t=1.00") is None


def test_every_kind_is_in_the_docs_table():
    doc = (Path(__file__).resolve().parents[2] / "docs" / "framework.md").read_text()
    table = doc.split("## Events", 1)[1].split("\n## ", 1)[0]
    listed = {key for row in table.splitlines() if row.startswith("| `") for key in re.findall(r"`(\w+)`", row.split("|")[1])}
    assert listed == set(ALL)
