"""Lockstep floors of the transports the processes executor could use, for ``swarm bench transports``.

Each floor is a coordinator and N spawned echo workers exchanging frames of given sizes with no
work, in lockstep (write every frame, then read every answer), as the processes executor does
each tick. The transports measured:

- ``pipe``: multiprocessing ``Pipe`` (``Connection.send_bytes`` / ``recv_bytes``), what the
  executor uses;
- ``shm``: one shared-memory block per worker (``multiprocessing.shared_memory``) holding the
  frame and the answer, with a pair of semaphores per worker to wake each side;
- ``zmq``: a ZeroMQ PAIR socket per worker over ``ipc://`` (pyzmq, the ``bench`` extra).

Every floor is a function ``start(n, up, down) -> (lockstep, stop)``.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import struct
import tempfile
from multiprocessing.connection import Connection
from typing import Callable

_SHM_HALF = 1 << 16  # bytes for each direction of a worker's block


def echo_pipe(conn: Connection, reply_size: int) -> None:
    """Answer each frame with ``reply_size`` bytes, no work (the floor of the pipe transport)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    reply = b"x" * reply_size
    while True:
        try:
            data = conn.recv_bytes()
        except (EOFError, OSError):
            return
        if data == b"stop":
            return
        conn.send_bytes(reply)


def echo_shm(name: str, go, done, reply_size: int) -> None:
    """Shared-memory echo: wait on ``go``, read the frame, write the answer, post ``done``."""
    from multiprocessing import shared_memory

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    shm = shared_memory.SharedMemory(name=name)
    buf = shm.buf
    reply = b"x" * reply_size
    try:
        while True:
            go.acquire()
            (n,) = struct.unpack_from("<I", buf, 0)
            if n == 0xFFFFFFFF:
                return
            bytes(buf[4 : 4 + n])  # take the frame out, as a worker would
            struct.pack_into("<I", buf, _SHM_HALF, len(reply))
            buf[_SHM_HALF + 4 : _SHM_HALF + 4 + len(reply)] = reply
            done.release()
    finally:
        del buf
        shm.close()


def echo_zmq(address: str, reply_size: int) -> None:
    """ZeroMQ PAIR echo over ``address``."""
    import zmq

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    ctx = zmq.Context()
    sock = ctx.socket(zmq.PAIR)
    sock.connect(address)
    reply = b"x" * reply_size
    try:
        while True:
            data = sock.recv()
            if data == b"stop":
                return
            sock.send(reply)
    finally:
        sock.close(linger=0)
        ctx.term()


Floor = tuple[Callable[[], None], Callable[[], None]]


def start_pipe(n: int, up: int, down: int) -> Floor:
    ctx = mp.get_context("spawn")
    pairs = [ctx.Pipe() for _ in range(n)]
    procs = [ctx.Process(target=echo_pipe, args=(c, down), daemon=True) for _, c in pairs]
    for p in procs:
        p.start()
    conns = [a for a, _ in pairs]
    frame = b"y" * up

    def lockstep() -> None:
        for c in conns:
            c.send_bytes(frame)
        for c in conns:
            c.recv_bytes()

    def stop() -> None:
        for c in conns:
            c.send_bytes(b"stop")
        for p in procs:
            p.join(5)

    return lockstep, stop


def start_shm(n: int, up: int, down: int) -> Floor:
    from multiprocessing import shared_memory

    if max(up, down) + 4 > _SHM_HALF:
        raise ValueError(f"shm floor: frames up to {_SHM_HALF - 4} bytes")
    ctx = mp.get_context("spawn")
    blocks = [shared_memory.SharedMemory(create=True, size=2 * _SHM_HALF) for _ in range(n)]
    gos = [ctx.Semaphore(0) for _ in range(n)]
    dones = [ctx.Semaphore(0) for _ in range(n)]
    procs = [ctx.Process(target=echo_shm, args=(b.name, g, d, down), daemon=True) for b, g, d in zip(blocks, gos, dones)]
    for p in procs:
        p.start()
    frame = b"y" * up
    bufs = [b.buf for b in blocks]

    def lockstep() -> None:
        for buf, go in zip(bufs, gos):
            struct.pack_into("<I", buf, 0, len(frame))
            buf[4 : 4 + len(frame)] = frame
            go.release()
        for buf, done in zip(bufs, dones):
            done.acquire()
            (m,) = struct.unpack_from("<I", buf, _SHM_HALF)
            bytes(buf[_SHM_HALF + 4 : _SHM_HALF + 4 + m])

    def stop() -> None:
        for buf, go in zip(bufs, gos):
            struct.pack_into("<I", buf, 0, 0xFFFFFFFF)
            go.release()
        for p in procs:
            p.join(5)
        bufs.clear()
        for b in blocks:
            b.close()
            b.unlink()

    return lockstep, stop


def start_zmq(n: int, up: int, down: int) -> Floor:
    import zmq

    ctx = zmq.Context()
    folder = tempfile.mkdtemp(prefix="swarm-zmq-")
    socks, procs = [], []
    mpctx = mp.get_context("spawn")
    for i in range(n):
        address = f"ipc://{folder}/{i}"
        s = ctx.socket(zmq.PAIR)
        s.bind(address)
        socks.append(s)
        procs.append(mpctx.Process(target=echo_zmq, args=(address, down), daemon=True))
    for p in procs:
        p.start()
    frame = b"y" * up

    def lockstep() -> None:
        for s in socks:
            s.send(frame)
        for s in socks:
            s.recv()

    def stop() -> None:
        for s in socks:
            s.send(b"stop")
        for p in procs:
            p.join(5)
        for s in socks:
            s.close(linger=0)
        ctx.term()
        for f in os.listdir(folder):
            os.unlink(os.path.join(folder, f))
        os.rmdir(folder)

    return lockstep, stop


FLOORS: dict[str, Callable[[int, int, int], Floor]] = {"pipe": start_pipe, "shm": start_shm, "zmq": start_zmq}
