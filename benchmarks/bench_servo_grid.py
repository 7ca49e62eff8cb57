"""Global behaviour of the ground servo laws from a grid of starts (issue 20): success rate per law
and pixel noise, every failure named by its start region and reason, and a map of the failing
starts per law.

The grid (tests/agents/servo/servo_grid.py, ``laws``): the pinhole laws (epipolar, epipoles +
homography, homography, FoV 3-step and 5-step) start on rings 1, 3, 5, 7 m from the goal at
bearings -45 ... 45 deg behind it (their targets are ahead of the goal: a start beyond them sees
nothing), the trifocal law (omnidirectional) on rings 1, 3, 5 m all around (its room is 14 x 12 m);
headings over the whole circle. Visual memory follows a taught route from its first key pose, so
its starts are 0.1-0.5 m about that key with headings within +-40 deg of the route's (a start
metres away is not a route-following problem). Noise 0, 0.5, 1 px (the trifocal law: px of its
1024 px panorama), 3 seeds. Success: within 2 cm and 1 deg noise-free, the law's stated bound
(its test) at 0.5 px and twice that at 1 px; the FoV laws also keep every target point in the
image, visual memory within 0.3 m of the route.

Each batch is one inprocess simulation of the law's scenario (dt and steps as shipped) with one
robot per start (robots see landmarks only, never each other); at most 2 worker processes.

    python benchmarks/bench_servo_grid.py                 # full study (~30 min on 2 cores)
    python benchmarks/bench_servo_grid.py --quick         # noise 0, seed 0
    python benchmarks/bench_servo_grid.py --law homography --quick
    python benchmarks/bench_servo_grid.py --variant paper --quick
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "agents" / "servo"))

from servo_grid import Law, failure_reason, laws, run_batch, start_region  # noqa: E402

OUT = ROOT / "benchmarks" / "out"
NOISES = (0.0, 0.5, 1.0)
SEEDS = (0, 1, 2)


def _job(args: tuple[Law, float, int]) -> tuple[str, float, int, list, float]:
    law, noise, seed = args
    t = time.perf_counter()
    out = run_batch(law, None, noise, seed)
    return law.name, noise, seed, out, time.perf_counter() - t


def with_variant(law: Law, variant: str) -> Law:
    if variant == "default":
        return law
    return replace(law, overrides=(*law.overrides, f"{law.count_param}.params.variant={variant}"))


def figure(law: Law, results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    noises = sorted({n for n, _ in results}) or [0.0]
    fig, axes = plt.subplots(1, len(noises), figsize=(4.6 * len(noises), 4.6), squeeze=False)
    for ax, noise in zip(axes[0], noises):
        runs = [o for (n, _), outs in results.items() if n == noise for o in outs]
        ax.set_title(f"{law.name}, {noise:g} px")
        ax.plot(law.goal[0], law.goal[1], "k*", ms=12)
        ax.arrow(law.goal[0], law.goal[1], 0.5 * math.cos(law.goal[2]), 0.5 * math.sin(law.goal[2]), color="k", width=0.02)
        if law.route:
            ax.plot(*zip(*law.route), "k:", lw=1)
        if not runs:
            continue
        fails: dict = {}
        for o in runs:
            fails.setdefault(o.start, []).append(o.ok)
        for s, oks in fails.items():
            rate = sum(oks) / len(oks)
            c = "tab:green" if rate == 1 else ("tab:red" if rate == 0 else "tab:orange")
            ax.plot(s[0], s[1], "o", color=c, ms=7)
            ax.arrow(s[0], s[1], 0.35 * math.cos(s[2]), 0.35 * math.sin(s[2]), color=c, width=0.01)
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
    fig.suptitle(f"{law.name}: starts (arrow: heading) that succeed (green), fail on some seeds (orange), on all (red); star: goal",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--law", action="append", default=[], help="law name (repeatable; default all)")
    ap.add_argument("--quick", action="store_true", help="noise 0, seed 0 only")
    ap.add_argument("--reduced", action="store_true",
                    help="noise 0 seed 0, 0.5 px seeds 0-1, 1 px seed 0 (a third of the full study's CPU)")
    ap.add_argument("--plan", default="", help="noise:seed pairs to run, e.g. 0:0,0.5:0 (every law's noise-free batch first)")
    ap.add_argument("--variant", default="default", help="the laws' variant (default | paper)")
    ap.add_argument("--set", action="append", default=[], help="extra override for every batch, e.g. agents[0].params.k_v=1")
    ap.add_argument("--workers", type=int, default=2, help="worker processes (at most 2)")
    ap.add_argument("--out", default="", help="markdown file (default benchmarks/out/servo_grid_tables[_quick][_variant].md)")
    args = ap.parse_args(argv)
    all_laws = laws()
    names = args.law or list(all_laws)
    unknown = [n for n in names if n not in all_laws]
    if unknown:
        print(f"--law: unknown {unknown}; expected one of {sorted(all_laws)}", file=sys.stderr)
        return 2
    noises, seeds = ((0.0,), (0,)) if args.quick else (NOISES, SEEDS)
    chosen = {n: replace(with_variant(all_laws[n], args.variant), overrides=(*with_variant(all_laws[n], args.variant).overrides, *args.set))
              for n in names}
    plan = {(float(a), int(b)) for a, b in (x.split(":") for x in args.plan.split(",") if x)}
    if plan:
        noises, seeds = tuple(sorted({a for a, _ in plan})), tuple(sorted({b for _, b in plan}))
        keep = lambda noise, seed: (noise, seed) in plan  # noqa: E731
    elif args.reduced:
        keep = lambda noise, seed: seed < (2 if noise == 0.5 else 1)  # noqa: E731
    else:
        keep = lambda noise, seed: True  # noqa: E731
    jobs = [(chosen[n], noise, seed) for noise in noises for seed in seeds for n in names
            if noise in chosen[n].noises and seed in chosen[n].seeds and keep(noise, seed)]
    # by noise level (every law's noise-free batch first), the slow omnidirectional batches first within one
    results: dict[str, dict] = {n: {} for n in names}
    wall: dict[str, float] = {n: 0.0 for n in names}
    t0 = time.perf_counter()

    def write() -> Path:
        lines = [f"# Ground servo laws over a grid of starts (variant {args.variant})", "",
                 f"`python benchmarks/bench_servo_grid.py{' --quick' if args.quick else ''}{' --reduced' if args.reduced else ''}"
                 f"{' --plan ' + args.plan if args.plan else ''}"
                 f"{''.join(' --law ' + n for n in args.law)}{' --variant ' + args.variant if args.variant != 'default' else ''}`"
                 f", {time.perf_counter() - t0:.0f} s wall on 2 workers.", "",
                 "Success rate over starts x seeds; bounds (position, heading) per noise in brackets.", "",
                 "| law | starts | " + " | ".join(f"{n:g} px" for n in noises) + " | CPU [s] |",
                 "|---|---|" + "---|" * len(noises) + "---|"]
        for n in names:
            law = chosen[n]
            cells = []
            for noise in noises:
                outs = [o for (nz, _), r in results[n].items() if nz == noise for o in r]
                if not outs:
                    cells.append("not run")
                    continue
                bp, bh = law.bounds[noise]
                b = f"{100 * bp:g} cm" + (f", {bh:g} deg" if law.heading else "")
                cells.append(f"{100 * sum(o.ok for o in outs) / max(1, len(outs)):.0f} % ({sum(o.ok for o in outs)}/{len(outs)}; {b})")
            lines.append(f"| {n} | {len(law.starts)} | " + " | ".join(cells) + f" | {wall[n]:.0f} |")
        lines += ["", "## Failures", ""]
        for n in names:
            law = chosen[n]
            fails = [(noise, seed, o) for (noise, seed), r in sorted(results[n].items()) for o in r if not o.ok]
            lines.append(f"### {n}: {len(fails)} failures")
            lines.append("")
            for noise, seed, o in fails:
                lines.append(f"- {noise:g} px, seed {seed}, start ({o.start[0]:g}, {o.start[1]:g}, {o.start[2]:g}) "
                             f"[{start_region(law, o.start)}]: {failure_reason(law, o)}")
            lines.append("")
        OUT.mkdir(parents=True, exist_ok=True)
        suffix = ("_quick" if args.quick else "") + ("_reduced" if args.reduced or args.plan else "") + ("" if args.variant == "default" else f"_{args.variant}")
        if args.law:
            suffix += "_" + "_".join(args.law)
        out = Path(args.out) if args.out else OUT / f"servo_grid_tables{suffix}.md"
        out.write_text("\n".join(lines) + "\n")
        for n in names:
            figure(chosen[n], results[n], OUT / f"servo_grid_{n}{'' if args.variant == 'default' else '_' + args.variant}.png")
        return out

    with ProcessPoolExecutor(max_workers=max(1, min(2, args.workers))) as pool:
        for name, noise, seed, out_, dt in pool.map(_job, jobs):
            results[name][(noise, seed)] = out_
            wall[name] += dt
            print(f"{name:20s} {noise:3g} px seed {seed}: {sum(o.ok for o in out_)}/{len(out_)} ({dt:.0f} s)", flush=True)
            write()   # what is done so far stays on disk
    out = write()
    print(out.read_text().split("## Failures")[0])
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
