"""Run logs: a folder per run, readable with numpy alone, flushed as the run goes.

Layout of a run folder::

    config.yaml        the resolved scenario (validates again unchanged)
    meta.json          agent ids, groups, body kinds, state and action names, dt
    chunks/000000.npz  every ``record.flush_every`` steps, one complete file (written to a
                       temporary name, then renamed: a killed run keeps every complete chunk):
                         k (n,), t (n,), state_<group> (n, count, state_dim),
                         action_<group> (n, count, action_dim), edges (E, 3) rows (k, i, j),
                         dropped (D, 3) and delivered (L, 3) (sender, receiver) links,
                         metric_<name> (n,), info_<key> (n, N, ...) NaN where absent
    events.jsonl       one JSON line per event (agent crashes, warnings, target lost), flushed
    summary.json       written at the end: status, steps, metrics' final/mean/max

``load_run(path)`` concatenates the chunks into a :class:`RunData`.

One folder holds one run. A RunLog refuses to start in a folder that already holds one (any of
the files above): :class:`RunFolderError`, naming the folder. ``overwrite=True`` deletes the
previous run's files first (those files only, and ``plots/`` made from them: anything else in
the folder stays). ``new_run_folder`` makes a fresh, unique folder for a default run.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from swarm.config import dump_yaml


RUN_FILES = ("config.yaml", "meta.json", "events.jsonl", "summary.json", "chunks")
DERIVED = ("plots",)  # made from a run by ``swarm plot``: stale once the run is replaced


class RunFolderError(FileExistsError):
    """The folder already holds a run; writing into it would mix two runs."""


def run_files(folder: str | Path) -> list[str]:
    """Names of the run files already in ``folder`` (empty when it is free for a new run); a
    leftover temporary file (``meta.json.tmp`` of a killed run) counts as its run file."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    names = {p.name for p in folder.iterdir()}
    found = [n for n in RUN_FILES if n in names or f"{n}.tmp" in names]
    if "chunks" in found and (folder / "chunks").is_dir() and not any((folder / "chunks").iterdir()):
        found.remove("chunks")  # an empty chunks/ holds nothing
    return found


def claim_run_folder(folder: str | Path, overwrite: bool = False) -> Path:
    """Make ``folder`` ready for a new run: create it, or check that it holds no run yet.

    Raises :class:`RunFolderError` when it does, unless ``overwrite``: then the previous run's
    files (and its ``plots/``) are deleted, nothing else."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise RunFolderError(f"{folder} is a file, not a folder")
    found = run_files(folder)
    if found and not overwrite:
        raise RunFolderError(f"{folder} already holds a run ({', '.join(found)})")
    if found:
        for name in (*RUN_FILES, *DERIVED):
            for p in (folder / name, folder / f"{name}.tmp"):
                if p.is_dir() and not p.is_symlink():
                    shutil.rmtree(p)
                elif p.exists() or p.is_symlink():
                    p.unlink()
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def new_run_folder(root: str | Path, name: str) -> Path:
    """A new, empty folder ``root/<name>-<YYYYmmdd-HHMMSS>`` (``-2``, ``-3``... when that
    exists), created atomically: two runs started in the same second, even at once in two
    processes, never share a folder."""
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    base = f"{name}-{time.strftime('%Y%m%d-%H%M%S')}"
    n = 1
    while True:
        folder = root / (base if n == 1 else f"{base}-{n}")
        try:
            folder.mkdir()
            return folder
        except FileExistsError:
            n += 1


def _safe_key(key: str) -> str:
    return "".join(c if c.isalnum() or c == "_" else "_" for c in key)


class RunLog:
    """Observer that writes the run folder (see the module docstring). ``start`` raises
    :class:`RunFolderError` when the folder already holds a run, unless ``overwrite``."""

    def __init__(self, folder: Path, every: int = 1, flush_every: int = 50, info: bool = True,
                 overwrite: bool = False) -> None:
        self.folder = Path(folder)
        self.overwrite = overwrite
        self.every = every
        self.flush_every = flush_every
        self.with_info = info
        self.rows: list[dict[str, Any]] = []
        self.chunk = 0
        self.steps = 0
        self.metric_series: dict[str, list[float]] = {}
        self._info_warned: set[str] = set()

    def start(self, sim) -> None:
        claim_run_folder(self.folder, self.overwrite)
        (self.folder / "chunks").mkdir(exist_ok=True)
        sc = sim.scenario
        self.sc = sc
        self.n = len(sim.ids)
        self.groups = [(g.name, g.offset, g.count) for g in sim.world.groups]
        self._write_text("config.yaml", dump_yaml(sc))
        meta = {
            "name": sc.name, "seed": sc.seed, "dt": sc.sim.dt, "steps": sc.sim.steps, "ids": sim.ids,
            "groups": [{"name": g.name, "offset": g.offset, "count": g.count, "body": g.body.kind,
                        "state_dim": g.body.state_dim, "action_names": list(g.body.action_names)}
                       for g in sim.world.groups],
            "metrics": list(sc.metrics), "started": time.time(),
        }
        self._write_text("meta.json", json.dumps(meta, indent=1))
        self.events = open(self.folder / "events.jsonl", "x", buffering=1)  # never into an old one
        # the initial state, as step -1
        self._row(-1, sim.world, sim.graph(), None, sim.actions, None, {})

    def _write_text(self, name: str, text: str) -> None:
        tmp = self.folder / (name + ".tmp")
        tmp.write_text(text)
        os.replace(tmp, self.folder / name)

    def event(self, k: int, agent: str, text: str) -> None:
        self.events.write(json.dumps({"k": k, "agent": agent, "event": text}) + "\n")

    def _row(self, k, world, graph, decisions, actions, links, metrics) -> None:
        row: dict[str, Any] = {"k": k, "t": world.t, "states": [x.copy() for x in world.states],
                               "actions": [np.asarray(a, float) for a in actions], "edges": graph.edges.copy(),
                               "dropped": np.asarray(links.dropped, dtype=np.int64).reshape(-1, 2) if links else np.zeros((0, 2), np.int64),
                               "delivered": np.asarray(links.delivered, dtype=np.int64).reshape(-1, 2) if links else np.zeros((0, 2), np.int64),
                               "metrics": dict(metrics), "info": {}}
        if decisions is not None and self.with_info:
            for i, d in enumerate(decisions):
                if d is None:
                    continue
                for key, val in d.info.items():
                    row["info"].setdefault(key, {})[i] = val
        self.rows.append(row)

    def record(self, r) -> None:
        for agent, text in r.events:
            self.event(r.k, agent, text)
        for name, v in r.metrics.items():
            self.metric_series.setdefault(name, []).append(v)
        self.steps = r.k + 1
        if r.k % self.every == 0:
            self._row(r.k, r.world, r.graph, r.decisions, r.actions, r.links, r.metrics)
        if len(self.rows) >= self.flush_every:
            self.flush()

    def _info_array(self, key: str, per_row: list[dict[int, Any]]) -> np.ndarray | None:
        shape = None
        for d in per_row:
            for v in d.values():
                a = np.asarray(v)
                if a.dtype.kind not in "biuf":
                    return None
                if shape is None:
                    shape = a.shape
                elif a.shape != shape:
                    return None
        if shape is None:
            return None
        out = np.full((len(per_row), self.n) + shape, np.nan)
        for r, d in enumerate(per_row):
            for i, v in d.items():
                out[r, i] = v
        return out

    def flush(self) -> None:
        if not self.rows:
            return
        rows = self.rows
        arrays: dict[str, np.ndarray] = {
            "k": np.array([r["k"] for r in rows], dtype=np.int64),
            "t": np.array([r["t"] for r in rows], dtype=float),
        }
        for gi, (name, off, cnt) in enumerate(self.groups):
            arrays[f"state_{name}"] = np.stack([r["states"][gi] for r in rows])
            arrays[f"action_{name}"] = np.stack([np.stack(r["actions"][off:off + cnt]) for r in rows])
        for key in ("edges", "dropped", "delivered"):
            parts = [np.column_stack([np.full(len(r[key]), r["k"]), r[key]]) for r in rows]
            arrays[key] = np.concatenate(parts).astype(np.int64) if parts else np.zeros((0, 3), np.int64)
        names = sorted({m for r in rows for m in r["metrics"]})
        for m in names:
            arrays[f"metric_{_safe_key(m)}"] = np.array([r["metrics"].get(m, np.nan) for r in rows], dtype=float)
        keys = sorted({key for r in rows for key in r["info"]})
        for key in keys:
            arr = self._info_array(key, [r["info"].get(key, {}) for r in rows])
            if arr is None:
                if key not in self._info_warned:
                    self._info_warned.add(key)
                    self.event(rows[-1]["k"], "", f"info[{key!r}] has varying shapes or is not numeric: not logged")
                continue
            arrays[f"info_{_safe_key(key)}"] = arr
        tmp = self.folder / "chunks" / f"{self.chunk:06d}.tmp.npz"
        np.savez(tmp, **arrays)
        os.replace(tmp, self.folder / "chunks" / f"{self.chunk:06d}.npz")
        self.chunk += 1
        self.rows = []

    def summary(self) -> dict[str, dict[str, float]]:
        out = {}
        for name, series in self.metric_series.items():
            s = np.asarray(series, dtype=float)
            ok = s[np.isfinite(s)]
            stats = (float(ok.mean()), float(ok.min()), float(ok.max())) if len(ok) else (float("nan"),) * 3
            out[name] = {"final": float(s[-1]), "mean": stats[0], "min": stats[1], "max": stats[2]}
        return out

    def verdict(self):
        """The run against its scenario's goal (swarm.verdict), from the metrics so far."""
        from swarm.config import goal_conditions
        from swarm.verdict import judge

        return judge(goal_conditions(self.sc), self.summary())

    def close(self, status: str) -> None:
        if getattr(self, "events", None) is None:
            return
        self.flush()
        summary = {"status": status, "steps": self.steps, "metrics": self.summary(), "goal": self.verdict().to_json()}
        self._write_text("summary.json", json.dumps(summary, indent=1))
        self.events.close()
        self.events = None


@dataclass
class RunData:
    """A loaded run: concatenated arrays by name, plus meta, summary and events."""

    folder: Path
    meta: dict[str, Any]
    arrays: dict[str, np.ndarray]
    events: list[dict[str, Any]] = field(default_factory=list)
    summary: dict[str, Any] | None = None

    def __getitem__(self, key: str) -> np.ndarray:
        return self.arrays[key]

    def states(self, group: str) -> np.ndarray:
        return self.arrays[f"state_{group}"]


def load_run(folder: str | Path) -> RunData:
    """Read a run folder (complete chunks only; a killed run gives what it had flushed)."""
    folder = Path(folder)
    if not (folder / "meta.json").exists():
        raise FileNotFoundError(f"{folder}: not a run folder (no meta.json)")
    meta = json.loads((folder / "meta.json").read_text())
    chunks = sorted(p for p in (folder / "chunks").glob("*.npz") if ".tmp" not in p.name)
    loaded = []
    for p in chunks:
        with np.load(p) as z:
            loaded.append({key: z[key] for key in z.files})
    arrays: dict[str, np.ndarray] = {}
    per_step = {k for c in loaded for k in c if k.startswith(("metric_", "info_"))}
    for key in sorted({k for c in loaded for k in c}):
        parts = []
        for c in loaded:
            if key in c:
                parts.append(c[key])
            elif key in per_step:  # a quantity that first appeared in a later chunk: NaN before
                like = next(x[key] for x in loaded if key in x)
                parts.append(np.full((len(c["k"]),) + like.shape[1:], np.nan))
        arrays[key] = np.concatenate(parts)
    events = []
    ev = folder / "events.jsonl"
    if ev.exists():
        for line in ev.read_text().splitlines():
            try:
                events.append(json.loads(line))
            except json.JSONDecodeError:
                break  # a line cut by a kill
    summary = json.loads((folder / "summary.json").read_text()) if (folder / "summary.json").exists() else None
    return RunData(folder, meta, arrays, events, summary)
