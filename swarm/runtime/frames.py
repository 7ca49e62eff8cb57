"""The frames the parallel executors exchange with their agents, and their typed decoders.

::

    step   ("step", k, t, readings, oracle, inbox, jobs)   coordinator -> agent
    reply  ("ok", action, outbox, info, events)         agent -> coordinator
           ("error", traceback)

Observations and decisions travel as flat tuples, not as the ``Observation`` and ``Decision``
records, so that msgspec decodes them by type (comms.messages.TypedDecoder): the readings and
messages inside are rebuilt in C. Per agent and tick that is about 0.5 us where the generic codec
takes about 4 us of Python, and, after every context switch of a lockstep tick, that Python runs
cold (``swarm bench tick_processes``). ``oracle`` and ``info`` are typed ``Any``: records inside
them are revived by :func:`comms.messages.revive`, so every frame decodes to what the generic
codec gives. An action that is a float64 vector travels as a list of floats (bit-exact), which
spares the agent the array extension hook. ``jobs`` are the images the agent's process renders
before the step (swarm.sensing.images: readings come without them on the parallel executors).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from agents.base import Decision
from agents.observations import Observation
from comms.messages import Message, Record, TypedDecoder, revive
from swarm.sensing.images import AgentImages


def step_frame(obs: Observation, inbox: list[Message], jobs: list[Record] | None = None) -> tuple:
    """The frame that asks an agent for its decision at this tick."""
    return ("step", obs.k, obs.t, obs.readings, obs.oracle, inbox, jobs or [])


def ok_reply(d: Decision) -> tuple:
    """The reply that carries an agent's decision."""
    a = d.action
    if type(a) is np.ndarray and a.ndim == 1 and a.dtype == np.float64:
        a = a.tolist()  # as msgpack floats (exact): no array extension, whose hook runs in Python
    return ("ok", a, d.outbox, d.info, d.events)


def error_reply(tb: str) -> tuple:
    """The reply of an agent whose step raised: its traceback."""
    return ("error", tb)


def step_of(frame: Any, images: AgentImages | None = None, agent: int = 0) -> tuple[Observation, list[Message]]:
    """Observation and inbox from a decoded step frame; ``images`` renders the frame's jobs (and
    repeats a slow camera's last image) for agent ``agent``."""
    oracle = frame[4]
    readings = frame[3] if images is None else images.complete(agent, frame[3], frame[6])
    obs = Observation(k=frame[1], t=frame[2], readings=readings, oracle=None if oracle is None else revive(oracle))
    return obs, frame[5]


def decision_of(reply: Any) -> Decision:
    """The Decision of a decoded ``ok`` reply."""
    a = reply[1]
    if type(a) is list and all(type(x) is float for x in a):
        a = np.array(a)  # the float64 vector ok_reply sent as floats
    return Decision(action=a, outbox=reply[2], info=revive(reply[3]), events=reply[4])


def _step(R: Any) -> Any:
    return tuple[str, int, float, dict[str, R], Any, list[R], list[R]]


def _reply(R: Any) -> Any:
    return tuple[str, Any, list[R], dict[str, Any], list[str]]


def step_decoder() -> TypedDecoder:
    """Decoder of one step frame (build it once the agent's modules are imported)."""
    return TypedDecoder(_step)


def reply_decoder() -> TypedDecoder:
    """Decoder of one reply (build it once the behaviours' modules are imported)."""
    return TypedDecoder(_reply)


def batch_step_decoder() -> TypedDecoder:
    """Decoder of a list of step frames or None (one per agent of a Ray actor)."""
    return TypedDecoder(lambda R: list[_step(R) | None])


def batch_reply_decoder() -> TypedDecoder:
    """Decoder of a list of replies or None (a Ray actor's answer)."""
    return TypedDecoder(lambda R: list[_reply(R) | None])
