"""The ``processes`` executor: one OS process per agent, lockstep with the tick, over pipes.

Each agent runs in its own process (spawn start method: no state inherited from the parent).
Frames are bytes written by the codec of comms.messages (no pickle on the data path):

    coordinator -> worker   step frame (swarm.runtime.frames)  |  ["stop"]
    worker -> coordinator   ["ready"]  |  ok reply  |  ["error", traceback]

Step frames and ok replies are decoded by type (swarm.runtime.frames), the rest by the generic
codec.

Why pipes (``swarm bench transports``, 2 cores): shared memory with a semaphore pair per worker
has a faster bare floor (1.5-3x) and ZeroMQ ipc sockets one within 0.6-1.3x of pipes, but the
pipe floor is a fifth (N = 8) to a third (N = 32) of a heading_consensus tick, so shared memory
would save at most that share of it, while pipes carry frames of any size (a rendered 640x480
image is 0.9 MB), report a dead worker as end-of-file in select() (a semaphore wait has to poll for
it) and leave nothing behind when a process is killed.

Every step the coordinator writes all frames, then reads the answers in agent order; a worker
that died reads as end-of-file at once, so it is reported (with its id, its traceback or its exit
code) and never hangs the run; a step that takes longer than ``timeout`` seconds counts as a
failure too. Workers ignore SIGINT: Ctrl-C reaches the coordinator, which stops and joins them;
a worker whose pipe closes (the coordinator died) exits by itself.
"""

from __future__ import annotations

import gc
import multiprocessing as mp
import select
import signal
import time
import traceback
from multiprocessing.connection import Connection

import numpy as np

from agents.base import AgentSpec, Decision
from agents.observations import Observation
from comms.messages import Message, decode, encode
from swarm.runtime import frames
from swarm.runtime.executors import RemoteExecutor, agent_rng


def agent_worker(conn: Connection, module: str, qualname: str, spec_bytes: bytes, seed: int) -> None:
    """Body of one agent process."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        from swarm.registry import load_behaviour_class, plugin_modules

        plugin_modules()  # reading records defined next to their sensors must decode here too
        spec = decode(spec_bytes)
        behaviour = load_behaviour_class(module, qualname)()
        behaviour.reset(spec, agent_rng(seed, spec.index))
        steps = frames.step_decoder()
        gc.freeze()  # modules and the behaviour's state live for the run: keep the collector off them
        conn.send_bytes(encode(["ready"]))
    except Exception:
        conn.send_bytes(encode(["error", traceback.format_exc()]))
        return
    while True:
        try:
            frame = steps.decode(conn.recv_bytes())
        except (EOFError, OSError):
            return
        if frame[0] == "stop":
            return
        try:
            d = behaviour.step(*frames.step_of(frame))
            if not isinstance(d, Decision):
                raise TypeError(f"step returned {type(d).__name__}, expected a Decision")
            conn.send_bytes(encode(frames.ok_reply(d)))
        except Exception:
            try:
                conn.send_bytes(encode(frames.error_reply(traceback.format_exc())))
            except (BrokenPipeError, OSError):
                pass
            return


class Processes(RemoteExecutor):
    """One process per agent; see the module docstring."""

    name = "processes"

    def __init__(self, timeout: float = 120.0, start_timeout: float | None = None) -> None:
        super().__init__()
        self.timeout = timeout
        self.start_timeout = start_timeout
        self.procs: list[mp.Process] = []
        self.conns: list[Connection] = []
        self.bytes_sent = 0
        self.bytes_received = 0

    def start(self, specs: list[AgentSpec], seed: int) -> None:
        from swarm.registry import spec_behaviour_path

        ctx = mp.get_context("spawn")
        self.specs = specs
        self.active = np.ones(len(specs), dtype=bool)
        self.failures = []
        for spec in specs:
            parent, child = ctx.Pipe(duplex=True)
            module, qualname = spec_behaviour_path(spec)
            p = ctx.Process(target=agent_worker, args=(child, module, qualname, encode(spec), seed),
                            name=f"swarm-agent-{spec.id}", daemon=True)
            p.start()
            child.close()
            self.procs.append(p)
            self.conns.append(parent)
        self._replies = frames.reply_decoder()  # after spec_behaviour_path imported the behaviours and their records
        start_timeout = self.start_timeout if self.start_timeout is not None else 60.0 + 5.0 * len(specs)
        replies = self._collect(list(range(len(specs))), start_timeout)
        for i, frame in replies.items():
            if frame is not None and frame[0] != "ready":
                self._fail(i, frame[1])
        self._abort_start("agent processes failed to start")

    def _died(self, i: int) -> None:
        self.procs[i].join(5.0)
        self._fail(i, f"agent process exited with code {self.procs[i].exitcode}")

    def _collect(self, waiting_for: list[int], timeout: float) -> dict[int, list | None]:
        """Read one frame from each agent in ``waiting_for``, in order; dead or late agents fail.

        A dead worker's pipe reads as end-of-file at once, so the sequential poll never hangs on
        it; a live one that does not answer before the deadline is killed and reported.
        """
        out: dict[int, list | None] = {}
        deadline = time.monotonic() + timeout
        for i in waiting_for:
            conn = self.conns[i]
            try:
                # select() on the one descriptor: a single system call, where Connection.poll
                # builds a selector per call
                ready = bool(select.select([conn.fileno()], [], [], max(0.0, deadline - time.monotonic()))[0])
                if not ready:
                    self._fail(i, f"no answer within {timeout:.0f} s (agent timeout)")
                    self.procs[i].kill()
                    out[i] = None
                    continue
                data = conn.recv_bytes()
            except (EOFError, OSError):
                self._died(i)
                out[i] = None
                continue
            self.bytes_received += len(data)
            out[i] = self._replies.decode(data)
        return out

    def submit(self, obs: list[Observation], inboxes: list[list[Message]]) -> None:
        """Write every live agent's frame; the agents think while the caller goes on."""
        self.failures = []
        self._live = [i for i in range(len(self.specs)) if self.active[i]]
        for i in self._live:
            data = encode(frames.step_frame(obs[i], inboxes[i]))
            try:
                self.conns[i].send_bytes(data)
                self.bytes_sent += len(data)
            except (BrokenPipeError, OSError):
                pass  # the sentinel reports the death

    def collect(self) -> list[Decision | None]:
        """Read the answers to the frames of the last ``submit``, in agent order."""
        replies = self._collect(self._live, self.timeout)
        out: list[Decision | None] = [None] * len(self.specs)
        for i, frame in replies.items():
            if frame is None:
                continue
            if frame[0] == "ok":
                out[i] = frames.decision_of(frame)
            else:
                self._fail(i, frame[1])
                self.procs[i].join(1.0)
        return out

    def close(self) -> None:
        for i, c in enumerate(self.conns):
            if self.procs[i].is_alive():
                try:
                    c.send_bytes(encode(["stop"]))
                except (BrokenPipeError, OSError):
                    pass
        deadline = time.monotonic() + 3.0
        for p in self.procs:
            p.join(max(0.0, deadline - time.monotonic()))
        for p in self.procs:
            if p.is_alive():
                p.terminate()
                p.join(1.0)
            if p.is_alive():
                p.kill()
                p.join(1.0)
        for c in self.conns:
            c.close()
        self.procs, self.conns = [], []
