"""The viewer's GUI panel (viser): status line, playback, layers and the selected agent.

Every callback only puts a command on the owner's queue (live.py, replay.py); nothing else runs
on viser's threads. Commands: ("play",), ("pause",), ("step",), ("reset",), ("speed", factor),
("layer", name, on), ("select", agent id or "(none)"), ("seek", row) in a replay.

The speed control is a list of real-time factors whose entries read as the status line does
("0.5x", "1x", ..., "max"), so the control and the status always show the same words.
"""

from __future__ import annotations

import queue
from typing import Any, Sequence

import numpy as np

from swarm.view_options import LAYERS

SPEEDS: tuple[float, ...] = (0.1, 0.25, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 0.0)  # 0: as fast as it goes
NO_AGENT = "(none)"


def speed_label(s: float) -> str:
    """A real-time factor as the panel writes it: ``max`` for 0 (as fast as it goes), else ``2x``."""
    return "max" if s == 0 else f"{s:g}x"


def speed_choices(speed: float) -> list[float]:
    """The factors the speed control offers: :data:`SPEEDS`, with ``speed`` among them."""
    finite = sorted(set(SPEEDS[:-1]) | ({float(speed)} if speed else set()))
    return finite + [0.0]


class Panel:
    """The GUI of one viewer; see the module docstring."""

    def __init__(self, server: Any, ids: Sequence[str], commands: "queue.Queue[tuple]", speed: float, selected: int | None,
                 layers: dict[str, bool] | None = None, replay_rows: int | None = None) -> None:
        gui = server.gui
        put = commands.put
        shown = {name: True for name in LAYERS} if layers is None else layers
        self.status = gui.add_markdown("**step** 0")
        with gui.add_folder("Playback"):
            self.play = gui.add_button("Play")
            self.pause = gui.add_button("Pause")
            self.step = gui.add_button("Step")
            self.reset = gui.add_button("Reset" if replay_rows is not None else "Reset view")
            choices = speed_choices(speed)
            self.speeds = {speed_label(s): s for s in choices}
            self.speed = gui.add_dropdown("speed", tuple(self.speeds), initial_value=speed_label(speed),
                                          hint="real-time factor (max: as fast as the simulation goes)")
            self.time = None
            if replay_rows is not None:
                self.time = gui.add_slider("row", 1, max(replay_rows, 1), 1, 1, hint="row of the run log (1: the initial state)")
                # the replay moves the slider itself: only a browser's moves are commands
                self.time.on_update(lambda e: e.client is not None and put(("seek", int(e.target.value) - 1)))
        self.play.on_click(lambda e: put(("play",)))
        self.pause.on_click(lambda e: put(("pause",)))
        self.step.on_click(lambda e: put(("step",)))
        self.reset.on_click(lambda e: put(("reset",)))
        self.speed.on_update(lambda e: put(("speed", self.speeds[e.target.value])))
        with gui.add_folder("Layers"):
            self.layers = {}
            for name, label in LAYERS.items():
                cb = gui.add_checkbox(label, bool(shown.get(name, True)))
                cb.on_update(lambda e, n=name: put(("layer", n, bool(e.target.value))))
                self.layers[name] = cb
        with gui.add_folder("Agent"):
            opts = [NO_AGENT] + list(ids)
            self.agent = gui.add_dropdown("agent", opts, initial_value=ids[selected] if selected is not None else NO_AGENT)
            self.agent.on_update(lambda e: put(("select", e.target.value)))
            self.image = gui.add_image(np.full((120, 160, 3), 245, np.uint8), label="camera", visible=False)
            self.info = gui.add_markdown("")
            self.messages = gui.add_markdown("")

