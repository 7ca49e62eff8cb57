"""Tick rate of heading_consensus at N = 50 robots with and without the live viewer.

Modes, measured in alternation in the same process, in a shuffled order each round (best of
``--rounds`` each, and per-round ratios, so load from other processes hits all alike):

- ``bare``: no viewer (the baseline);
- ``viewer``: a LiveViewer observer (speed 0: as fast as the simulation goes), no browser;
- ``browser``: the same with Debian's headless chromium connected and rendering (software
  WebGL, so the browser itself takes CPU from the same machine: an upper bound on the cost).

Goal (issue 11): at most 20% slower with the viewer, i.e. rate ratio >= 0.8. Besides wall-clock
steps per second, the table gives steps per CPU-second of this process (all its threads: the
simulation, the viewer's render thread and viser's server): on a machine shared with other
load that ratio is the viewer's own cost, which the wall-clock one cannot separate.

    python benchmarks/bench_viewer.py [--steps 1500] [--rounds 3] [--no-browser]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "swarm" / "viz"))


def scenario(n: int, steps: int):
    from swarm import config

    return config.load("heading_consensus", [f"agents[0].count={n}", f"sim.steps={steps}", "world.bounds=[-12, 12, -12, 12]",
                                             "agents[0].init.random.low=[-8, -8, -3.14]", "agents[0].init.random.high=[8, 8, 3.14]",
                                             "agents[0].init.random.min_separation=0.5", "view.speed=0"])


def timed(mode: str, n: int, steps: int, browser=None) -> tuple[float, dict]:
    """Steps per second of one run of ``steps`` ticks (reset and page load not timed)."""
    from swarm.runtime.tick import Simulation
    from swarm.viz.live import LiveViewer

    sc = scenario(n, steps)
    viewer = LiveViewer(port=8700) if mode != "bare" else None
    sim = Simulation(sc, observers=[viewer] if viewer else [])
    sim.reset()
    if mode == "browser":
        browser.goto(viewer.url)
        end = time.time() + 30
        while not viewer.server.get_clients() and time.time() < end:
            time.sleep(0.05)
        time.sleep(2.0)  # let the page build the scene
    t0, c0 = time.perf_counter(), time.process_time()
    sim.run()
    dt, cpu = time.perf_counter() - t0, time.process_time() - c0
    extra = {"cpu_rate": steps / cpu}
    if mode == "browser":
        browser.goto("about:blank")  # no page left rendering (or reconnecting) during the next runs
    if viewer is not None:
        extra.update(frames=viewer.frames_drawn, fps=viewer.frames_drawn / dt, draw_ms=1e3 * viewer.draw_seconds / max(viewer.frames_drawn, 1))
    return steps / dt, extra


def costs(n: int, reps: int = 5) -> dict[str, float]:
    """CPU seconds (thread time, insensitive to other processes' load) of one bare tick, one
    ``record`` of the viewer (no browser: nothing drawn) and one drawn frame (scene + panel)."""
    from swarm.runtime.tick import Simulation
    from swarm.viz.live import LiveViewer

    sim = Simulation(scenario(n, 10**6))
    sim.reset()
    sim.step()
    best_step = best_rec = best_draw = float("inf")
    v = LiveViewer(port=8700)
    vs = Simulation(scenario(n, 10**6), observers=[v])
    vs.reset()
    r = vs.step()
    for _ in range(reps):
        c = time.thread_time()
        for _ in range(100):
            sim.step()
        best_step = min(best_step, (time.thread_time() - c) / 100)
        c = time.thread_time()
        for _ in range(300):
            v.record(r)
        best_rec = min(best_rec, (time.thread_time() - c) / 300)
        fr = v._frame(r)
        fr.trails = v.trails.ordered().copy()
        job = (fr, 0, dict(v.layers), [], 0.0)
        c = time.thread_time()
        for _ in range(20):
            v._draw(*job)
        best_draw = min(best_draw, (time.thread_time() - c) / 20)
    vs.close("completed")
    sim.close("completed")
    return {"step": best_step, "record": best_rec, "draw": best_draw}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=50)
    ap.add_argument("--steps", type=int, default=1500)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--no-browser", action="store_true")
    a = ap.parse_args()
    c = costs(a.n)
    fps = min(30.0, 0.1 / c["draw"])  # the viewer's budget: drawing takes at most 10% of a core
    print(f"CPU cost (thread time, best of 5), N = {a.n}: tick {1e3 * c['step']:.3f} ms, record {1e3 * c['record']:.4f} ms,"
          f" frame {1e3 * c['draw']:.2f} ms")
    print(f"  frames/s within the 10% budget: {fps:.1f}; predicted tick-rate ratio with a browser connected"
          f" (GIL shared with the render thread): {1.0 / (1.0 + c['record'] / c['step']) * (1.0 - fps * c['draw']):.3f}"
          f"; without a browser: {1.0 / (1.0 + c['record'] / c['step']):.3f}\n", flush=True)
    modes = ["bare", "viewer"]
    browser = None
    if not a.no_browser:
        from browser import Browser, chromium_path

        if chromium_path() is not None:
            browser = Browser()
            modes.append("browser")
        else:
            print("chromium not installed: skipping the browser mode")
    best: dict[str, float] = {}
    best_cpu: dict[str, float] = {}
    extras: dict[str, dict] = {}
    paired: dict[str, list[tuple[float, float]]] = {m: [] for m in modes}
    try:
        timed("bare", a.n, 100)  # warm-up (imports, caches)
        for r in range(a.rounds):
            this: dict[str, tuple[float, float]] = {}
            order = list(modes)
            np.random.default_rng(r).shuffle(order)  # no mode always runs after another
            for m in order:
                rate, extra = timed(m, a.n, a.steps, browser)
                this[m] = (rate, extra["cpu_rate"])
                print(f"round {r}: {m:8s} {rate:8.1f} steps/s, {extra['cpu_rate']:8.1f} steps per CPU-second of this process,"
                      f" {extra.get('fps', 0):.1f} frames/s, {extra.get('draw_ms', 0):.1f} ms/frame", flush=True)
                best_cpu[m] = max(best_cpu.get(m, 0), extra["cpu_rate"])
                if rate > best.get(m, 0):
                    best[m], extras[m] = rate, extra
            for m in modes:
                paired[m].append((this[m][0] / this["bare"][0], this[m][1] / this["bare"][1]))
    finally:
        if browser is not None:
            browser.close()
    print(f"\nheading_consensus, N = {a.n}, {a.steps} steps, best of {a.rounds}")
    print(f"{'mode':10s} {'steps/s':>10s} {'ratio':>7s} {'steps/cpu-s':>12s} {'cpu ratio':>10s} {'frames/s':>9s} {'ms/frame':>9s}")
    for m in modes:
        e = extras.get(m, {})
        print(f"{m:10s} {best[m]:10.1f} {best[m] / best['bare']:7.3f} {best_cpu[m]:12.1f} {best_cpu[m] / best_cpu['bare']:10.3f}"
              f" {e.get('fps', float('nan')):9.1f} {e.get('draw_ms', float('nan')):9.2f}")
    print("\nper-round ratios against the bare run of the same round (median, min..max):")
    for m in modes[1:]:
        w = np.array([p[0] for p in paired[m]])
        c = np.array([p[1] for p in paired[m]])
        print(f"{m:10s} wall {np.median(w):.3f} ({w.min():.3f}..{w.max():.3f})   cpu {np.median(c):.3f} ({c.min():.3f}..{c.max():.3f})")
    print("goal: ratio >= 0.80 with the viewer")


if __name__ == "__main__":
    main()
