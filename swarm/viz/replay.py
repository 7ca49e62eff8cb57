"""``swarm replay RUN [--view]``: play a run log in the same 3D view as the live run.

The run folder holds everything needed (swarm/runtime/runlog.py): ``config.yaml`` rebuilds the
scenario and its initial world (the landmarks come from the scenario's own seeded stream, so
they are the run's landmarks), each chunk row holds every robot's state after tick k, the graph
edges and the dropped links of tick k, and the agents' ``info``. Messages are not logged, and
neither are delivered links: edges without a drop are drawn as idle ("link up").

The replay owns its playback loop (it is a player, not a simulation): at most ``fps`` frames a
second, GUI commands through a queue like the live viewer, a time slider over the log's rows,
play/pause, single step, speed (real-time factor), reset (back to the first row), layers and the
selected agent's panel. It opens paused on the first row. Without ``--view`` it prints a summary of the log.
"""

from __future__ import annotations

import queue
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from swarm.runtime.runlog import RunData, load_run
from swarm.view_options import LAYERS, ViewOptions
from swarm.viz.cameras import camera_image
from swarm.viz.live import view_options
from swarm.viz.panel import Panel, speed_label
from swarm.viz.panel_text import info_markdown, messages_markdown, number, phase_tables
from swarm.viz.scene import Frame, SceneView
from swarm.viz.server import start_server, stop_server, url


def load_scenario(run: RunData):
    """The run's resolved scenario (config.yaml, read with yaml.safe_load and validated)."""
    import yaml

    from swarm import config

    return config.validate(yaml.safe_load((run.folder / "config.yaml").read_text()))


class Replayer:
    """A run log in the viewer; :meth:`seek` shows one row, :meth:`run` plays until stopped."""

    def __init__(self, folder: str | Path, host: str = "127.0.0.1", port: int = 8080, options: dict[str, Any] | None = None) -> None:
        from swarm.runtime.tick import build_world
        from swarm.sensing.sensors import make_sensor

        self.run_data = run = load_run(folder)
        if "k" not in run.arrays or not len(run["k"]):
            raise FileNotFoundError(f"{folder}: the run log has no complete chunk yet")
        self.sc = sc = load_scenario(run)
        self.opts: ViewOptions = view_options(sc.view, options)
        self.world0 = build_world(sc)
        self.ids = self.world0.ids
        self.k = np.asarray(run["k"])
        self.t = np.asarray(run["t"])
        self.rows = len(self.k)
        self.states = [np.asarray(run[f"state_{g.name}"]) for g in self.world0.groups]
        self.positions = np.concatenate(
            [g.body.position(s.reshape(-1, s.shape[-1])).reshape(len(s), g.count, 3) for g, s in zip(self.world0.groups, self.states)], axis=1)
        self._edges = self._by_k(run.arrays.get("edges"))
        self._dropped = self._by_k(run.arrays.get("dropped"))
        self.info_keys = [key for key in run.arrays if key.startswith("info_")]
        sensors = [{name: make_sensor(name, p) for name, p in g.sensors.items()} for g in sc.agents]
        self.server = start_server(host, port)
        self.commands: queue.Queue[tuple] = queue.Queue()
        self.phases = phase_tables(sc)
        self.scene = SceneView(self.server, sc, self.world0, sensors, self.opts, self.phases)
        self.selected: int | None = self.ids.index(self.opts.select) if self.opts.select in self.ids else 0
        self.panel = Panel(self.server, self.ids, self.commands, self.opts.speed, self.selected,
                           {name: name not in self.opts.hide for name in LAYERS}, replay_rows=self.rows)
        self.server.on_client_connect(lambda client: self.commands.put(("connected",)))
        self.row = 0
        self.playing = False  # a replay opens on its first row; Play starts it
        self.speed = self.opts.speed
        self.frames_drawn = 0
        self.seek(0)

    @property
    def url(self) -> str:
        return url(self.server)

    def _by_k(self, arr: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        a = np.zeros((0, 3), np.int64) if arr is None else np.asarray(arr, np.int64).reshape(-1, 3)
        order = np.argsort(a[:, 0], kind="stable")
        return a[order], a[order, 0]

    def _rows_of(self, table: tuple[np.ndarray, np.ndarray], k: int) -> np.ndarray:
        a, keys = table
        lo, hi = np.searchsorted(keys, k, "left"), np.searchsorted(keys, k, "right")
        return a[lo:hi, 1:]

    # -- one row -------------------------------------------------------------------------------
    def world_at(self, r: int):
        """The world after tick ``k[r]``, as logged (row 0 is the initial state, k = -1)."""
        return replace(self.world0, states=tuple(np.asarray(s[r]) for s in self.states), t=float(self.t[r]), k=int(self.k[r]) + 1)

    def info_at(self, r: int) -> list[dict[str, Any] | None]:
        out: list[dict[str, Any] | None] = [None] * len(self.ids)
        for key in self.info_keys:
            a = self.run_data[key][r]
            for i in range(len(self.ids)):
                v = a[i]
                if np.all(np.isnan(v)):
                    continue
                d = out[i] if out[i] is not None else {}
                d[key[len("info_"):]] = v.item() if np.ndim(v) == 0 else v
                out[i] = d
        return out

    def frame_at(self, r: int, status: str = "") -> Frame:
        k = int(self.k[r])
        lo = max(0, r - self.opts.trail + 1) if self.opts.trail else r + 1
        return Frame(k=k, world=self.world_at(r), edges=self._rows_of(self._edges, k), delivered=(),
                     dropped=self._rows_of(self._dropped, k), info=self.info_at(r), outbox=None,
                     trails=self.positions[lo:r + 1] if self.opts.trail else None,
                     status=status or ("playing" if self.playing else "paused"))

    def seek(self, r: int) -> None:
        """Show row ``r`` (clipped to the log)."""
        self.row = int(np.clip(r, 0, self.rows - 1))
        self.draw()

    def draw(self) -> None:
        fr = self.frame_at(self.row)
        self.scene.draw(fr, self.selected)
        p = self.panel
        p.status.content = (f"**replay** row {self.row + 1} / {self.rows} &nbsp; **step** {fr.k + 1}  \n"
                            f"**t** {number(fr.world.t, '.2f')} s &nbsp; {fr.status} &nbsp; speed {speed_label(self.speed)}")
        if p.time is not None and int(p.time.value) != self.row + 1:
            p.time.value = self.row + 1
        if self.selected is None:
            p.info.content, p.messages.content = "", ""
            p.image.visible = False
        else:
            gi = fr.world.groups.index(fr.world.group_of(self.selected))
            p.info.content = f"**{self.ids[self.selected]}** info\n\n" + info_markdown(fr.info[self.selected], self.phases[gi])
            p.messages.content = "**last messages**\n\n" + messages_markdown(None)
            img = camera_image(self.scene.rigs, fr, self.selected)
            p.image.visible = img is not None
            if img is not None:
                p.image.image = img
        self.frames_drawn += 1

    # -- playback --------------------------------------------------------------------------------
    def apply(self, cmd: tuple) -> bool:
        """Apply one GUI command; True if the view must be redrawn."""
        op = cmd[0]
        if op == "play":
            self.playing = True
            if self.row >= self.rows - 1:
                self.row = 0
            self._anchor()
        elif op == "pause":
            self.playing = False
        elif op == "step":
            self.playing = False
            self.row = min(self.row + 1, self.rows - 1)
        elif op == "reset":
            self.playing = False
            self.row = 0
        elif op == "seek":
            if int(cmd[1]) == self.row:
                return False
            self.row = int(np.clip(cmd[1], 0, self.rows - 1))
            self._anchor()
        elif op == "speed":
            self.speed = float(cmd[1])
            self._anchor()
        elif op == "layer" and cmd[1] in LAYERS:
            self.scene.set_layer(cmd[1], bool(cmd[2]))
        elif op == "select":
            self.selected = self.ids.index(cmd[1]) if cmd[1] in self.ids else None  # NO_AGENT: none
        elif op != "connected":
            return False
        return True

    def _anchor(self) -> None:
        self._wall0, self._t0 = time.perf_counter(), float(self.t[self.row])

    def tick(self) -> None:
        """One frame of the player: commands, then advance while playing, then draw if changed."""
        changed = False
        while True:
            try:
                changed |= self.apply(self.commands.get_nowait())
            except queue.Empty:
                break
        if self.playing:
            if self.speed == 0:
                nxt = self.row + 1
            else:
                target = self._t0 + (time.perf_counter() - self._wall0) * self.speed
                nxt = max(self.row, int(np.searchsorted(self.t, target, "right")) - 1)
            if nxt >= self.rows - 1:
                nxt, self.playing = self.rows - 1, False
            changed |= nxt != self.row
            self.row = nxt
        if changed:
            with self.server.atomic():
                self.draw()

    def run(self, seconds: float | None = None) -> None:
        """Play until Ctrl-C (or for ``seconds``)."""
        self._anchor()
        end = None if seconds is None else time.perf_counter() + seconds
        period = 1.0 / self.opts.fps
        while end is None or time.perf_counter() < end:
            t0 = time.perf_counter()
            self.tick()
            time.sleep(max(0.0, period - (time.perf_counter() - t0)))

    def close(self) -> None:
        stop_server(self.server)


def summary_text(folder: str | Path) -> str:
    """What ``swarm replay RUN`` prints without ``--view``: the log's extent and final poses."""
    from swarm.metrics import METRICS
    from swarm.report import plural, pose_table, summary_table

    run = load_run(folder)
    k = run.arrays.get("k", np.zeros(0))
    t = run.arrays.get("t", np.zeros(0))
    status = (run.summary or {}).get("status", "unfinished")
    lines = [f"{run.meta['name']}: {plural(len(k), 'row')}, steps {int(k[0]) + 1 if len(k) else 0}..{int(k[-1]) + 1 if len(k) else 0}, "
             f"{plural(len(run.meta['ids']), 'agent')}, status {status}"]
    if len(k):
        lines.append(f"\nposes at the last step (t = {float(t[-1]):.2f} s):")
        lines.append(pose_table(run.meta, {g["name"]: run.states(g["name"])[-1] for g in run.meta["groups"]}))
    if run.summary and run.summary.get("metrics"):
        lines.append("")
        lines.append(summary_table(run.summary["metrics"], {n: m.unit for n, m in METRICS.items()}))
    lines.append("(add --view to watch it in the browser)")
    return "\n".join(lines)


def replay(folder: str | Path, host: str = "127.0.0.1", port: int = 8080, view: bool = False) -> int:
    """Entry point of ``swarm replay``; returns the exit code."""
    if not view:
        print(summary_text(folder))
        return 0
    r = Replayer(folder, host=host, port=port)
    print(f"replay view: {r.url}", flush=True)
    try:
        r.run()
    except KeyboardInterrupt:
        return 0
    finally:
        r.close()
    return 0
