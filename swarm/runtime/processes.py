"""The ``processes`` executor: one OS process per agent, lockstep with the tick, over pipes.

Each agent runs in its own process, forked from a template process that imported the agents'
modules once (multiprocessing's forkserver, preloaded with them): no state is inherited from the
coordinator, as with spawn, and N agents cost one interpreter start and one import, not N
(``swarm bench processes_startup``, 2 loaded cores: 12 agents of heading_consensus ready in 2.7 s,
0.5 s for a later run in the same process, where spawning each took 34 s). Frames are bytes
written by the codec of comms.messages (no pickle on the data path):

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
failure too. Workers never see SIGINT (they start with it blocked, then ignore it): Ctrl-C
reaches the coordinator, which stops and joins them, also while they start (it is held back until
every process exists, then raised); a worker whose pipe closes (the coordinator died) exits by
itself, and so does the template.

A script that builds a processes run at its top level, with no ``if __name__ == "__main__":``
guard, would start a run again in every agent process (multiprocessing imports the main script
there): such a process exits at once with :data:`MAIN_GUARD_EXIT`, and the coordinator raises one
AgentStartError that says what to add.
"""

from __future__ import annotations

import gc
import importlib
import multiprocessing as mp
import os
import select
import signal
import sys
import threading
import time
import traceback
from contextlib import contextmanager
from multiprocessing import forkserver, resource_tracker
from multiprocessing.connection import Connection
from typing import Iterator

import numpy as np

from agents.base import AgentSpec, Decision
from agents.observations import Observation
from comms.messages import Message, decode, encode
from swarm.runtime import frames
from swarm.runtime.executors import AgentStartError, RemoteExecutor, agent_rng
from swarm.sensing.images import AgentImages


MAIN_GUARD_EXIT = 213  # exit code of an agent process that found the main script starting a run


def agent_worker(conn: Connection, module: str, qualname: str, spec_bytes: bytes, seed: int, swarm_file: str,
                 planes: list | None = None, modules: list[str] | None = None) -> None:
    """Body of one agent process (``planes``: the scene its images are rendered from; ``modules``:
    the run's behaviour modules, whose message types may reach this agent)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    single_threaded()
    try:
        import swarm
        from swarm.registry import load_behaviour_class, plugin_modules

        if swarm.__file__ != swarm_file:
            raise ImportError(f"this agent process imported swarm from {swarm.__file__}, the coordinator from {swarm_file}")
        plugin_modules()  # reading records defined next to their sensors must decode here too
        for m in modules or ():
            importlib.import_module(m)
        spec = decode(spec_bytes)
        behaviour = load_behaviour_class(module, qualname)()
        behaviour.reset(spec, agent_rng(seed, spec.index))
        steps = frames.step_decoder()
        images = AgentImages(planes or [])
        gc.freeze()  # modules and the behaviour's state live for the run: keep the collector off them
        conn.send_bytes(encode(["ready"]))
    except Exception:
        try:
            conn.send_bytes(encode(["error", traceback.format_exc()]))
        except (BrokenPipeError, OSError):
            pass  # the coordinator is gone (closed while this agent started): nothing to tell
        return
    while True:
        try:
            frame = steps.decode(conn.recv_bytes())
        except (EOFError, OSError):
            return
        if frame[0] == "stop":
            return
        try:
            d = behaviour.step(*frames.step_of(frame, images, spec.index))
            if not isinstance(d, Decision):
                raise TypeError(f"step returned {type(d).__name__}, expected a Decision")
            conn.send_bytes(encode(frames.ok_reply(d)))
        except Exception:
            try:
                conn.send_bytes(encode(frames.error_reply(traceback.format_exc())))
            except (BrokenPipeError, OSError):
                pass
            return


def single_threaded() -> None:
    """One thread for OpenCV in an agent process: the agents are the parallelism, and N agents
    each running a pool of OpenCV threads on the same cores only take turns."""
    import cv2

    cv2.setNumThreads(1)


def importing_main_script() -> bool:
    """True in a process that multiprocessing is starting while it imports the parent's main
    script (what it does so that the script's functions exist in the child)."""
    return bool(getattr(mp.current_process(), "_inheriting", False))


def _preload(specs: list[AgentSpec]) -> list[str]:
    """The modules the template imports once for every agent: the worker's, the sensors' and
    bodies' (plugin_modules) and the behaviours' (with their layers), this project's only (a
    module elsewhere is imported by each agent, so that its import errors are reported per agent)."""
    from swarm.registry import plugin_modules, spec_behaviour_path

    mods = [__name__, "swarm.registry", *plugin_modules()]
    for spec in specs:
        mods.append(spec_behaviour_path(spec)[0])
        mods.extend(layer.module for layer in spec.layers)
    return [m for m in dict.fromkeys(mods) if m.split(".")[0] in ("swarm", "agents", "comms")]


@contextmanager
def _sigint_held() -> Iterator[None]:
    """Hold Ctrl-C back while processes are created, and raise it (KeyboardInterrupt) after.

    SIGINT is blocked in this thread, so a process started meanwhile (the template, its
    resource tracker) inherits the block and never prints an interpreter error for a Ctrl-C
    while it starts; a SIGINT that reaches another thread is only recorded. The agents are forked
    from the template, so they inherit it too."""
    caught: list[int] = []
    main_thread = threading.current_thread() is threading.main_thread()
    if main_thread:
        previous = signal.signal(signal.SIGINT, lambda *_: caught.append(1))
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        if main_thread:
            signal.signal(signal.SIGINT, previous)
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)  # a pending Ctrl-C is raised here
    if caught:
        raise KeyboardInterrupt


def _block_sigint() -> None:
    # again before each process is made: multiprocessing's resource tracker, when it starts,
    # unblocks SIGINT behind itself (a Ctrl-C meanwhile is recorded by _sigint_held's handler)
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})


def _start_template(preload: list[str]) -> None:
    """Start the forkserver with the agents' modules preloaded, if it is not running yet (it
    serves every run of this coordinator process, and exits with it)."""
    resource_tracker.ensure_running()
    _block_sigint()
    forkserver.set_forkserver_preload(preload)  # read when it starts only
    forkserver.ensure_running()


class Processes(RemoteExecutor):
    """One process per agent; see the module docstring. ``start_method`` "spawn" starts each
    agent in a fresh interpreter instead (slower, kept to measure against)."""

    name = "processes"

    def __init__(self, timeout: float = 120.0, start_timeout: float | None = None, start_method: str | None = None) -> None:
        super().__init__()
        if start_method is None:  # forkserver where the platform has it (not Windows)
            start_method = "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"
        if start_method not in ("forkserver", "spawn"):
            raise ValueError(f"start_method: expected forkserver or spawn, got {start_method!r}")
        self.timeout = timeout
        self.start_timeout = start_timeout
        self.start_method = start_method
        self.procs: list[mp.Process] = []
        self.conns: list[Connection] = []
        self.bytes_sent = 0
        self.bytes_received = 0

    def start(self, specs: list[AgentSpec], seed: int) -> None:
        if importing_main_script():
            os._exit(MAIN_GUARD_EXIT)  # quietly: the coordinator says it once, with the fix
        self.specs = specs
        self.active = np.ones(len(specs), dtype=bool)
        self.failures = []
        try:
            self._launch(specs, seed)
            self._replies = frames.reply_decoder()  # after spec_behaviour_path imported the behaviours and their records
            start_timeout = self.start_timeout if self.start_timeout is not None else 60.0 + 5.0 * len(specs)
            replies = self._collect(list(range(len(specs))), start_timeout)
        except BaseException:  # Ctrl-C while the agents start: none is left behind
            self.close()
            raise
        for i, frame in replies.items():
            if frame is not None and frame[0] != "ready":
                self._fail(i, frame[1])
        if any(self.procs[f.index].exitcode == MAIN_GUARD_EXIT for f in self.failures):
            self.close()
            main = getattr(sys.modules.get("__main__"), "__file__", "the main script")
            raise AgentStartError(f"agent processes failed to start: {main} starts a processes run when it is imported, "
                                  "and every agent process imports it again; put the code that runs it under "
                                  "`if __name__ == \"__main__\":`")
        self._abort_start("agent processes failed to start")

    def _launch(self, specs: list[AgentSpec], seed: int) -> None:
        """Create the agent processes (each then imports what the template has not and resets
        its behaviour, all at once); Ctrl-C meanwhile is raised once they all exist."""
        import swarm
        from swarm.registry import message_modules, spec_behaviour_path

        ctx = mp.get_context(self.start_method)
        with _sigint_held():
            if self.start_method == "forkserver":
                _start_template(_preload(specs))
            modules = message_modules(specs)
            for spec in specs:
                _block_sigint()
                parent, child = ctx.Pipe(duplex=True)
                module, qualname = spec_behaviour_path(spec)
                p = ctx.Process(target=agent_worker, args=(child, module, qualname, encode(spec), seed, swarm.__file__,
                                                           list(self.planes), modules),
                                name=f"swarm-agent-{spec.id}", daemon=True)
                p.start()
                child.close()
                self.procs.append(p)
                self.conns.append(parent)

    def _died(self, i: int) -> None:
        self.procs[i].join(5.0)
        self._fail(i, f"agent process exited with code {self.procs[i].exitcode}")

    def reject(self, i: int, error: str) -> None:
        """Out of the run (see Executor.reject): its process is told to stop now."""
        super().reject(i, error)
        try:
            self.conns[i].send_bytes(encode(["stop"]))
        except (BrokenPipeError, OSError):
            pass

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

    def submit(self, obs: list[Observation], inboxes: list[list[Message]], jobs: list[list] | None = None) -> None:
        """Write every live agent's frame; the agents think while the caller goes on."""
        self.failures = []
        self._live = [i for i in range(len(self.specs)) if self.active[i]]
        for i in self._live:
            data = encode(frames.step_frame(obs[i], inboxes[i], jobs[i] if jobs else None))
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
