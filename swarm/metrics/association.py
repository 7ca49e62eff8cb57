"""Metrics of the distributed data association (issues 7, 19) and of map merging, from ground
truth; none of them can hide a failure.

Truth: the hidden landmark ids behind each robot's features, ``ctx.truths[i][sensor]['ids']`` at
the step the robots read their features (the first), kept in ``ctx.scratch``. The robots' global
labels come from their decisions (``info['labels']``, one per own feature, -1 while not final).

Pairwise scores over pairs of features of different robots, at every step, on the final labels
(a feature whose label is not final predicts nothing):

* precision = share of same-label pairs that see the same landmark; NaN when no pair is
  predicted (nothing was associated: the summary shows nan, not 1);
* recall = share of same-landmark pairs that got the same label;
* recall against the graph's ceiling = share of the same-landmark pairs that the communication
  graph allowed (the two robots are joined by a path of robots that all see the landmark, each
  consecutive two having been in range at some step of the run: the pairs a perfect matcher
  could associate through the propagation) that got the same label.

Costs: association peers per robot, predicted pairs, propagation rounds, ticks until every robot
is done, and messages and bytes (codec size) of the association messages sent per robot.
"""

from __future__ import annotations

import numpy as np

from swarm.metrics import MetricContext, metric

_KEY = "association"
ROBOT_SHIFT = 20          # agents.multi.association.labels: key = robot << 20 | feature


ASSOCIATING = ("data_association", "map_merging")   # behaviours (alone or as a layer) that label features


def _groups(ctx: MetricContext) -> list:
    """Per agent, its group when it runs the association (alone or as a layer), else None."""
    st = ctx.scratch.setdefault(_KEY + "_groups", {})
    if "groups" not in st:
        st["groups"] = [g if any(g.runs(b) for b in ASSOCIATING) else None for g in ctx.scenario.agents for _ in range(g.count)]
    return st["groups"]


def _infos(ctx: MetricContext) -> list[dict | None]:
    """Per agent, the association's info (its layer's keys when it runs it in a composition);
    None for an agent that does not run it or has no decision."""
    out: list[dict | None] = [None] * len(_groups(ctx))
    for name in ASSOCIATING:
        for i, info in enumerate(ctx.infos(name)):
            if info is not None:
                out[i] = info
    return out


def _state(ctx: MetricContext) -> dict:
    st = ctx.scratch.setdefault(_KEY, {})
    if "ids" not in st:
        ids = []
        for g, t in zip(_groups(ctx), ctx.truths):
            cam = None if g is None else t.get("camera") or next((v for v in t.values() if isinstance(v, dict) and "ids" in v), None)
            ids.append(np.asarray(cam["ids"]) if cam is not None else np.zeros(0, np.int64))
        st["ids"] = ids
    return st


def _labels(ctx: MetricContext) -> list[np.ndarray] | None:
    """Per agent (indexed as the labels' robot numbers), its final labels; empty for an agent that
    does not associate; None while an associating agent has no labels."""
    out = []
    for g, info in zip(_groups(ctx), _infos(ctx)):
        if g is None:
            out.append(np.zeros(0, np.int64))
            continue
        if info is None or "labels" not in info:
            return None
        lab = np.asarray(info["labels"], dtype=float)
        out.append(lab[~np.isnan(lab)].astype(np.int64))
    return out


def cross_pairs(group: np.ndarray, robot: np.ndarray) -> int:
    """Pairs of items of different robots that share a group."""
    if not len(group):
        return 0
    _, n = np.unique(group, return_counts=True)
    _, c = np.unique(np.stack([group, robot], 1), axis=0, return_counts=True)
    return int((n * (n - 1) // 2).sum() - (c * (c - 1) // 2).sum())


def _flat(labels: list[np.ndarray], ids: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(label, truth id, robot) of every feature with a truth id; a feature not final gets a
    label of its own (it predicts nothing)."""
    lab, tid, rob = [], [], []
    for r, (l, t) in enumerate(zip(labels, ids)):
        n = min(len(l), len(t))
        lab.append(l[:n]), tid.append(np.asarray(t[:n], np.int64)), rob.append(np.full(n, r, np.int64))
    lab, tid, rob = np.concatenate(lab), np.concatenate(tid), np.concatenate(rob)
    alone = lab < 0
    lab = lab.copy()
    lab[alone] = -1 - np.flatnonzero(alone)
    return lab, tid, rob


def pair_counts(labels: list[np.ndarray], ids: list[np.ndarray]) -> tuple[int, int, int]:
    """(true positives, predicted pairs, true pairs) of final labels against true ids."""
    if not labels:
        return 0, 0, 0
    lab, tid, rob = _flat(labels, ids)
    both = np.unique(np.stack([lab, tid], 1), axis=0, return_inverse=True)[1].ravel() if len(lab) else lab
    return cross_pairs(both, rob), cross_pairs(lab, rob), cross_pairs(tid, rob)


def pair_scores(labels: list[np.ndarray], ids: list[np.ndarray]) -> tuple[float, float]:
    """Pairwise (precision, recall) of final labels; precision NaN when nothing is predicted."""
    tp, pred, true = pair_counts(labels, ids)
    return (tp / pred if pred else float("nan")), (tp / true if true else float("nan"))


def sighting_ids(ids: list[np.ndarray], n_feats: list[int], edges: set[tuple[int, int]]) -> list[np.ndarray]:
    """Per robot, per feature: an id shared by the features of one landmark whose robots are
    joined by robots that all see it and were in range (``edges``, i < j) at some step."""
    seen: dict[int, list[int]] = {}
    for r, (t, m) in enumerate(zip(ids, n_feats)):
        for x in set(np.asarray(t[:m]).tolist()):
            seen.setdefault(int(x), []).append(r)
    gid: dict[tuple[int, int], int] = {}
    for t, robots in seen.items():
        for g in sighting_groups(robots, edges):
            n = len(gid)
            for r in g:
                gid[(t, r)] = n
    return [np.array([gid[(int(x), r)] for x in np.asarray(t[:m]).tolist()], np.int64) for r, (t, m) in enumerate(zip(ids, n_feats))]


def ceiling_pairs(ids: list[np.ndarray], n_feats: list[int], edges: set[tuple[int, int]]) -> int:
    """Same-landmark feature pairs that the communication graph allowed (:func:`sighting_ids`)."""
    sid = sighting_ids(ids, n_feats, edges)
    return cross_pairs(np.concatenate(sid), np.concatenate([np.full(len(x), r) for r, x in enumerate(sid)]))


def _scores(ctx: MetricContext) -> dict[str, float]:
    st = _state(ctx)
    if st.get("k") == ctx.k:
        return st["scores"]
    edges = st.setdefault("edges", set())
    before = len(edges)
    edges.update(map(tuple, np.asarray(ctx.graph.edges).tolist()))
    labels = _labels(ctx)
    if labels is None:
        sc = dict.fromkeys(("precision", "recall", "ceiling", "pred"), float("nan"))
    else:
        sig = (b"".join(l.tobytes() for l in labels), len(edges))
        if st.get("sig") != sig:
            tp, pred, true = pair_counts(labels, st["ids"])
            if len(edges) != before or "sight" not in st:
                st["sight"] = np.concatenate(sighting_ids(st["ids"], [len(l) for l in labels], edges))
            lab, _, rob = _flat(labels, st["ids"])
            sight = st["sight"]
            ceil = cross_pairs(sight, rob)
            tp_in = cross_pairs(np.unique(np.stack([lab, sight], 1), axis=0, return_inverse=True)[1].ravel(), rob) if len(lab) else 0
            st["sig"], st["last"] = sig, {"precision": tp / pred if pred else float("nan"),
                                          "recall": tp / true if true else float("nan"),
                                          "ceiling": tp_in / ceil if ceil else float("nan"), "pred": float(pred)}
        sc = st["last"]
    st["k"], st["scores"] = ctx.k, sc
    return sc


@metric("assoc_precision", unit="", doc="pairwise precision of the final global labels (NaN when nothing is associated)")
def assoc_precision(ctx: MetricContext) -> float:
    return _scores(ctx)["precision"]


@metric("assoc_recall", unit="", doc="pairwise recall of the final global labels against true landmark ids")
def assoc_recall(ctx: MetricContext) -> float:
    return _scores(ctx)["recall"]


@metric("assoc_recall_graph", unit="", doc="pairwise recall against the pairs the communication graph allowed")
def assoc_recall_graph(ctx: MetricContext) -> float:
    return _scores(ctx)["ceiling"]


@metric("assoc_pairs", unit="", doc="feature pairs of different robots given the same final label")
def assoc_pairs(ctx: MetricContext) -> float:
    return _scores(ctx)["pred"]


def _info(ctx: MetricContext, key: str) -> list[float]:
    return [float(i[key]) for i in _infos(ctx) if i is not None and key in i]


@metric("assoc_done", unit="", doc="share of robots whose association protocol is done")
def assoc_done(ctx: MetricContext) -> float:
    vals = _info(ctx, "done")
    return float(np.mean(vals)) if vals else float("nan")


@metric("assoc_ticks_to_done", unit="steps", doc="steps until every robot was done (since the last withdrawal; NaN until then)")
def assoc_ticks_to_done(ctx: MetricContext) -> float:
    st = ctx.scratch.setdefault(_KEY + "_done", {})
    vals = _info(ctx, "done")
    if not vals or min(vals) < 1:
        st.pop("at", None)
        return float("nan")
    st.setdefault("at", ctx.k + 1)
    return float(st["at"])


@metric("assoc_peers", unit="", doc="association neighbours per robot (descriptors exchanged both ways), mean")
def assoc_peers(ctx: MetricContext) -> float:
    vals = _info(ctx, "peers")
    return float(np.mean(vals)) if vals else float("nan")


@metric("assoc_rounds", unit="", doc="propagation rounds (ticks at which a robot's rows grew), largest over the robots")
def assoc_rounds(ctx: MetricContext) -> float:
    vals = _info(ctx, "round")
    return float(max(vals)) if vals else float("nan")


def _traffic(ctx: MetricContext) -> tuple[float, float]:
    """(messages, bytes) of association messages sent so far, mean per robot."""
    from agents.multi.association.messages import AssocFeatures, AssocStatus, AssocUpdate
    from swarm.metrics.traffic import sent_traffic

    return sent_traffic(ctx, _KEY + "_traffic", _groups(ctx), (AssocFeatures, AssocStatus, AssocUpdate))


@metric("assoc_msgs", unit="", doc="association messages sent per robot since the start, mean")
def assoc_msgs(ctx: MetricContext) -> float:
    return _traffic(ctx)[0]


@metric("assoc_kB", unit="kB", doc="association bytes (codec size) sent per robot since the start, mean")
def assoc_kB(ctx: MetricContext) -> float:
    return _traffic(ctx)[1] / 1e3


@metric("assoc_consistent", unit="", doc="1 when the final labels are consistent: no label holds two features of one robot, and "
        "the feature a label is named after carries it; NaN while no label is final")
def assoc_consistent(ctx: MetricContext) -> float:
    labels = _labels(ctx)
    if labels is None or not any(np.any(l >= 0) for l in labels):
        return float("nan")
    for lab in labels:
        fin = lab[lab >= 0]
        if len(np.unique(fin)) != len(fin):
            return 0.0
    for lab in labels:
        for l in np.unique(lab[lab >= 0]).tolist():
            r, f = l >> ROBOT_SHIFT, l & ((1 << ROBOT_SHIFT) - 1)
            if r < len(labels) and f < len(labels[r]) and 0 <= labels[r][f] != l:
                return 0.0
    return 1.0


# ---------------------------------------------------------------------------------- map merging

def _anchor(ctx: MetricContext) -> int:
    return int(ctx.scenario.agents[0].params.get("anchor", 0))


def _planar_poses(ctx: MetricContext) -> np.ndarray:
    return np.concatenate([x[:, :3] for x in ctx.world.states])


def true_in_anchor(ctx: MetricContext) -> tuple[np.ndarray, np.ndarray]:
    """(poses (N, 3) of the robots, rotation/translation function for points) in the anchor's
    body frame, from ground truth."""
    P = _planar_poses(ctx)
    a = P[_anchor(ctx)]
    c, s = np.cos(a[2]), np.sin(a[2])
    Rt = np.array([[c, s], [-s, c]])
    xy = (P[:, :2] - a[:2]) @ Rt.T
    th = np.pi - np.mod(np.pi - (P[:, 2] - a[2]), 2 * np.pi)
    return np.column_stack([xy, th]), Rt


@metric("mm_pose_error", unit="m", doc="mean position error of the robots' estimates in the common (anchor) frame")
def mm_pose_error(ctx: MetricContext) -> float:
    truth, _ = true_in_anchor(ctx)
    errs = [np.linalg.norm(np.asarray(d.info["mm_pose"])[:2] - truth[i, :2])
            for i, d in enumerate(ctx.decisions) if d is not None and d.info.get("mm_informed")]
    return float(np.mean(errs)) if errs else float("nan")


@metric("mm_map_error", unit="m", doc="median over the landmarks two or more robots mapped and could merge of the error of the "
        "anchor's merged entry; one not held as one merged entry (missing or split) counts as an infinite error")
def mm_map_error(ctx: MetricContext) -> float:
    e = _map_scores(ctx)["per_landmark"]
    return float(np.median(e)) if len(e) else float("nan")


@metric("mm_map_error_mean", unit="m", doc="mean error of the anchor's merged entries (wrong associations weigh in)")
def mm_map_error_mean(ctx: MetricContext) -> float:
    e = _map_scores(ctx)["entries"]
    return float(np.mean(e)) if len(e) else float("nan")


@metric("mm_unmerged", unit="", doc="share of the landmarks that two or more robots mapped and could merge that the anchor's map "
        "does not hold as one merged entry")
def mm_unmerged(ctx: MetricContext) -> float:
    return _map_scores(ctx)["unmerged"]


def _map_scores(ctx: MetricContext) -> dict:
    st = ctx.scratch.setdefault("map_merging", {})
    if st.get("k") != ctx.k:
        st.setdefault("edges", set()).update(map(tuple, np.asarray(ctx.graph.edges).tolist()))
        st["k"], st["scores"] = ctx.k, _map_scores_now(ctx, st)
    return st["scores"]


def sighting_groups(robots: list[int], edges: set[tuple[int, int]]) -> list[list[int]]:
    """The robots seeing one landmark, grouped by paths of such robots that were in range
    (``edges``, i < j): each group could merge its observations through the association."""
    parent = {r: r for r in robots}

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for a in range(len(robots)):
        for b in range(a + 1, len(robots)):
            if (min(robots[a], robots[b]), max(robots[a], robots[b])) in edges:
                parent[find(robots[a])] = find(robots[b])
    groups: dict[int, list[int]] = {}
    for r in robots:
        groups.setdefault(find(r), []).append(r)
    return list(groups.values())


def _map_scores_now(ctx: MetricContext, st: dict) -> dict:
    """Per landmark and group of two or more robots that could merge it (:func:`sighting_groups`):
    merged when the group's observations all carry one final label that the anchor's map holds.
    Errors in the anchor frame, from ground truth."""
    empty = {"per_landmark": np.zeros(0), "entries": np.zeros(0), "unmerged": float("nan")}
    if "ids" not in st:
        st["ids"] = [np.asarray(t["stereo"]["left"]["ids"]) if "stereo" in t else np.zeros(0, np.int64) for t in ctx.truths]
    obs: dict[int, dict[int, set[int]]] = {}         # landmark -> robot -> labels
    votes: dict[int, dict[int, int]] = {}            # label -> landmark -> count
    for i, d in enumerate(ctx.decisions):
        if d is None or "mm_left_idx" not in d.info:
            return empty
        lab, idx = np.asarray(d.info["labels"]), np.asarray(d.info["mm_left_idx"])
        ok = ~np.isnan(idx)
        for l, f in zip(lab[ok].tolist(), idx[ok].astype(np.int64).tolist()):
            t = int(st["ids"][i][f])
            l = int(l) if np.isfinite(l) else -1
            obs.setdefault(t, {}).setdefault(i, set()).add(l)
            if l >= 0:
                votes.setdefault(l, {})[t] = votes.setdefault(l, {}).get(t, 0) + 1
    if not obs:
        return empty
    d = ctx.decisions[_anchor(ctx)]
    mlab, mpts = np.asarray(d.info["mm_map_label"]), np.asarray(d.info["mm_map"])
    ok = ~np.isnan(mlab)
    held = {int(l): p for l, p in zip(mlab[ok].astype(np.int64).tolist(), mpts[ok])}
    _, Rt = true_in_anchor(ctx)
    a = _planar_poses(ctx)[_anchor(ctx)]
    lm = ctx.world.landmarks.points

    def err(t: int, p: np.ndarray) -> float:
        q = lm[t]
        return float(np.linalg.norm(p - np.concatenate([(q[:2] - a[:2]) @ Rt.T, [q[2]]])))

    per, shared, split = [], 0, 0
    for t, by_robot in obs.items():
        for g in sighting_groups(sorted(by_robot), st["edges"]):
            labs = set().union(*(by_robot[r] for r in g))
            l = next(iter(labs))
            merged = len(labs) == 1 and l >= 0 and l in held
            if len(g) > 1:
                per.append(err(t, held[l]) if merged else float("inf"))
                shared += 1
                split += not merged
    entries = [err(max(votes[l].items(), key=lambda kv: (kv[1], -kv[0]))[0], p) for l, p in held.items() if l in votes]
    return {"per_landmark": np.asarray(per), "entries": np.asarray(entries),
            "unmerged": split / shared if shared else float("nan")}


# ------------------------------------------------------------- OpenCV features on rendered images

def _keypoint_points(ctx: MetricContext) -> list[np.ndarray] | None:
    """World points (m_i, 3) behind each robot's OpenCV keypoints (info['uv']), from the rendered
    depth at the capture step (NaN where the ray hits nothing)."""
    from swarm.sensing.render import render_depth
    from swarm.sensing.scene import scene_of

    pts = []
    for i, (g, info) in enumerate(zip(_groups(ctx), _infos(ctx))):
        if g is None:
            pts.append(np.zeros((0, 3)))
            continue
        if info is None or "uv" not in info:
            return None
        uv = np.asarray(info["uv"])
        uv = uv[~np.isnan(uv[:, 0])]
        params = g.params_of("data_association") if g.runs("data_association") else g.params
        cam = g.sensors[params.get("sensor", "camera")]
        K = np.array([[cam["fx"], cam["skew"], cam["u0"]], [0, cam["fy"], cam["v0"]], [0, 0, 1.0]])
        T = ctx.truths[i]["camera"]["T_world_camera"]
        z = render_depth(K, (cam["width"], cam["height"]), T, scene_of(ctx.world))
        px = np.clip(np.round(uv).astype(int), 0, [cam["width"] - 1, cam["height"] - 1])
        depth = z[px[:, 1], px[:, 0]]
        ray = np.linalg.solve(K, np.column_stack([uv, np.ones(len(uv))]).T).T
        pc = ray * depth[:, None]
        with np.errstate(invalid="ignore"):  # NaN depth (the ray hits nothing) stays NaN
            pts.append(pc @ T[:3, :3].T + T[:3, 3])
    return pts


def _scores_3d(ctx: MetricContext, tol: float = 0.05) -> tuple[float, float]:
    """(precision, recall) of the final labels, a true pair being two keypoints of different
    robots on the same 3D point (within ``tol``); precision NaN when nothing is predicted."""
    st = ctx.scratch.setdefault("association_3d", {})
    if "true" not in st:
        pts = _keypoint_points(ctx)
        if pts is None:
            return float("nan"), float("nan")
        from scipy.spatial import cKDTree

        P = np.concatenate(pts)
        rob = np.concatenate([np.full(len(p), i) for i, p in enumerate(pts)])
        ok = np.isfinite(P).all(1)
        st["n"], st["rob"] = [len(p) for p in pts], rob
        st["true"] = {(a, b) for a, b in cKDTree(np.where(ok[:, None], P, 1e9)).query_pairs(tol) if rob[a] != rob[b]}
    if st.get("k") == ctx.k:
        return st["scores"]
    labels = _labels(ctx)
    if labels is None:
        return float("nan"), float("nan")
    sig = b"".join(l.tobytes() for l in labels)
    if st.get("sig") == sig:  # the labels of the last step: the same scores
        st["k"] = ctx.k
        return st["scores"]
    st["sig"] = sig
    lab = np.concatenate([l[:n] for l, n in zip(labels, st["n"])])
    rob = st["rob"]
    pred = set()
    for l in np.unique(lab[lab >= 0]):
        idx = np.flatnonzero(lab == l)
        pred.update((a, b) for x, a in enumerate(idx.tolist()) for b in idx[x + 1:].tolist() if rob[a] != rob[b])
    tp = len(pred & st["true"])
    st["k"], st["scores"] = ctx.k, (tp / len(pred) if pred else float("nan"), tp / len(st["true"]) if st["true"] else float("nan"))
    return st["scores"]


@metric("assoc_precision_3d", unit="", doc="OpenCV features: pairwise precision of the final labels, a true pair = keypoints on "
        "the same 3D point (5 cm); NaN when nothing is associated")
def assoc_precision_3d(ctx: MetricContext) -> float:
    return _scores_3d(ctx)[0]


@metric("assoc_recall_3d", unit="", doc="OpenCV features: pairwise recall of the final labels, a true pair = keypoints on the "
        "same 3D point (5 cm)")
def assoc_recall_3d(ctx: MetricContext) -> float:
    return _scores_3d(ctx)[1]
