"""Messages of the distributed data association protocol (prefix ``Assoc``: names are unique
project-wide). Every message carries the sender's agent index ``robot`` (robots identify each
other when they communicate) and its step count ``tick``. The robots step in lockstep, so a
receiver learns the one-way delay d = its tick - ``tick`` (1 + latency), and a status composed
at tick s tells it that whatever it sent at ticks <= s - d had arrived, or was lost, by then:
that is how a robot decides to resend without a timer.
"""

from __future__ import annotations

import numpy as np

from comms.messages import Message


class AssocFeatures(Message):
    """Local association, exchange: the sender's feature descriptors S_j (m_j, D) float32."""

    robot: int
    tick: int
    desc: np.ndarray


class AssocStatus(Message):
    """The sender's state, every tick while it has something to tell, else every
    ``hello_every`` ticks (a beacon that lets robots meeting later find each other).

    ``done``: every own feature has a final label and the sender has settled (node.py).
    ``heard``: the robots it currently hears. ``have``: the robots whose descriptors it holds.
    ``log_from`` / ``log_have``: for each robot whose updates it receives, the version up to
    which it holds that robot's update log without a gap. ``views``: digests of its complete
    components (views.py) and ``conf_ptr`` / ``conf_bits``: per view, the members known to hold
    that same view (packed bits over the sorted members); a done sender has every member
    confirmed and sends no bits. A beacon (quiet sender) lists no views."""

    robot: int
    tick: int
    done: bool = False
    heard: list[int] = []
    have: list[int] = []
    log_from: list[int] = []
    log_have: list[int] = []
    views: np.ndarray = np.zeros(0, np.int64)
    conf_ptr: np.ndarray = np.zeros(1, np.int64)
    conf_bits: np.ndarray = np.zeros(0, np.uint8)


class AssocUpdate(Message):
    """Versions ``lo < v <= hi`` of the sender's update log (propagation.py): row entries (own
    feature ``feats[e]`` now reaches feature ``keys[e]``: new non-zeros of its rows of A^t) and
    link reports (feature ``rkeys[r]`` is linked to ``rnbr[rptr[r]:rptr[r+1]]`` with matching
    errors ``rerr[...]``), which the robots of inconsistent components relay. Broadcast, or
    addressed (``to``) to one peer to fill a gap; then its row entries are those of the
    sender's features linked to that peer."""

    robot: int
    tick: int
    lo: int
    hi: int
    feats: np.ndarray
    keys: np.ndarray
    rkeys: np.ndarray
    rptr: np.ndarray
    rnbr: np.ndarray
    rerr: np.ndarray
