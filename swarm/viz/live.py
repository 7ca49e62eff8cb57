"""``swarm run NAME --view``: the live 3D view of a running simulation, in the browser (viser).

The viewer is an observer of the tick (DESIGN.md): the simulation owns the loop and calls
``start(sim)``, ``record(step)`` after every tick and ``close(status)``. Threads:

- the simulation's thread runs ``record``: it pushes the robots' positions into the trails, hands
  the latest step to the render thread at most ``fps`` times a second (a newer step replaces one
  not drawn yet: frames are dropped, the simulation never waits for the browser), applies the
  GUI's commands, keeps the real-time factor (``speed``) and blocks while paused;
- viser's threads run the GUI callbacks, which only put commands on a queue (panel.py);
- the render thread draws the latest step in one ``server.atomic()`` block per frame.

Pause: ``record`` blocks (waiting on the command queue) until Play or Step; Step releases one
tick and pauses again. With no browser connected nothing is drawn; a browser's connection is a
command that draws the present step at once. The frame rate is at most ``fps`` and drops so that
drawing takes at most ``budget`` (10%) of one core.

After the run: with ``hold=True`` (``swarm run --view`` unless ``--no-hold``) ``close`` draws the
last step and leaves the server up; the caller then calls :meth:`LiveViewer.hold`, which serves
the panel's view commands (layers, agent, reset view) until Ctrl-C, and :meth:`shutdown`. With
``hold=False`` ``close`` shuts the server down.

Options come from the scenario's ``view:`` block (:class:`swarm.view_options.ViewOptions`), e.g.
``--set view.speed=0`` to run as fast as possible, ``--set view.paused=true`` to start paused,
``--set 'view.hide=[trails]'``. The server binds ``host`` (127.0.0.1 unless asked; see server.py
for the checks) and, when ``port`` is busy, the next free one: :attr:`LiveViewer.url` is the
address actually served.
"""

from __future__ import annotations

import queue
import threading
import time
from typing import Any

import msgspec
import numpy as np

from swarm.view_options import LAYERS, ViewOptions
from swarm.viz.cameras import camera_image
from swarm.viz.features import landmark_labels
from swarm.viz.geometry import Trails
from swarm.viz.panel import NO_AGENT, Panel, speed_label
from swarm.viz.panel_text import info_markdown, messages_markdown, number, phase_tables
from swarm.viz.scene import Frame, PerAgent, SceneView
from swarm.viz.server import start_server, stop_server, url


def view_options(scenario_view: ViewOptions, overrides: dict[str, Any] | None = None) -> ViewOptions:
    """The scenario's view options with ``overrides`` (field -> value) applied and validated."""
    from swarm.config import convert

    return convert({**msgspec.to_builtins(scenario_view), **(overrides or {})}, ViewOptions, ["view"])


def status_text(k: int, steps: int, t: float, status: str, speed: float) -> str:
    """The panel's two status lines (fixed layout: the buttons under them never shift)."""
    return (f"**step** {k + 1} / {steps} &nbsp; **t** {number(t, '.2f')} s  \n"
            f"{status} &nbsp; speed {speed_label(speed)}")


class LiveViewer:
    """Observer serving the live view (see the module docstring)."""

    def __init__(self, host: str = "127.0.0.1", port: int = 8080, options: dict[str, Any] | None = None,
                 hold: bool = False) -> None:
        self.server = start_server(host, port)
        self.url = url(self.server)
        self.host = self.server.get_host()
        self.port = self.server.get_port()
        self.overrides = dict(options or {})
        self.holds = hold
        self.commands: queue.Queue[tuple] = queue.Queue()
        self.k = -1
        self.paused = False
        self.closed = False
        self.ended_status: str | None = None
        self.frames_published = 0
        self.frames_drawn = 0
        self.draw_seconds = 0.0
        self._job: tuple | None = None
        self._cv = threading.Condition()
        self._stopping = False
        self._thread: threading.Thread | None = None
        self._last_pub = -1e9
        self._last_image = -1e9
        self._actions: list[str] = []
        self._feature_ids: dict[int, np.ndarray] = {}
        self._first = True
        self._draw_cost = 0.0
        self._texts: dict[int, str] = {}
        self._down = False
        self.error: BaseException | None = None

    # -- observer ------------------------------------------------------------------------------
    def start(self, sim: Any) -> None:
        self.opts = view_options(sim.scenario.view, self.overrides)
        self.sim = sim
        self.ids = list(sim.ids)
        self.index = {a: i for i, a in enumerate(self.ids)}
        if self.opts.select is not None and self.opts.select not in self.index:
            from swarm.config import ConfigError

            raise ConfigError(f"view.select: no agent {self.opts.select!r}; agents are {self.ids[0]} .. {self.ids[-1]}")
        self.selected: int | None = self.index[self.opts.select] if self.opts.select else 0
        self.speed = self.opts.speed
        self.paused = self.opts.paused
        self.layers = {name: name not in self.opts.hide for name in LAYERS}
        self.phases = phase_tables(sim.scenario)
        self.scene = SceneView(self.server, sim.scenario, sim.world, sim.sensing.sensors, self.opts, self.phases)
        self.panel = Panel(self.server, self.ids, self.commands, self.speed, self.selected, self.layers)
        self.trails = Trails(len(self.ids), self.opts.trail)
        self.trails.push(sim.world.positions())
        self.server.on_client_connect(lambda client: self.commands.put(("connected",)))
        self._anchor(sim.world.t)
        self._thread = threading.Thread(target=self._render_loop, name="swarm-viewer", daemon=True)
        self._thread.start()
        self._initial = Frame(k=-1, world=sim.world, edges=sim.graph().edges, status="ready")
        self._publish(self._initial, force=True)

    def record(self, step: Any) -> None:
        self.k = step.k
        if self._first:
            self._capture_features(step)
            self._first = False
        self.trails.push(step.world.positions())
        self.last = step
        changed = self._drain()
        now = time.perf_counter()
        if changed or now - self._last_pub >= self._period():
            self._publish(self._frame(step))
        if self.speed > 0 and not self.paused:
            self._throttle(step.world.t)
        if self.paused:
            self._hold_tick(step)

    def close(self, status: str) -> None:
        """The run has ended with ``status``: draw its last step; shut down unless holding."""
        if self.closed:
            return
        self.closed = True
        self.ended_status = status
        if self._thread is not None:
            for button in (self.panel.play, self.panel.pause, self.panel.step):
                button.disabled = True  # the run has ended: nothing to play
            self._publish(self._final_frame(), force=True)
        if not self.holds:
            self.shutdown()

    def hold(self, seconds: float | None = None) -> None:
        """After the run: serve the view's commands (layers, agent, reset view, a new tab) until
        Ctrl-C (KeyboardInterrupt, which ends the hold) or for ``seconds``. Play and Step do
        nothing: the run has ended."""
        end = None if seconds is None else time.perf_counter() + seconds
        try:
            while end is None or time.perf_counter() < end:
                wait = 0.5 if end is None else max(0.0, min(0.5, end - time.perf_counter()))
                try:
                    cmd = self.commands.get(timeout=wait)
                except queue.Empty:
                    continue
                if self._apply(cmd) is not None:
                    self._publish(self._final_frame(), force=True)
        except KeyboardInterrupt:
            pass

    def shutdown(self) -> None:
        """Stop the render thread and the server (once)."""
        if self._down:
            return
        self._down = True
        with self._cv:
            self._stopping = True
            self._cv.notify_all()
        if self._thread is not None:
            self._thread.join(timeout=10)
        stop_server(self.server)

    # -- commands (on the simulation's thread) ---------------------------------------------------
    def submit(self, *command: Any) -> None:
        """Queue a GUI command, as the GUI callbacks do: ("pause",), ("play",), ("step",),
        ("speed", factor), ("layer", name, on), ("select", agent_id), ("reset",)."""
        self.commands.put(tuple(command))

    def _drain(self) -> bool:
        """Apply every queued command; True if the view needs a new frame."""
        changed = False
        while True:
            try:
                cmd = self.commands.get_nowait()
            except queue.Empty:
                return changed
            changed |= self._apply(cmd) is not None

    def _apply(self, cmd: tuple) -> str | None:
        """Apply one command; returns "release" (let one tick go), "view" (redraw) or None."""
        op = cmd[0]
        if op in ("pause", "play", "step") and self.closed:
            return None
        if op == "pause":
            self.paused = True
            return "view"
        if op == "play":
            self.paused = False
            return "release"
        if op == "step":
            self.paused = True
            return "release"
        if op == "speed":
            self.speed = float(cmd[1])
            self._anchor(self.last.world.t if hasattr(self, "last") else 0.0)
            return "view"
        if op == "layer" and cmd[1] in self.layers:
            self.layers[cmd[1]] = bool(cmd[2])
            return "view"
        if op == "select":
            self.selected = self.index.get(cmd[1]) if cmd[1] != NO_AGENT else None
            self._last_image = -1e9
            return "view"
        if op == "reset":
            self.trails.clear()
            self.trails.push((self.last.world if hasattr(self, "last") else self.sim.world).positions())
            self._actions.append("home")
            return "view"
        if op == "connected":
            return "view"
        return None

    def _hold_tick(self, step: Any) -> None:
        """Block the tick while paused; Step releases one tick, Play all of them."""
        self._publish(self._frame(step, status="paused"), force=True)
        while self.paused and not self.closed:
            try:
                cmd = self.commands.get(timeout=0.2)
            except queue.Empty:
                continue
            what = self._apply(cmd)
            if what == "release":
                break
            if what == "view":
                self._publish(self._frame(step, status="paused"), force=True)
        self._anchor(step.world.t)

    def _anchor(self, t: float) -> None:
        self._wall0, self._t0 = time.perf_counter(), t

    def _throttle(self, t: float) -> None:
        """Hold the real-time factor: simulated time t is reached no sooner than (t - t0) / speed."""
        target = self._wall0 + (t - self._t0) / self.speed
        while not self.paused:
            delay = target - time.perf_counter()
            if delay <= 0:
                if delay < -0.25:  # the simulation is slower than asked: do not try to catch up
                    self._anchor(t)
                return
            try:
                cmd = self.commands.get(timeout=delay)
            except queue.Empty:
                return
            self._apply(cmd)
            if cmd[0] == "speed":
                return

    # -- frames ------------------------------------------------------------------------------
    def _period(self) -> float:
        """Seconds between frames: 1 / fps with a browser connected; with none, nothing is drawn
        until one connects (its connection is a command that publishes the present step)."""
        return 1.0 / self.opts.fps if self.server.get_clients() else float("inf")

    def _capture_features(self, step: Any) -> None:
        """At the first step, remember which landmark each feature row of an associating agent is
        (truth kept by the framework) to colour landmarks by the agents' global labels."""
        for i, d in enumerate(step.decisions):
            if d is None or "labels" not in d.info:
                continue
            sensor = self.sim.specs[i].params.get("sensor", "camera") if i < len(self.sim.specs) else "camera"
            t = step.truths[i].get(sensor) if i < len(step.truths) else None
            if isinstance(t, dict) and "ids" in t:
                self._feature_ids[i] = np.asarray(t["ids"])

    def _frame(self, step: Any, status: str = "") -> Frame:
        labels = None
        if self._feature_ids:
            lab = {i: d.info["labels"] for i, d in enumerate(step.decisions) if d is not None and "labels" in d.info}
            labels = landmark_labels(len(step.world.landmarks), self._feature_ids, lab)
        readings = {}
        obs = getattr(step, "observations", None)
        if obs is not None and self.selected is not None:
            readings[self.selected] = obs[self.selected].readings
        return Frame(k=step.k, world=step.world, edges=step.graph.edges, delivered=step.links.delivered,
                     dropped=step.links.dropped, info=PerAgent(step.decisions, lambda d: d.info),
                     outbox=PerAgent(step.decisions, lambda d: d.outbox),
                     labels=labels, status=status or ("paused" if self.paused else "running"), readings=readings)

    def _final_frame(self) -> Frame:
        """The last step, its status saying the run has ended (and, when holding, how to leave)."""
        status = f"{self.ended_status}: the run has ended" + (" (Ctrl-C in the terminal closes the view)" if self.holds else "")
        if hasattr(self, "last"):
            return self._frame(self.last, status=status)
        return Frame(k=self._initial.k, world=self._initial.world, edges=self._initial.edges, status=status)

    def _publish(self, frame: Frame, force: bool = False) -> None:
        frame.trails = self.trails.ordered().copy() if self.layers.get("trails", True) else None
        job = (frame, self.selected, dict(self.layers), list(self._actions), self.speed)
        self._actions.clear()
        with self._cv:
            self._job = job
            self._cv.notify()
        self._last_pub = time.perf_counter()
        self.frames_published += 1

    # -- render thread -------------------------------------------------------------------------
    def _render_loop(self) -> None:
        last = -1e9
        while True:
            with self._cv:
                while self._job is None and not self._stopping:
                    self._cv.wait(0.5)
                if self._job is None and self._stopping:
                    return
            # at most fps frames a second, and drawing takes at most `budget` of one core
            period = max(1.0 / self.opts.fps, self._draw_cost / self.opts.budget)
            wait = last + period - time.perf_counter()
            if wait > 0 and not self._stopping:
                time.sleep(min(wait, 0.5))
            with self._cv:
                job, self._job = self._job, None
            if job is None:
                continue
            t0 = time.perf_counter()
            try:
                with self.server.atomic():  # the whole frame, scene and panel, as one update
                    self._draw(*job)
            except Exception as e:  # a drawing bug must not stop the simulation
                if self.error is None:
                    self.error = e
                    import traceback

                    traceback.print_exc()
            last = time.perf_counter()
            self.draw_seconds += last - t0
            self._draw_cost = 0.7 * self._draw_cost + 0.3 * (last - t0)
            self.frames_drawn += 1

    def _draw(self, frame: Frame, selected: int | None, layers: dict[str, bool], actions: list[str], speed: float) -> None:
        sc = self.scene
        for name, on in layers.items():
            sc.set_layer(name, on)
        if "home" in actions:
            sc.home_camera()
        sc.draw(frame, selected)
        p = self.panel
        self._text(p.status, status_text(frame.k, self.sim.scenario.sim.steps, frame.world.t, frame.status, speed))
        if selected is None or frame.info is None:
            self._text(p.info, "")
            self._text(p.messages, "")
            if p.image.visible:
                p.image.visible = False
            return
        gi = frame.world.groups.index(frame.world.group_of(selected))
        self._text(p.info, f"**{self.ids[selected]}** info\n\n" + info_markdown(frame.info[selected], self.phases[gi]))
        self._text(p.messages, "**last messages**\n\n" + messages_markdown(frame.outbox[selected] if frame.outbox else None))
        now = time.perf_counter()
        if now - self._last_image >= 1.0 / self.opts.image_hz or frame.status != "running":
            img = camera_image(sc.rigs, frame, selected)
            if img is None:
                p.image.visible = False
            else:
                p.image.image = img
                p.image.visible = True
            self._last_image = now

    def _text(self, handle: Any, text: str) -> None:
        """Set a markdown element only when its text changes (one message less per frame)."""
        if self._texts.get(id(handle)) != text:
            self._texts[id(handle)] = text
            handle.content = text

