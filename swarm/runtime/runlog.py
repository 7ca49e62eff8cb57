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

``load_run(path)`` concatenates the chunks into a :class:`RunData`. A damaged folder is read as
far as it is intact: the chunks before the first damaged one (truncated, empty, not an .npz, or
with arrays that do not fit meta.json), the events before a damaged line, no summary if
summary.json is damaged; ``RunData.damaged`` names each damaged file in one line (and a
:class:`RunDamagedWarning` says so). ``load_run(path, strict=True)`` and :func:`check_run_folder`
(which also checks config.yaml against meta.json, for ``swarm replay`` and ``swarm plot``) raise
:class:`RunDamaged` at the first damaged file instead.

A log that cannot be written (a full disk, a folder gone or read-only) raises
:class:`RunLogError` (one line naming the file): every complete chunk stays readable, the
temporary file is removed, and ``close`` still writes summary.json with status ``error`` if the
disk takes it.

One folder holds one run. A RunLog refuses to start in a folder that already holds one (any of
the files above): :class:`RunFolderError`, naming the folder. ``overwrite=True`` deletes the
previous run's files first (those files only, and ``plots/`` made from them: anything else in
the folder stays). ``new_run_folder`` makes a fresh, unique folder for a default run.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import msgspec
import numpy as np

from swarm.config import dump_yaml
from swarm.report import plural
from swarm.runtime.events import INFO_NOT_LOGGED


RUN_FILES = ("config.yaml", "meta.json", "events.jsonl", "summary.json", "chunks")
DERIVED = ("plots",)  # made from a run by ``swarm plot``: stale once the run is replaced


class RunFolderError(FileExistsError):
    """The folder already holds a run; writing into it would mix two runs."""


class RunLogError(RuntimeError):
    """A run log file could not be written (disk full, folder removed or read-only); one line."""


class RunDamaged(ValueError):
    """A file of a run folder is damaged or is not what a run writes; one line naming it."""


class RunDamagedWarning(UserWarning):
    """``load_run`` read a damaged folder as far as it is intact (``RunData.damaged`` says where)."""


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
        self._info_shapes: dict[str, tuple[int, ...]] = {}  # fixed for the run: chunks concatenate
        self.events = None

    def start(self, sim) -> None:
        self.failed: str | None = None
        self.wrote_meta = False
        self.last_flushed: int | None = None
        claim_run_folder(self.folder, self.overwrite)
        try:
            (self.folder / "chunks").mkdir(exist_ok=True)
        except OSError as e:
            self._failed("chunks/", e)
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
        self.wrote_meta = True
        try:
            self.events = open(self.folder / "events.jsonl", "x", buffering=1)  # never into an old one
        except OSError as e:
            self._failed("events.jsonl", e)
        # the initial state, as step -1
        self._row(-1, sim.world, sim.graph(), None, sim.actions, None, {})

    def _failed(self, name: str, e: OSError) -> None:
        """Stop writing after a failed write and raise one RunLogError naming the file."""
        last = getattr(self, "last_flushed", None)
        kept = last + 1 if last is not None else 0
        self.failed = (f"run log {self.folder}: cannot write {name}: {e.strerror or e}; the run stopped after "
                       f"{self.steps} steps, its log keeps the first {kept} (complete chunks, readable)")
        events, self.events = getattr(self, "events", None), None
        if events is not None:
            try:
                events.close()
            except OSError:
                pass
        raise RunLogError(self.failed) from None

    def _write_text(self, name: str, text: str) -> None:
        """Write ``name`` whole or not at all: a temporary file, renamed; removed if it fails."""
        tmp = self.folder / (name + ".tmp")
        try:
            tmp.write_text(text)
            os.replace(tmp, self.folder / name)
        except OSError as e:
            _remove(tmp)
            self._failed(name, e)

    def event(self, k: int, agent: str, text: str) -> None:
        if self.events is None:
            return  # the log failed: the error was raised once
        try:
            self.events.write(json.dumps({"k": k, "agent": agent, "event": text}) + "\n")
        except OSError as e:
            self._failed("events.jsonl", e)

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
        if shape is None or self._info_shapes.setdefault(key, shape) != shape:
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
                    self.event(rows[-1]["k"], "", INFO_NOT_LOGGED.text(key=repr(key)))
                continue
            arrays[f"info_{_safe_key(key)}"] = arr
        name = f"{self.chunk:06d}.npz"
        tmp = self.folder / "chunks" / f"{self.chunk:06d}.tmp.npz"
        try:
            np.savez(tmp, **arrays)
            os.replace(tmp, self.folder / "chunks" / name)
        except OSError as e:
            _remove(tmp)
            self._failed(f"chunks/{name}", e)
        self.chunk += 1
        self.last_flushed = int(arrays["k"][-1])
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
        """Flush the last rows and write summary.json. After a failed write (here or earlier)
        the summary says status ``error`` (and the failure), if the disk still takes it; a
        failure here raises RunLogError once the summary was tried."""
        if not getattr(self, "wrote_meta", False) or getattr(self, "closed", False):
            return
        self.closed = True
        error = None
        if self.failed is None:
            try:
                self.flush()
                if self.events is not None:
                    self.events.close()
                    self.events = None
            except RunLogError as e:
                error = e
            except OSError as e:  # the last buffered event line
                self.events = None
                try:
                    self._failed("events.jsonl", e)
                except RunLogError as e2:
                    error = e2
        summary = {"status": status if self.failed is None else "error", "steps": self.steps,
                   "metrics": self.summary(), "goal": self.verdict().to_json()}
        if self.failed is not None:
            summary["error"] = self.failed
        try:
            self._write_text("summary.json", json.dumps(summary, indent=1))
        except RunLogError as e:
            error = error or e
        if error is not None and status != "error":
            raise error


def _remove(path: Path) -> None:
    try:
        path.unlink(missing_ok=True)
    except OSError:
        pass


@dataclass
class RunData:
    """A loaded run: concatenated arrays by name, plus meta, summary and events; ``damaged`` names
    each damaged file that was read only up to its damage (one line each, empty when intact)."""

    folder: Path
    meta: dict[str, Any]
    arrays: dict[str, np.ndarray]
    events: list[dict[str, Any]] = field(default_factory=list)
    summary: dict[str, Any] | None = None
    damaged: list[str] = field(default_factory=list)

    def __getitem__(self, key: str) -> np.ndarray:
        return self.arrays[key]

    def states(self, group: str) -> np.ndarray:
        return self.arrays[f"state_{group}"]


# -- reading -------------------------------------------------------------------------------------
# What readers rely on in meta.json and summary.json (other keys are allowed and kept).

class _MetaGroup(msgspec.Struct):
    name: str
    offset: int
    count: int
    body: str
    state_dim: int
    action_names: list[str]


class _Meta(msgspec.Struct):
    name: str
    ids: list[str]
    groups: list[_MetaGroup]
    dt: float
    metrics: list[str] = []


class _Summary(msgspec.Struct):
    status: str
    steps: int
    metrics: dict[str, dict[str, float | None]] = {}
    goal: dict[str, Any] | None = None


class _Event(msgspec.Struct):
    k: int
    agent: str
    event: str


MAX_JSON_BYTES = 64 * 2**20  # meta.json and summary.json (a run's are a few kB)
CHUNK_NAME = re.compile(r"\d{6,}\.npz")


def _read_json(path: Path, name: str, typ: type) -> Any:
    """A JSON file checked against ``typ``; RunDamaged (one line naming it) if it is not one."""
    if not path.is_file():
        raise RunDamaged(f"{path}: not a regular file")
    size = path.stat().st_size
    if size > MAX_JSON_BYTES:
        raise RunDamaged(f"{path}: {size} bytes, more than a run's {name} can hold ({MAX_JSON_BYTES} bytes)")
    try:
        obj = json.loads(path.read_bytes().decode("utf-8"))
    except UnicodeDecodeError as e:
        raise RunDamaged(f"{path}: not UTF-8 text ({_short(e)})") from None
    except (ValueError, RecursionError) as e:
        raise RunDamaged(f"{path}: not valid JSON ({_short(e)})") from None
    except OSError as e:
        raise RunDamaged(f"{path}: cannot read ({e.strerror or e})") from None
    try:
        msgspec.convert(obj, typ)
    except msgspec.ValidationError as e:
        raise RunDamaged(f"{path}: not a run's {name} ({_short(e)})") from None
    return obj


def _short(e: Exception, limit: int = 120) -> str:
    text = " ".join(str(e).split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _read_meta(folder: Path) -> dict[str, Any]:
    meta = _read_json(folder / "meta.json", "meta.json", _Meta)
    offset = 0
    for g in meta["groups"]:
        if g["offset"] != offset or g["count"] < 0 or g["state_dim"] < 1:
            raise RunDamaged(f"{folder / 'meta.json'}: group {g['name']!r} has offset {g['offset']}, count "
                             f"{g['count']}, state_dim {g['state_dim']}; expected offset {offset}, count >= 0, state_dim >= 1")
        offset += g["count"]
    if offset != len(meta["ids"]):
        raise RunDamaged(f"{folder / 'meta.json'}: its groups hold {offset} agents but it lists {len(meta['ids'])} ids")
    if not meta["dt"] > 0:
        raise RunDamaged(f"{folder / 'meta.json'}: dt is {meta['dt']}, expected > 0")
    return meta


def _chunk_problem(z: dict[str, np.ndarray], meta: dict[str, Any], last_k: int | None,
                   shapes: dict[str, tuple[tuple[int, ...], str]]) -> str | None:
    """What makes a chunk's arrays unusable with meta.json and the chunks before it, or None."""
    k = z.get("k")
    if k is None or k.ndim != 1 or k.dtype.kind not in "iu" or len(k) == 0:
        return "no step numbers k (a non-empty integer vector)"
    if np.any(np.diff(k) <= 0) or (last_k is not None and k[0] <= last_k):
        return "its step numbers k do not follow the chunks before it"
    n, agents = len(k), len(meta["ids"])
    want = {"t": ((n,), "f")}
    for g in meta["groups"]:
        want[f"state_{g['name']}"] = ((n, g["count"], g["state_dim"]), "f")
        want[f"action_{g['name']}"] = ((n, g["count"], len(g["action_names"])), "f")
    for key, (shape, kinds) in want.items():
        a = z.get(key)
        if a is None:
            return f"no array {key}"
        if a.shape != shape or a.dtype.kind not in kinds:
            return f"{key} is {a.dtype} {a.shape}, expected float {shape}"
    for key, a in z.items():
        if key in ("edges", "dropped", "delivered"):
            if a.ndim != 2 or a.shape[1] != 3 or a.dtype.kind not in "iu":
                return f"{key} is {a.dtype} {a.shape}, expected integer (rows, 3)"
        elif key.startswith(("metric_", "info_")):
            lead = (n,) if key.startswith("metric_") else (n, agents)
            if a.shape[:len(lead)] != lead or a.dtype.kind not in "biuf" or (key.startswith("metric_") and a.ndim != 1):
                return f"{key} is {a.dtype} {a.shape}, expected numbers of shape {lead} + ..."
            tail = (a.shape[len(lead):], a.dtype.kind)
            if shapes.setdefault(key, tail) != tail:
                return f"{key} has per-step shape {tail[0]}, the chunks before it {shapes[key][0]}"
    if "edges" not in z:
        return "no array edges"
    return None


def _read_chunks(folder: Path, meta: dict[str, Any], damaged: list[str], strict: bool) -> list[dict[str, np.ndarray]]:
    """The chunks in order, up to the first damaged or missing one."""
    d = folder / "chunks"
    if not d.exists():
        _damage(damaged, strict, f"{d}: missing (a run folder holds a chunks/ folder)")
        return []
    if not d.is_dir():
        _damage(damaged, strict, f"{d}: not a folder (a run's chunks/ holds the .npz chunks)")
        return []
    names = sorted((p.name for p in d.iterdir() if CHUNK_NAME.fullmatch(p.name)), key=lambda n: int(n[:-4]))
    loaded: list[dict[str, np.ndarray]] = []
    shapes: dict[str, tuple[tuple[int, ...], str]] = {}
    last_k = None
    for i, name in enumerate(names):
        path = d / name
        if name != f"{i:06d}.npz":
            _damage(damaged, strict, f"{d / f'{i:06d}.npz'}: missing (chunks from {name} on are not read)")
            break
        try:
            if not path.is_file():
                raise ValueError("not a regular file")
            if path.stat().st_size == 0:
                raise ValueError("empty file")
            with open(path, "rb") as fh:
                if fh.read(4) != b"PK\x03\x04":
                    raise ValueError("not a zip archive")
            with np.load(path) as z:  # allow_pickle stays False: arrays only, never objects
                arrays = {key: z[key] for key in z.files}
        except Exception as e:  # noqa: BLE001 - a truncated or foreign file fails in many ways
            problem = f"not a complete .npz chunk ({type(e).__name__}: {_short(e, 80)})"
        else:
            problem = _chunk_problem(arrays, meta, last_k, shapes)
        if problem is not None:
            rest = f"; the {plural(i, 'chunk')} before it {'is' if i == 1 else 'are'} intact" if i else ""
            _damage(damaged, strict, f"{path}: damaged chunk: {problem}{rest}")
            break
        loaded.append(arrays)
        last_k = int(arrays["k"][-1])
    return loaded


def _read_events(folder: Path, damaged: list[str], strict: bool) -> list[dict[str, Any]]:
    """The events up to the first damaged line; a last line cut by a kill is no damage."""
    path = folder / "events.jsonl"
    if not path.exists():
        return []
    try:
        if not path.is_file():
            raise OSError("not a regular file")
        data = path.read_bytes()
    except OSError as e:
        _damage(damaged, strict, f"{path}: cannot read ({getattr(e, 'strerror', None) or e})")
        return []
    lines = data.split(b"\n")
    events = []
    for n, line in enumerate(lines, start=1):
        if not line:
            continue
        try:
            event = json.loads(line.decode("utf-8"))
            msgspec.convert(event, _Event)
            events.append(event)
        except (ValueError, RecursionError, msgspec.ValidationError) as e:
            if n == len(lines):  # no newline after it: cut by a kill while it was written
                break
            before = f"; the {plural(len(events), 'event')} before it {'is' if len(events) == 1 else 'are'} read" if events else ""
            _damage(damaged, strict, f"{path}:{n}: not an event line ({_short(e, 80)}){before}")
            break
    return events


def _damage(damaged: list[str], strict: bool, line: str) -> None:
    if strict:
        raise RunDamaged(line)
    damaged.append(line)


def load_run(folder: str | Path, strict: bool = False) -> RunData:
    """Read a run folder: complete chunks only (a killed run gives what it had flushed).

    A damaged folder is read as far as it is intact (see the module docstring); ``strict``
    raises :class:`RunDamaged` at the first damaged file instead. meta.json must be intact (it
    says how to read the rest): FileNotFoundError if it is missing, RunDamaged if damaged."""
    folder = Path(folder)
    if not (folder / "meta.json").exists():
        raise FileNotFoundError(f"{folder}: not a run folder (no meta.json)")
    meta = _read_meta(folder)
    damaged: list[str] = []
    loaded = _read_chunks(folder, meta, damaged, strict)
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
    events = _read_events(folder, damaged, strict)
    summary = None
    if (folder / "summary.json").exists():
        try:
            summary = _read_json(folder / "summary.json", "summary.json", _Summary)
        except RunDamaged as e:
            _damage(damaged, strict, str(e))
    if damaged:
        warnings.warn(RunDamagedWarning(f"{folder}: read as far as it is intact; " + "; ".join(damaged)), stacklevel=2)
    return RunData(folder, meta, arrays, events, summary, damaged)


def check_run_folder(folder: str | Path) -> RunData:
    """The run in ``folder`` read strictly, its config.yaml validated and matching meta.json:
    what ``swarm replay`` and ``swarm plot`` need. RunDamaged (one line naming the file) or
    FileNotFoundError (not a run folder) otherwise."""
    from swarm import config

    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder}: not a run folder (no such folder)")
    run = load_run(folder, strict=True)
    path = folder / "config.yaml"
    if not path.exists():
        raise RunDamaged(f"{path}: missing (a run folder holds its resolved scenario)")
    if not path.is_file():
        raise RunDamaged(f"{path}: not a regular file")
    try:
        raw = config.read_yaml(path)
        if not isinstance(raw, dict):
            raise config.ConfigError(f"expected a mapping at the top level, got {type(raw).__name__}")
        sc = config.validate(raw)
    except Exception as e:  # noqa: BLE001 - whatever the file holds, one line naming it
        text = _short(e, 200)
        raise RunDamaged(text if text.startswith(str(path)) else f"{path}: {text}") from None
    ran = [(g.group, g.count, g.body["kind"]) for g in sc.agents]
    logged = [(g["name"], g["count"], g["body"]) for g in run.meta["groups"]]
    if ran != logged:
        raise RunDamaged(f"{path}: its agent groups {ran} are not those of meta.json {logged}")
    return run
