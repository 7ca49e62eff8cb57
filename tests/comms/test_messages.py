"""The codec: records and numpy arrays survive bytes exactly; decoding runs no code."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis.extra.numpy import array_shapes, arrays, scalar_dtypes

from agents.base import Decision
from agents.observations import CameraReading, Observation
from comms.messages import Message, decode, encode


class CodecProbe(Message):
    payload: np.ndarray
    note: str = ""


@settings(max_examples=60, deadline=None)
@given(arrays(scalar_dtypes().filter(lambda d: d.kind in "biuf"), array_shapes(min_dims=0, max_dims=3, max_side=5)))
def test_arrays_roundtrip_bit_exact(a):
    b = decode(encode(CodecProbe(payload=a))).payload
    assert b.dtype == a.dtype and b.shape == a.shape
    assert a.tobytes() == b.tobytes()


def test_nested_records_roundtrip():
    obs = Observation(k=3, t=0.3, readings={"camera": CameraReading(uv=np.ones((2, 2)), desc=np.zeros((2, 4), np.float32),
                                                                       K=np.eye(3), size=(640, 480))})
    d = Decision(action=np.array([0.1, -0.2]), outbox=[CodecProbe(payload=np.arange(3), to="r_1")], info={"e": 1.5})
    obs2, d2 = decode(encode([obs, d]))
    assert isinstance(obs2["camera"], CameraReading) and np.array_equal(obs2["camera"].uv, obs.readings["camera"].uv)
    assert isinstance(d2.outbox[0], CodecProbe) and d2.outbox[0].to == "r_1"
    assert d2.info == {"e": 1.5}


def test_unknown_record_type_is_a_clear_error_and_pickle_is_not_used():
    import msgspec

    data = msgspec.msgpack.encode({"_t": "NoSuchRecord", "x": 1})
    with pytest.raises(ValueError, match="unknown record type 'NoSuchRecord'"):
        decode(data)
    with pytest.raises(TypeError, match="cannot encode"):
        encode(object())
