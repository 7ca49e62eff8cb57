"""Typed frame decoding (swarm.runtime.frames, comms.messages.TypedDecoder) gives exactly what the
generic codec gives, for every frame, including the ones that do not fit the typed layout."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from agents.base import Decision
from agents.multi.heading_consensus import HeadingMsg
from agents.observations import BearingReading, CameraReading, CompassReading, Observation, StereoReading
from comms.messages import Message, TypedDecoder, decode, encode
from swarm.runtime import frames

floats = st.floats(allow_nan=False, allow_infinity=False, width=64)


class FrameProbe(Message):
    payload: np.ndarray
    note: str = ""


def _camera(n: int, seed: int, image: bool) -> CameraReading:
    rng = np.random.default_rng(seed)
    return CameraReading(uv=rng.random((n, 2)) * 640, desc=rng.random((n, 8)).astype(np.float32), K=np.eye(3),
                         size=(640, 480), image=rng.integers(0, 255, (4, 6, 3), dtype=np.uint8) if image else None)


readings = st.dictionaries(
    st.sampled_from(["camera", "compass", "bearing", "stereo"]),
    st.one_of(
        st.builds(_camera, st.integers(0, 5), st.integers(0, 9), st.booleans()),
        st.builds(CompassReading, heading=floats),
        st.builds(lambda n: BearingReading(bearings=np.linspace(-3, 3, n), desc=np.ones((n, 4), np.float32)), st.integers(0, 4)),
        st.builds(lambda n, b: StereoReading(left=_camera(n, 1, False), right=_camera(n, 2, False), baseline=b),
                  st.integers(0, 3), floats),
    ),
    max_size=3,
)
messages = st.lists(st.one_of(
    st.builds(HeadingMsg, heading=floats, sender=st.sampled_from(["r_0", "r_1"]), seq=st.integers(0, 99)),
    st.builds(lambda n, to: FrameProbe(payload=np.arange(n, dtype=np.int32), to=to), st.integers(0, 4),
              st.none() | st.just("r_2")),
), max_size=4)
oracles = st.none() | st.builds(lambda h: {"state": np.array([1.0, 2.0, h]), "truth": {"compass": CompassReading(heading=h)}},
                                floats)


def _same(a, b) -> bool:
    """Equal bytes and equal record classes all the way down (tuples and lists alike)."""
    if encode(a) != encode(b):
        return False
    if isinstance(a, (list, tuple)):
        return all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, dict):
        return all(_same(a[k], b[k]) for k in a)
    if hasattr(a, "__struct_fields__"):
        return type(a) is type(b) and all(_same(getattr(a, f), getattr(b, f)) for f in a.__struct_fields__)
    return type(a) is type(b) or (isinstance(a, (tuple, list)) and isinstance(b, (tuple, list)))


@settings(max_examples=80, deadline=None)
@given(st.integers(0, 10_000), floats, readings, oracles, messages)
def test_step_frames_decode_as_the_generic_codec(k, t, reads, oracle, inbox):
    obs = Observation(k=k, t=t, readings=reads, oracle=oracle)
    data = encode(frames.step_frame(obs, inbox))
    typed = frames.step_of(frames.step_decoder().decode(data))
    generic = frames.step_of(decode(data))
    assert _same(typed[0], generic[0]) and _same(typed[1], generic[1])
    assert _same(typed[0], obs) and _same(typed[1], inbox)
    if oracle is not None:
        assert isinstance(typed[0].oracle["truth"]["compass"], CompassReading)  # revived inside Any


@pytest.mark.slow
@settings(max_examples=60, deadline=None)
@given(st.lists(floats, min_size=1, max_size=4), messages,
       st.dictionaries(st.sampled_from(["w", "e", "probe"]), floats | st.builds(CompassReading, heading=floats), max_size=3),
       st.lists(st.text(max_size=8), max_size=2))
def test_replies_decode_as_the_generic_codec(action, outbox, info, events):
    d = Decision(action=np.array(action), outbox=outbox, info=info, events=events)
    data = encode(frames.ok_reply(d))
    typed = frames.decision_of(frames.reply_decoder().decode(data))
    assert _same(typed, frames.decision_of(decode(data))) and _same(typed, d)
    assert type(typed.action) is np.ndarray and typed.action.dtype == np.float64
    assert typed.action.tobytes() == d.action.tobytes()


def test_actions_that_are_not_float_vectors_travel_as_arrays():
    for action in (np.array([[0.5, 1.0]]), np.array([1, 2], dtype=np.int32), np.array([0.5], dtype=np.float32)):
        got = frames.decision_of(frames.reply_decoder().decode(encode(frames.ok_reply(Decision(action=action)))))
        assert got.action.dtype == action.dtype and got.action.shape == action.shape
        assert got.action.tobytes() == action.tobytes()


def test_frames_that_do_not_fit_the_layout_fall_back_to_the_generic_codec():
    replies = frames.reply_decoder()
    assert replies.decode(encode(frames.error_reply("Traceback: boom"))) == ["error", "Traceback: boom"]
    assert replies.decode(encode(["ready"])) == ["ready"]
    # a field holding another type than its annotation: delivered as sent, as by the generic codec
    bad = Decision(action=np.zeros(2), outbox=[HeadingMsg(heading="north")])  # type: ignore[arg-type]
    got = frames.decision_of(replies.decode(encode(frames.ok_reply(bad))))
    assert isinstance(got.outbox[0], HeadingMsg) and got.outbox[0].heading == "north"
    assert frames.step_decoder().decode(encode(["stop"])) == ["stop"]


def test_a_record_class_defined_after_the_decoder_was_built_decodes():
    steps = frames.step_decoder()

    class LateProbe(Message):
        level: int

    inbox = [LateProbe(level=3, sender="r_1")]
    data = encode(frames.step_frame(Observation(k=1, t=0.1, readings={}), inbox))
    obs, got = frames.step_of(steps.decode(data))
    assert type(got[0]) is LateProbe and got[0].level == 3 and got[0].sender == "r_1"


def test_a_layout_msgspec_cannot_type_decodes_generically():
    class Opaque:  # not a type msgspec knows how to decode
        pass

    dec = TypedDecoder(lambda R: tuple[str, Opaque])
    assert dec.decode(encode(["x", 1])) == ["x", 1]
