"""Typed records and the byte codec that carries them across every transport.

Every message a behaviour sends, every sensor reading and every frame the executors exchange is a
:class:`Record`: a ``msgspec.Struct`` whose class is registered by name when it is defined. The
codec writes MessagePack; numpy arrays travel as an extension record holding their dtype, shape and
raw bytes (DESIGN.md, "Messages and transports"). Decoding never executes code: it reads plain
MessagePack, rebuilds arrays with ``np.frombuffer`` and rebuilds records from the registry of
known record classes by their tag.

Example::

    class Heading(Message):
        heading: float

    data = encode(Heading(heading=0.5))
    assert decode(data) == Heading(heading=0.5)
"""

from __future__ import annotations

from typing import Any, Callable, Union

import msgspec
import numpy as np

_ARRAY_EXT = 1
_TAG = "_t"
_REGISTRY: dict[str, type["Record"]] = {}


class Record(msgspec.Struct, tag=True, tag_field=_TAG, kw_only=True, gc=False):
    """Base of every typed record; subclasses register themselves by class name.

    Records are not tracked by the cyclic garbage collector (``gc=False``): they hold arrays,
    numbers, strings, lists and dicts of those, never a reference back to themselves.
    """

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        name = cls.__name__
        known = _REGISTRY.get(name)
        if known is not None and known.__module__ != cls.__module__:
            raise TypeError(
                f"record name {name!r} is defined twice ({known.__module__} and {cls.__module__}): "
                "rename one, records are decoded by class name"
            )
        _REGISTRY[name] = cls


class Message(Record, kw_only=True):
    """A message between agents.

    ``to`` is the receiving agent id, or None for every one-hop neighbour. ``sender`` and ``seq``
    are stamped by the router when the message is sent; a behaviour leaves them at their defaults.
    """

    to: str | None = None
    sender: str = ""
    seq: int = 0


def _enc_hook(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        arr = obj if obj.flags.c_contiguous else np.array(obj, order="C")
        if arr.dtype.hasobject:
            raise TypeError("object arrays cannot be sent: use a numeric dtype")
        header = msgspec.msgpack.encode((arr.dtype.str, arr.shape))
        return msgspec.msgpack.Ext(_ARRAY_EXT, len(header).to_bytes(4, "little") + header + arr.tobytes())
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"cannot encode {type(obj).__name__}: use numbers, strings, lists, dicts, numpy arrays or Records")


_HEADER = msgspec.msgpack.Decoder(tuple[str, tuple[int, ...]])


def _ext_hook(code: int, data: memoryview) -> Any:
    if code != _ARRAY_EXT:
        raise ValueError(f"unknown extension code {code} in message")
    n = int.from_bytes(data[:4], "little")
    dtype, shape = _HEADER.decode(data[4 : 4 + n])
    arr = np.frombuffer(data[4 + n :], dtype=dtype).reshape(shape)
    return arr.copy()  # own the memory (the frame buffer is reused)


_ENCODER = msgspec.msgpack.Encoder(enc_hook=_enc_hook)
_DECODER = msgspec.msgpack.Decoder(ext_hook=_ext_hook)


def _revive(obj: Any) -> Any:
    """Rebuild records in a freshly decoded tree, in place (the tree is ours: nothing else holds
    it). Exact type checks, not isinstance: MessagePack gives plain dicts and lists only."""
    t = type(obj)
    if t is dict:
        for k, v in obj.items():
            if type(v) is dict or type(v) is list:
                obj[k] = _revive(v)
        tag = obj.get(_TAG)
        if type(tag) is str:
            cls = _REGISTRY.get(tag)
            if cls is None:
                raise ValueError(f"unknown record type {tag!r}: is the module defining it imported?")
            del obj[_TAG]
            return cls(**obj)
        return obj
    if t is list:
        for i, v in enumerate(obj):
            if type(v) is dict or type(v) is list:
                obj[i] = _revive(v)
    return obj


def encode(obj: Any) -> bytes:
    """Encode records, numbers, strings, lists, dicts and numpy arrays to bytes."""
    return _ENCODER.encode(obj)


def decode(data: bytes | memoryview) -> Any:
    """Decode bytes written by :func:`encode`; records come back as their own classes."""
    return _revive(_DECODER.decode(data))


def _array_hook(tp: type, obj: Any) -> Any:
    if tp is np.ndarray:
        return obj  # arrays arrive through the extension hook; anything else stays as it was sent
    raise TypeError(f"cannot decode a {tp!r} field")


class TypedDecoder:
    """Decode frames of a known layout with msgspec's typed decoder: records at typed positions
    are rebuilt in C, with no Python walk over the tree (what :func:`decode` does).

    ``layout(R)`` gives the frame's type, where ``R`` is the union of every registered record
    class, e.g. ``lambda R: tuple[str, list[R]]``. A frame that does not fit the layout (a record
    class registered after the decoder was built, a field holding another type than its
    annotation says, another kind of frame) is decoded by :func:`decode` instead, so the result is
    what the generic codec gives. Records inside ``Any`` positions come back as plain dicts: pass
    those parts through :func:`revive`.
    """

    def __init__(self, layout: Callable[[Any], Any]) -> None:
        self.layout = layout
        self._build()

    def _build(self) -> None:
        self._known = len(_REGISTRY)
        records = Union[tuple(_REGISTRY.values())]  # noqa: UP007 - built at run time
        try:
            self._decoder = msgspec.msgpack.Decoder(self.layout(records), ext_hook=_ext_hook, dec_hook=_array_hook)
        except TypeError:  # a record class whose annotations msgspec cannot type: generic decoding
            self._decoder = None

    def decode(self, data: bytes | memoryview) -> Any:
        if self._decoder is None:
            return decode(data)
        try:
            return self._decoder.decode(data)
        except msgspec.ValidationError:
            if len(_REGISTRY) != self._known:
                self._build()
                return self.decode(data)
            return decode(data)


def revive(obj: Any) -> Any:
    """Rebuild the records in a tree of plain dicts and lists (a part decoded as ``Any``)."""
    return _revive(obj)


def record_types() -> dict[str, type[Record]]:
    """The registry of record classes by tag (a copy)."""
    return dict(_REGISTRY)
