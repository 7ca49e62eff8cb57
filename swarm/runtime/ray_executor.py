"""The ``ray`` executor: agents as Ray actors, on this machine or on a cluster.

Agents are grouped into actors (``agents_per_actor``; by default about one actor per CPU of the
cluster), so a tick costs one remote call per actor, not one per agent. Each call carries bytes
written by the codec of comms.messages (observations and inboxes in, decisions out), exactly the
frames of the ``processes`` executor (swarm.runtime.frames); message routing stays in the tick.
The behaviours, their seeds and their inputs are the same as on the other executors, so the
trajectories are the same to the bit.

Address: ``address`` (``swarm run --address ADDR``, ``Simulation(sc, ray_address=ADDR)``) joins
an existing cluster; without one a local Ray is started for the run (loopback node address, no dashboard) and shut down after. Ray
itself listens on more than loopback: to keep a local run to this machine, run it in a
loopback-only network namespace (``unshare -n sh -c 'ip link set lo up; swarm run ...'``), as
the tests do.

An address is checked before Ray is asked to join it: ``HOST:PORT`` (or ``ray://HOST:PORT``) that
nothing answers within a few seconds is one :class:`ClusterUnreachable` line (Ray itself would
retry for minutes), as is a cluster Ray cannot join.

An actor that dies is reported by the ids of the agents it held, as on ``processes``; one that
does not answer within ``timeout`` seconds (stopped, hung) fails its agents too and is killed.
"""

from __future__ import annotations

import gc
import math
import os
import socket
import traceback

import numpy as np

from agents.base import AgentSpec, Decision
from agents.observations import Observation
from comms.messages import Message, decode, encode
from swarm.runtime import frames
from swarm.runtime.executors import AgentStartError, RemoteExecutor, agent_rng


class AgentGroupWorker:
    """The body of one actor: the behaviours of a few agents, stepped in agent order."""

    def __init__(self, entries: list[tuple[str, str, bytes]], seed: int, planes: list | None = None,
                 modules: list[str] | None = None) -> None:
        import importlib

        from swarm.registry import load_behaviour_class, plugin_modules
        from swarm.runtime.processes import single_threaded
        from swarm.sensing.images import AgentImages

        single_threaded()  # as in an agent process: the actors are the parallelism
        plugin_modules()  # reading records defined next to their sensors must decode here too
        for m in modules or ():  # the run's behaviours: their message types may reach these agents
            importlib.import_module(m)
        self.images = AgentImages(planes or [])  # the scene its agents' images are rendered from
        self.indices: list[int] = []
        self.behaviours = []
        self.errors: dict[int, str] = {}
        for module, qualname, spec_bytes in entries:
            spec = decode(spec_bytes)
            self.indices.append(spec.index)
            try:
                b = load_behaviour_class(module, qualname)()
                b.reset(spec, agent_rng(seed, spec.index))
            except Exception:
                b = None
                self.errors[len(self.behaviours)] = traceback.format_exc()
            self.behaviours.append(b)
        self._steps = frames.batch_step_decoder()
        # this actor's process is ours: its modules and behaviours live for the run, so keep the
        # cyclic collector off them (as an agent process does)
        gc.freeze()

    def ready(self) -> bytes:
        return encode(["ready", {str(k): v for k, v in self.errors.items()}])

    def step(self, frame: bytes) -> bytes:
        """frame: [step frame or None per agent] -> [ok reply | error reply | None]
        (swarm.runtime.frames)."""
        out = []
        for b, index, item in zip(self.behaviours, self.indices, self._steps.decode(frame)):
            if item is None or b is None:
                out.append(None)
                continue
            try:
                d = b.step(*frames.step_of(item, self.images, index))
                if not isinstance(d, Decision):
                    raise TypeError(f"step returned {type(d).__name__}, expected a Decision")
                out.append(frames.ok_reply(d))
            except Exception:
                out.append(frames.error_reply(traceback.format_exc()))
        return encode(out)


def ray_available() -> bool:
    try:
        import ray  # noqa: F401
    except ImportError:
        return False
    return True


class ClusterUnreachable(AgentStartError):
    """``--address`` names no Ray cluster this machine can reach: one line, before any retry."""


def check_address(address: str, timeout: float = 3.0) -> None:
    """Raise ClusterUnreachable unless a gRPC server (what Ray's head node runs) answers at
    ``address`` (``HOST:PORT``, ``ray://HOST:PORT``, ``[IPv6]:PORT``) within ``timeout`` seconds;
    ``auto`` and ``local`` are left to Ray. A loopback host is probed where Ray will connect (it
    replaces loopback with this node's address)."""
    if address in ("auto", "local"):
        return
    shown = address if len(address) <= 80 else address[:77] + "..."
    hostport = address.split("://", 1)[1] if "://" in address else address
    host, sep, port_text = hostport.rpartition(":")
    host = host[1:-1] if host.startswith("[") and host.endswith("]") else host
    if not sep or not host or not port_text.isdigit() or not 0 < int(port_text) < 65536:
        raise ClusterUnreachable(f"--address {shown}: expected HOST:PORT (e.g. 127.0.0.1:6379), or auto")
    try:
        from ray._private.services import resolve_ip_for_localhost

        host = resolve_ip_for_localhost(host)
    except Exception:  # noqa: BLE001 - another Ray: probe the host as given
        pass
    try:
        s = socket.create_connection((host, int(port_text)), timeout=timeout)
    except OSError as e:
        reason = f"no answer within {timeout:.0f} s" if isinstance(e, TimeoutError) else (e.strerror or str(e))
        raise ClusterUnreachable(f"--address {shown}: no Ray cluster there ({reason}); start one with "
                                 f"`ray start --head --port {port_text}` or check the address") from None
    try:
        with s:
            s.sendall(HTTP2_PREFACE + HTTP2_SETTINGS)
            head = s.recv(9)
    except OSError:
        head = b""
    if len(head) < 9 or head[3] != 4:  # a gRPC server's first frame is its SETTINGS (type 4)
        raise ClusterUnreachable(f"--address {shown}: something answers there, but not a Ray cluster (no gRPC); "
                                 "check the address and port")


HTTP2_PREFACE = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n"
HTTP2_SETTINGS = b"\x00\x00\x00\x04\x00\x00\x00\x00\x00"  # an empty SETTINGS frame


class RayExecutor(RemoteExecutor):
    """Agents grouped into Ray actors; see the module docstring."""

    name = "ray"

    def __init__(self, agents_per_actor: int = 0, address: str | None = None, timeout: float = 300.0) -> None:
        super().__init__()
        if not ray_available():
            raise RuntimeError("the ray executor needs Ray: pip install 'swarm-vision[ray]'")
        self.agents_per_actor = agents_per_actor
        self.address = address or None
        self.timeout = timeout
        self.actors: list = []
        self.chunks: list[list[int]] = []
        self._owns_ray = False

    def start(self, specs: list[AgentSpec], seed: int) -> None:
        import ray

        from swarm.registry import message_modules, spec_behaviour_path

        if not ray.is_initialized():
            if self.address:
                check_address(self.address)
                try:
                    ray.init(address=self.address, log_to_driver=False, configure_logging=False)
                except Exception as e:  # noqa: BLE001 - Ray's many ways of not joining: one line
                    msg = " ".join(str(e).split())[:200]
                    raise ClusterUnreachable(f"--address {self.address[:80]}: Ray cannot join the cluster there "
                                             f"({type(e).__name__}: {msg})") from None
            else:
                ray.init(num_cpus=os.cpu_count() or 1, include_dashboard=False, log_to_driver=False,
                         configure_logging=False, _node_ip_address="127.0.0.1")
                self._owns_ray = True
        self.specs = specs
        self.active = np.ones(len(specs), dtype=bool)
        self.failures = []
        n = len(specs)
        cpus = int(ray.cluster_resources().get("CPU", 1)) or 1
        per = self.agents_per_actor or max(1, math.ceil(n / cpus))
        self.chunks = [list(range(i, min(i + per, n))) for i in range(0, n, per)]
        remote = ray.remote(num_cpus=0)(AgentGroupWorker)
        modules = message_modules(specs)
        self.actors = []
        for chunk in self.chunks:
            entries = [(*spec_behaviour_path(specs[i]), encode(specs[i])) for i in chunk]
            self.actors.append(remote.options(name=None).remote(entries, seed, list(self.planes), modules))
        self._replies = frames.batch_reply_decoder()  # after spec_behaviour_path imported the behaviours' records
        # an actor's worker process starts and imports first: the agents' step timeout is not for that
        readies = self._gather([a.ready.remote() for a in self.actors], timeout=max(self.timeout, 60.0 + 5.0 * n))
        for chunk, r in zip(self.chunks, readies):
            if r is None:
                continue
            for k, tb in decode(r)[1].items():
                self._fail(chunk[int(k)], tb)
        self._abort_start("ray actors failed to start agents")

    def _gather(self, refs: list, timeout: float | None = None) -> list[bytes | None]:
        """ray.get each ref (``timeout`` seconds each, the agents' by default); an actor that
        died or did not answer fails every agent it held."""
        import ray
        from ray.exceptions import GetTimeoutError, RayActorError

        out: list[bytes | None] = []
        for chunk, ref in zip(self.chunks, refs):
            try:
                out.append(ray.get(ref, timeout=self.timeout if timeout is None else timeout))
            except (RayActorError, GetTimeoutError) as e:
                what = "timed out" if isinstance(e, GetTimeoutError) else "died"
                if isinstance(e, GetTimeoutError):  # stopped or hung: it would hold its CPU for the run
                    self._kill(self.actors[self.chunks.index(chunk)])
                for i in chunk:
                    self._fail(i, f"ray actor holding {', '.join(self.specs[j].id for j in chunk)} {what}: {type(e).__name__}: {e}")
                out.append(None)
        return out

    def submit(self, obs: list[Observation], inboxes: list[list[Message]], jobs: list[list] | None = None) -> None:
        """Send every actor its agents' frames (remote calls: they run while the caller goes on)."""
        self.failures = []
        self._refs = []
        for actor, chunk in zip(self.actors, self.chunks):
            items = [frames.step_frame(obs[i], inboxes[i], jobs[i] if jobs else None) if self.active[i] else None
                     for i in chunk]
            self._refs.append(actor.step.remote(encode(items)))

    def collect(self) -> list[Decision | None]:
        """The decisions of the last ``submit``."""
        refs, self._refs = self._refs, []
        out: list[Decision | None] = [None] * len(self.specs)
        for chunk, data in zip(self.chunks, self._gather(refs)):
            if data is None:
                continue
            for i, r in zip(chunk, self._replies.decode(data)):
                if r is None:
                    continue
                if r[0] == "ok":
                    out[i] = frames.decision_of(r)
                else:
                    self._fail(i, r[1])
        return out

    @staticmethod
    def _kill(actor) -> None:
        import ray

        try:
            ray.kill(actor)
        except Exception:  # noqa: BLE001 - already gone
            pass

    def close(self) -> None:
        try:
            import ray
        except ImportError:
            return
        for a in self.actors:
            self._kill(a)
        self.actors = []
        if self._owns_ray and ray.is_initialized():
            ray.shutdown()
            self._owns_ray = False
