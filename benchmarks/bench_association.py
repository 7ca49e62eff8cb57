"""Benchmark of the distributed data association (issues 7, 19); prints markdown tables (a full
run also writes them to benchmarks/out/association_tables.md; figure:
benchmarks/out/association_matcher_tradeoff.png).

    python benchmarks/bench_association.py                    # every table
    python benchmarks/bench_association.py --quick            # smaller instances, fewer settings
    python benchmarks/bench_association.py --only cost,matcher

Tables (``--only`` names):

quality    precision / recall on random instances before resolution (``none``) and after trees /
           maximum error cut, at several spurious-link rates; link level and pairwise; good
           links lost by each resolution.
cost       ticks until every robot is done and propagation rounds against the graph diameters,
           latency and loss; messages and bytes per robot (codec size); done withdrawals; labels
           equal to the centralised oracle's on every communication edge.
switching  robots circling (links appear and disappear during the protocol): pairs ever in
           range, pairs established (descriptors crossed both ways), ticks, labels equal to the
           oracle's on the pairs established.
central    messages and bytes per robot and time against N, distributed against the centralised
           baseline (every descriptor routed over shortest paths to one robot running the
           oracle); times are ratios measured in the same run.
scenarios  final metrics of data_association, data_association_images and map_merging at
           latency 0 / 1 / 2 and loss 0.3.
matcher    the nominal data_association scenario: where its false pairs come from (spurious
           links just under the gate that cause no conflict survive every resolution), and the
           precision / recall of the matcher settings (gate ``max_dist``, ratio test ``ratio``)
           over the scenario's seeds 3, 4, 5.
mapping    map merging: common-frame and merged-map errors after k iterations.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import networkx as nx
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "agents" / "multi" / "association"))

from agents.multi.association import oracle  # noqa: E402
from agents.multi.association.node import NodeConfig  # noqa: E402
from agents.multi.association.offline import (  # noqa: E402
    circling_graphs, distributed_labels, distributed_links, random_instance, run_offline)
from assoc_helpers import agreed_pairs, check_against_oracle  # noqa: E402

OUT: list[str] = []


def emit(line: str = "") -> None:
    print(line, flush=True)
    OUT.append(line)


def edges_of(g) -> list[tuple[int, int]]:
    return sorted(map(tuple, g.edges.tolist()))


def matches_oracle(inst, cfg: NodeConfig, run, pairs) -> str:
    try:
        check_against_oracle(inst, cfg, run, pairs)
        return "yes"
    except AssertionError as e:
        return f"NO ({str(e).splitlines()[0][:60]})"


def assoc_diameter(inst, cfg: NodeConfig, pairs) -> int:
    g = oracle.association_graph(inst.desc, pairs, cfg.max_dist, cfg.ratio)
    return max((nx.diameter(g.subgraph(c)) for c in nx.connected_components(g) if len(c) > 1), default=0)


def table_quality(n: int, m: int, seeds: int) -> None:
    emit(f"\n### Quality: precision / recall ({n} robots x {m} features, {seeds} seeds, noise 0.1, latency 0)\n")
    emit("| gate | spurious links | resolution | link P | link R | pair P | pair R | good links lost | bad links cut |")
    emit("|---|---|---|---|---|---|---|---|---|")
    for gate in (0.8, 1.1, 1.3, 1.45):
        for res in ("none", "trees", "max_error_cut"):
            acc = np.zeros(7)
            for s in range(seeds):
                inst = random_instance(np.random.default_rng(1000 + s), n, m, noise=0.1)
                cfg = NodeConfig(max_dist=gate, resolution=res)
                run = run_offline(inst, cfg, wire=False)
                check_against_oracle(inst, cfg, run)
                allv, kept, _ = distributed_links(run.nodes)
                truth = inst.truth()
                spur = sum(truth[a] != truth[b] for a, b in allv) / max(1, len(allv))
                lp, lr, _ = oracle.link_precision_recall(kept, truth, inst.possible_links())
                pp, pr = oracle.precision_recall(distributed_labels(run.nodes), truth)
                lost = sum(truth[a] == truth[b] for a, b in allv - kept)
                cut = sum(truth[a] != truth[b] for a, b in allv - kept)
                acc += [spur, lp, lr, pp, pr, lost, cut]
            a = acc / seeds
            emit(f"| {gate} | {a[0]:.1%} | {res} | {a[1]:.3f} | {a[2]:.3f} | {a[3]:.3f} | {a[4]:.3f} | {a[5]:.1f} | {a[6]:.1f} |")


def table_cost(sizes: list[int], latencies: list[int], losses: list[float], m: int) -> None:
    emit(f"\n### Cost: ticks to done against diameter, latency and loss ({m} features per robot, gate 1.1, max_error_cut, "
         "fixed graph, codec bytes)\n")
    emit("ticks: until every robot is done; rounds: largest number of ticks at which a robot's rows grew "
         "(propagation rounds); per robot: mean messages and kB sent until the run is quiet.\n")
    emit("| N | comm diam. | assoc. diam. | latency | loss | ticks to done | ticks / (1 + latency) | rounds | msgs/robot | "
         "kB/robot | withdrawals | labels == oracle |")
    emit("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for n in sizes:
        inst = random_instance(np.random.default_rng(7 + n), n, m, noise=0.1)
        cfg = NodeConfig(max_dist=1.1, resolution="max_error_cut")
        pairs = edges_of(inst.graph())
        ad = assoc_diameter(inst, cfg, pairs)
        for lat in latencies:
            for loss in losses:
                run = run_offline(inst, cfg, loss=loss, latency=lat, seed=1, max_ticks=4000)
                t = int(run.done_ticks.max())
                rounds = max(nd.progress.rounds for nd in run.nodes)
                wd = sum(nd.progress.withdrawn for nd in run.nodes)
                emit(f"| {n} | {int(inst.graph().diameter())} | {ad} | {lat} | {loss} | {t} | {t / (1 + lat):.1f} | {rounds} | "
                     f"{run.messages.mean():.0f} | {run.bytes.mean() / 1e3:.1f} | {wd} | {matches_oracle(inst, cfg, run, pairs)} |")


def table_switching(sizes: list[int], settings: list[tuple[int, float]]) -> None:
    emit("\n### Switching graph: robots circling (radius 0.5, one turn per 60 ticks), 25 features, gate 1.1\n")
    emit("| N | latency | loss | pairs at tick 0 | pairs ever in range | pairs established | ticks to done | withdrawals | "
         "kB/robot | labels == oracle (pairs established) | recall - oracle recall (pairs ever in range) |")
    emit("|---|---|---|---|---|---|---|---|---|---|---|")
    for n in sizes:
        for lat, loss in settings:
            rng = np.random.default_rng(7 + n)
            inst = random_instance(rng, n, 25, noise=0.1)
            graph_at = circling_graphs(inst, rng, 0.5, 60)
            cfg = NodeConfig(max_dist=1.1, resolution="max_error_cut")
            run = run_offline(inst, cfg, loss=loss, latency=lat, seed=3, max_ticks=4000, graph_at=graph_at, min_ticks=60)
            ever = set()
            for k in range(60):
                ever |= set(edges_of(graph_at(k)))
            pairs = run.exchanged_pairs()
            ok = matches_oracle(inst, cfg, run, pairs) if agreed_pairs(run) == pairs else "NO (pairs)"
            wd = sum(nd.progress.withdrawn for nd in run.nodes)
            o = oracle.solve(oracle.association_graph(inst.desc, sorted(ever), cfg.max_dist), cfg.resolution)
            dr = oracle.precision_recall(distributed_labels(run.nodes), inst.truth())[1] - oracle.precision_recall(o.labels, inst.truth())[1]
            emit(f"| {n} | {lat} | {loss} | {len(edges_of(graph_at(0)))} | {len(ever)} | {len(pairs)} | {int(run.done_ticks.max())} | "
                 f"{wd} | {run.bytes.mean() / 1e3:.1f} | {ok} | {dr:+.4f} |")


def centralised_cost(inst, cfg: NodeConfig) -> tuple[float, float, float]:
    """(bytes per robot, messages per robot, seconds) of routing every robot's descriptors to the
    graph's centre over shortest paths and solving there with the oracle (labels sent back)."""
    from agents.multi.association.messages import AssocFeatures
    from comms.messages import encode

    g = inst.graph().to_networkx()
    centre = nx.center(g)[0]
    hops = nx.single_source_shortest_path_length(g, centre)
    size = [len(encode(AssocFeatures(robot=i, tick=0, desc=d))) for i, d in enumerate(inst.desc)]
    total_bytes = sum(size[i] * hops[i] for i in range(inst.n)) + sum(8 * len(inst.desc[i]) * hops[i] for i in range(inst.n))
    total_msgs = 2 * sum(hops[i] for i in range(inst.n))
    t0 = time.perf_counter()
    oracle.solve(oracle.association_graph(inst.desc, edges_of(inst.graph()), cfg.max_dist), cfg.resolution)
    return total_bytes / inst.n, total_msgs / inst.n, time.perf_counter() - t0


def table_central(sizes: list[int], m: int) -> None:
    emit(f"\n### Distributed against centralised ({m} features, gate 1.1, max_error_cut, latency 0, no loss)\n")
    emit("| N | ticks | msgs/robot | kB/robot | max kB/robot | central msgs/robot | central kB/robot | time distributed / centralised |")
    emit("|---|---|---|---|---|---|---|---|")
    for n in sizes:
        inst = random_instance(np.random.default_rng(20 + n), n, m, noise=0.1)
        cfg = NodeConfig(max_dist=1.1, resolution="max_error_cut")
        t0 = time.perf_counter()
        run = run_offline(inst, cfg, wire=True)
        t_dist = time.perf_counter() - t0
        cb, cm, t_c = centralised_cost(inst, cfg)
        emit(f"| {n} | {run.ticks} | {run.messages.mean():.1f} | {run.bytes.mean() / 1e3:.1f} | {run.bytes.max() / 1e3:.1f} | "
             f"{cm:.1f} | {cb / 1e3:.1f} | {t_dist / t_c:.0f} |")


def run_scenario(name: str, overrides: list[str]) -> tuple[dict, list]:
    from swarm.config import load
    from swarm.runtime.tick import Simulation

    sc = load(name, overrides)
    sim = Simulation(sc)
    sim.reset()
    try:
        for _ in range(sc.sim.steps):
            r = sim.step()
        nodes = [b.node for b in sim.executor.behaviours]
    finally:
        sim.close()
    return r.metrics, nodes


def table_scenarios(names: list[str]) -> None:
    emit("\n### Shipped scenarios under latency and loss (final values, `swarm run NAME --set ...`)\n")
    for name in names:
        rows = []
        for o in ([], ["comms.latency=1"], ["comms.latency=2"], ["comms.loss=0.3"]):
            m, _ = run_scenario(name, o)
            rows.append((" ".join(o) or "nominal", m))
        keys = list(rows[0][1])
        emit(f"\n{name}\n")
        emit("| setting | " + " | ".join(keys) + " |")
        emit("|---|" + "---|" * len(keys))
        for label, m in rows:
            emit(f"| {label} | " + " | ".join(f"{m[k]:.4g}" for k in keys) + " |")


def table_matcher(quick: bool) -> None:
    from agents.multi.association.labels import make_keys

    emit("\n### The nominal data_association scenario: where the false pairs come from\n")
    _, nodes = run_scenario("data_association", [])
    from swarm.config import load
    from swarm.runtime.tick import Simulation

    sim = Simulation(load("data_association", ["sim.steps=1"]))
    sim.reset()
    r = sim.step()
    sim.close()
    truth = {}
    for i, t in enumerate(r.truths):
        ids = np.asarray(t["camera"]["ids"])[: len(nodes[i].keys)]
        truth.update(zip(make_keys(i, len(ids)).tolist(), ids.tolist()))
    allv, kept, err = distributed_links(nodes)
    good = [e for e in allv if truth[e[0]] == truth[e[1]]]
    bad = [e for e in allv if truth[e[0]] != truth[e[1]]]
    eg, eb = np.array([err[e] for e in good]), np.array([err[e] for e in bad])
    labels = distributed_labels(nodes)
    tp, pred, true = oracle.pair_counts(labels, truth)
    emit("| links | good | spurious | spurious kept | good cut | good-link error median / p90 / max | spurious error min / median | "
         "true pairs predicted | false pairs | precision |")
    emit("|---|---|---|---|---|---|---|---|---|---|")
    emit(f"| {len(allv)} | {len(good)} | {len(bad)} | {sum(e in kept for e in bad)} | {sum(e not in kept for e in good)} | "
         f"{np.median(eg):.2f} / {np.percentile(eg, 90):.2f} / {eg.max():.2f} | {eb.min():.2f} / {np.median(eb):.2f} | {tp} | "
         f"{pred - tp} | {tp / pred:.3f} |")
    emit("\nGood links join two noisy copies of one descriptor (32 dimensions, noise 0.1: distance about "
         "0.1 * sqrt(64) = 0.8); a spurious link is a mutual nearest neighbour between features of two landmarks "
         "when the neighbour does not see the right one, at 0.92-1.10, just under the 1.1 gate. A spurious link "
         "between two consistent components (one landmark each, seen by disjoint robots) creates no conflict, so "
         "neither resolution may cut it (the slides resolve inconsistencies only), and it merges the two labels: "
         "one such link turns |C1| x |C2| feature pairs into false positives. That is the 0.66.\n")
    gates = (0.85, 0.95, 1.1) if quick else (0.8, 0.85, 0.9, 0.95, 1.0, 1.1, 1.2)
    ratios = (0.8, 0.95, 1.0) if quick else (0.7, 0.8, 0.9, 0.95, 1.0)
    seeds = (3,) if quick else (3, 4, 5)
    emit(f"\n### Matcher settings on data_association (seeds {', '.join(map(str, seeds))}, mean of the final values)\n")
    emit("| max_dist | ratio | precision | recall | recall / graph ceiling | pairs predicted | rounds | kB/robot |")
    emit("|---|---|---|---|---|---|---|---|")
    grid = {}
    for gate in gates:
        for ratio in ratios:
            ms = [run_scenario("data_association", [f"agents[0].params.max_dist={gate}", f"agents[0].params.ratio={ratio}",
                                                    f"seed={s}"])[0] for s in seeds]
            a = {k: float(np.nanmean([m[k] for m in ms])) for k in ms[0]}
            grid[(gate, ratio)] = a
            emit(f"| {gate} | {ratio} | {a['assoc_precision']:.3f} | {a['assoc_recall']:.3f} | {a['assoc_recall_graph']:.3f} | "
                 f"{a['assoc_pairs']:.0f} | {a['assoc_rounds']:.1f} | {a['assoc_kB']:.1f} |")
    figure_tradeoff(grid, gates, ratios)


def figure_tradeoff(grid: dict, gates, ratios) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharex=True)
    for ratio in ratios:
        axes[0].plot(gates, [grid[(g, ratio)]["assoc_precision"] for g in gates], "o-", label=f"ratio {ratio}")
        axes[1].plot(gates, [grid[(g, ratio)]["assoc_recall_graph"] for g in gates], "o-", label=f"ratio {ratio}")
    axes[0].set_ylabel("precision")
    axes[1].set_ylabel("recall against the graph's ceiling")
    for ax in axes:
        ax.set_xlabel("gate max_dist (descriptor distance)")
        ax.axvline(1.1, color="0.6", ls=":", lw=1)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("data_association: matcher settings (mean over seeds; dotted: the scenario's gate)")
    p = ROOT / "benchmarks" / "out" / "association_matcher_tradeoff.png"
    p.parent.mkdir(exist_ok=True)
    fig.savefig(p, dpi=110, bbox_inches="tight")
    plt.close(fig)
    emit(f"\nFigure: {p.relative_to(ROOT)}")


def table_mapping(settings: list[list[str]]) -> None:
    from swarm.config import load
    from swarm.runtime.tick import Simulation

    emit("\n### Map merging (scenario map_merging, 8 robots): errors after k iterations\n")
    emit("| setting | k | common-frame position error [m] | merged map error, median over shared / mean over entries [m] | "
         "unmerged | landmarks in the anchor's map |")
    emit("|---|---|---|---|---|---|")
    for o in settings:
        sc = load("map_merging", ["sim.steps=60", *o])
        sim = Simulation(sc)
        sim.reset()
        rows = {}
        for _ in range(sc.sim.steps):
            r = sim.step()
            it = r.decisions[0].info["mm_iter"]
            rows.setdefault(it, (r.metrics, int(np.sum(~np.isnan(r.decisions[0].info["mm_map_label"])))))
        sim.close()
        for k in (1, 5, 10, 20, 35):
            if k in rows:
                m, cnt = rows[k]
                emit(f"| {' '.join(o) or 'nominal'} | {k} | {m['mm_pose_error']:.3f} | {m['mm_map_error']:.3f} / "
                     f"{m['mm_map_error_mean']:.3f} | {m['mm_unmerged']:.2f} | {cnt} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    every = "quality,cost,switching,central,scenarios,matcher,mapping"
    ap.add_argument("--only", default=every)
    a = ap.parse_args()
    only = set(a.only.split(","))
    q = a.quick
    if "quality" in only:
        table_quality(10, 30, 2) if q else table_quality(20, 50, 3)
    if "cost" in only:
        if q:
            table_cost([8, 16], [0, 2], [0.0, 0.3], 30)
        else:
            table_cost([8, 16, 30], [0, 1, 2, 3], [0.0, 0.1, 0.3], 30)
    if "switching" in only:
        table_switching([12] if q else [12, 24], [(0, 0.0), (3, 0.3)] if q else [(0, 0.0), (1, 0.1), (3, 0.3)])
    if "central" in only:
        table_central([4, 8, 16] if q else [4, 8, 16, 32, 50], 30 if q else 50)
    if "scenarios" in only:
        table_scenarios(["data_association", "map_merging"] if q else ["data_association", "data_association_images", "map_merging"])
    if "matcher" in only:
        table_matcher(q)
    if "mapping" in only:
        table_mapping([[]] if q else [[], ["comms.latency=1"], ["comms.loss=0.3"]])
    if q or a.only != every:
        return
    out = ROOT / "benchmarks" / "out" / "association_tables.md"
    out.parent.mkdir(exist_ok=True)
    out.write_text("# Distributed data association: benchmark tables\n\n`python benchmarks/bench_association.py`\n"
                   + "\n".join(OUT) + "\n")
    print(f"\nwritten: {out.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
