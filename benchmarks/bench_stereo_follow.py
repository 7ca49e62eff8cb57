"""Stereo leader/follower (003_15bc755234cb4f6e.txt): the paper variant against the project's,
change by change, Lyapunov against fuzzy, and the stereo depth error over 0.4-2 m.

    python benchmarks/bench_stereo_follow.py            # everything (~15-25 min on 2 cores)
    python benchmarks/bench_stereo_follow.py --quick    # 1/2 (circle) and 1/4 (sine) of the steps, coarse depth curve

Writes benchmarks/out/stereo_follow_tables.md, stereo_follow_depth_error.png and
stereo_follow_runs.png, and prints the tables.

Configurations of the follower (agents.multi.stereo_follower, ``variant`` and its overrides):
``paper`` (eqs. 46-47 / 51-55 as printed: leader treated as static; Hough centres, no row check),
``paper + blob centres`` (the project's perception alone), ``paper + feed-forward`` (the Kalman
feed-forward alone, agents.multi.leader_tracker) and ``project`` (both: the default). Statistics
use ground truth (the framework's metrics): d the true distance from the rig to the target centre
(eq. 27), phi the true deviation (eq. 28); "after the transient" is t >= 30 s and, for the
sinusoidal run, while the leader moves (t < 412 s). The "truth" rows run the same control
(FollowControl) on the true target centre, without images: the law apart from the perception.
"""

from __future__ import annotations

import argparse
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from agents.multi.stereo_follower import StereoFollowerParams, perceive  # noqa: E402
from swarm.config import load  # noqa: E402
from swarm.metrics.stereo_follow import closed_on_truth  # noqa: E402
from swarm.runtime.tick import STREAM_SENSING, Simulation, build_world, stream  # noqa: E402
from swarm.sensing.observe import Sensing  # noqa: E402
from swarm.sensing.sensors import make_sensor  # noqa: E402

OUT = ROOT / "benchmarks" / "out"
T_TRANSIENT = 30.0
T_END = {"stereo_follow_circle": math.inf, "stereo_follow_sine": 412.0}
TOL = 0.010  # issue 20: |d - d_d| <= 10 mm after the transient, depth error within +-10 mm

CONFIGS: dict[str, list[str]] = {
    "paper": ["variant=paper"],
    "paper + blob centres": ["variant=paper", "centre=blob", "row_check=true"],
    "paper + feed-forward": ["variant=paper", "feedforward=kalman"],
    "project": ["variant=project"],
}
TRUTH_CONFIGS = ("paper", "project")  # the perception choices do not enter the truth loop


def scenario(name: str, controller: str, config: str, steps: int | None):
    sets = [f"agents[1].params.controller={controller}"] + [f"agents[1].params.{s}" for s in CONFIGS[config]]
    if steps:
        sets.append(f"sim.steps={steps}")
    return load(name, sets)


def run(name: str, controller: str, config: str, steps: int | None, truth: bool) -> dict[str, np.ndarray]:
    """Per-step arrays: t, true d and phi (deg) after the step, the follower's estimates, its
    command, lead terms and whether it found the target; the estimate error at image time."""
    sc = scenario(name, controller, config, steps)
    if truth:
        r = closed_on_truth(sc)
        n = len(r["t"])
        return {"t": r["t"], "d": r["d"], "phi": np.degrees(r["phi"]), "v": r["v"], "w": r["w"],
                "lead_d": r["lead_d"], "found": np.ones(n), "est_err": np.zeros(n)}
    sim = Simulation(sc)
    sim.reset()
    rows = []
    try:
        for _ in range(sc.sim.steps):
            r = sim.step()
            info = r.decisions[1].info
            rows.append(((r.k + 1) * sc.sim.dt, r.metrics["stereo_follow_distance"], r.metrics["stereo_follow_angle"],
                         info["v"], info["w"], info["lead_d"], info["found"], r.metrics["stereo_follow_estimate_error"]))
    finally:
        sim.close()
    a = np.array(rows, dtype=float)
    return {k: a[:, i] for i, k in enumerate(("t", "d", "phi", "v", "w", "lead_d", "found", "est_err"))}


def _job(job: tuple) -> dict[str, np.ndarray]:
    return run(*job)


def stats(r: dict[str, np.ndarray], t_end: float, d_d: float = 0.5) -> dict[str, float]:
    m = (r["t"] >= T_TRANSIENT) & (r["t"] < t_end)
    e = r["d"][m] - d_d
    est = r["est_err"][m]
    v, w = r["v"], r["w"]  # control effort over the whole run, transient included
    dt = float(np.diff(r["t"][:2])[0])
    bad = np.flatnonzero((np.abs(r["d"] - d_d) > TOL) & (r["t"] < t_end))  # outside the band, leader moving
    settle = 0.0 if not len(bad) else float(r["t"][bad[-1] + 1]) if bad[-1] + 1 < len(r["t"]) else math.inf
    return {
        "max_e": float(np.max(np.abs(e))), "rms_e": float(np.sqrt(np.mean(e**2))), "mean_e": float(np.mean(e)),
        "max_phi": float(np.max(np.abs(r["phi"][m]))), "rms_phi": float(np.sqrt(np.mean(r["phi"][m] ** 2))),
        "est_max": float(np.nanmax(np.abs(est))) if np.any(np.isfinite(est)) else math.nan,
        "est_mean": float(np.nanmean(est)) if np.any(np.isfinite(est)) else math.nan,
        "rms_v": float(np.sqrt(np.mean(v**2))), "rms_w": float(np.degrees(np.sqrt(np.mean(w**2)))),
        "tv_v": float(np.sum(np.abs(np.diff(v))) / (len(v) * dt)),
        "tv_w": float(np.degrees(np.sum(np.abs(np.diff(w))) / (len(w) * dt))),
        "lost": int(np.sum(r["found"] < 0.5)), "settle": settle,
    }


def depth_curve(distances: np.ndarray, laterals: tuple[float, ...], seeds: int) -> np.ndarray:
    """Stereo estimate of d against truth for a static leader straight ahead (board facing the
    rig), through the scenario's own sensor (rendered lab, noise 2 grey levels, blur 0.5 px), with
    the project's blob centroids and the paper's Hough centres. Rows: distance, lateral, seed,
    d_true, d_est blob, d_est Hough (NaN if not found)."""
    rows = []
    blob, hough = StereoFollowerParams(), StereoFollowerParams(variant="paper")
    for y in laterals:
        for dist in distances:
            # follower at the origin facing east, rig 0.15 m ahead; target 0.1 m behind the leader
            x = dist + 0.25
            sc = load("stereo_follow_circle", [f"agents[0].init.poses=[[{x}, {y}, 0.0]]"])
            world = build_world(sc)
            sensing = Sensing([{n: make_sensor(n, p) for n, p in g.sensors.items()} for g in sc.agents], [False, False])
            d_true = math.hypot(dist, y)
            for s in range(seeds):
                obs, _ = sensing.observe(world, stream(s, STREAM_SENSING))
                fb, fh = perceive(obs[1]["stereo"], blob), perceive(obs[1]["stereo"], hough)
                rows.append((dist, y, s, d_true, fb.d if fb.found else math.nan, fh.d if fh.found else math.nan))
    return np.array(rows)


WHY = {
    "feedforward": ("none: eqs. (41)-(46) and (53)-(54) treat the leader as static",
                    "kalman: the leader's velocity, estimated by a Kalman filter on the triangulated target "
                    "(agents/multi/leader_tracker.py), cancels its terms L_d, L_phi in eq. (40)",
                    "a law that is zero at e = 0 can only match a moving leader's speed with an error: "
                    "atanh(v_T / k_ev) / lambda_ev = 125 mm for eq. (46) at 200 mm/s"),
    "centre": ("hough: the Hough circles' centres (section VI)",
               "blob: the centroid of the mask's blob holding the Hough circle",
               "behind a turning leader the disc images as an ellipse; the Hough circle is an inscribed "
               "circle quantised to the pixel, different in each eye"),
    "row_check": ("off (not in the paper)", "on: a pair more than 3 px apart in rows is rejected (target lost)",
                  "a rectified rig puts a point on one row in both images: a guard against mismatched centres"),
}

SAME = [
    ("control period", "0.3 s (section VII.A)"),
    ("gains", "Table 3: k_ev = 360 mm/s, lambda_ev = 0.005 /mm, k_ew = 10, lambda_ew = 0.1 read in ARIA's deg "
     "(k_ew = 10 deg/s, lambda_ew = 0.1 /deg; the table prints no unit for them), d_d = 500 mm"),
    ("fuzzy sets", "the project's design (agents/multi/fuzzy_follow.py): the paper's Fig. 28 is missing from the "
     "text. Ruspini partitions of triangles, singleton outputs, Table 1's rules (label -> same label), eq. (55)"),
    ("leader", "Table 1 / Table 3: 200 mm/s with 8 deg/s (circle), +5 deg/s to 200 s then -5 deg/s to 412 s (sine)"),
    ("camera", "Bumblebee2-like 320x240, f = 246 px, baseline 0.12 m (the paper gives the resolution only)"),
    ("cos(phi) floor", "|cos(phi)| >= 0.2 in eq. (46) (singular at 90 deg, outside the field of view; never reached)"),
    ("target lost", "the follower stops and says so (the paper does not say)"),
]

PRINTED = [
    "eq. (30) cites fig. 35 for the variables of fig. 19, and writes phi = pi + phi - Psi with two different phis",
    "eq. (37): the numerator prints 'jx + x_dot y'; the derivative of atan(y/x) has y_dot x - x_dot y",
    "eqs. (42) and (43) are the same equation printed twice",
    "eqs. (41)-(44) set d_d_dot = 0 and differentiate d for a static target (eq. 34), yet the experiments move the "
    "leader: the stability claim (eq. 50) holds for a standing leader only, and the law keeps a static error "
    "behind a moving one (measured below: the paper rows)",
    "eq. (54) prints omega = FLC2(e_fv); the rule table and eq. (52) make it FLC2(e_fw)",
    "section VII.b names the inputs e_fv(k), Delta e_fv(k), but the rules use e_fv alone",
    "eq. (55): the text swaps the roles of u_j and mu (\"u_j is the support ... u is the membership value\")",
    "Table 1 labels FLC1's sets NS, VNS, ZE, ...: 'negative small' before 'very negative small'",
    "the fuzzy results claim 'without static error', impossible for a map from e to v that is zero at e = 0 "
    "behind a leader at 200 mm/s (measured below); the conclusion ranks Lyapunov above fuzzy",
    "two tables are both numbered 'Table.1'; the second writes d_a for d_d",
    "the 'sinusoidal' trajectory is two circular arcs (+5 then -5 deg/s), not a sinusoid",
    "eq. (25) triangulates along Y (Z = b / (y1 - y2)): the paper's baseline is vertical in its image axes; "
    "the framework's rig has it along x (agents/vision/triangulation.py)",
    "eq. (22): the right-hand side prints -m14 - x m34; the derivation gives x m34 - m14",
    "eq. (6) prints alpha_u = -f K_u (a sign of the paper's image axes)",
]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    lines: list[str] = []

    def out(s: str = "") -> None:
        print(s, flush=True)
        lines.append(s)

    out("# Stereo leader/follower (003): the paper variant and the project's default")
    out("")
    out("Generated by `python benchmarks/bench_stereo_follow.py`" + (" --quick (shortened runs)" if args.quick else "")
        + "; truth from the framework's metrics.")
    out("")

    # ---------------- tracking runs (two worker processes)
    steps = {"stereo_follow_circle": 200 if args.quick else None, "stereo_follow_sine": 340 if args.quick else None}
    jobs = []
    for name in ("stereo_follow_circle", "stereo_follow_sine"):
        for ctrl in ("lyapunov", "fuzzy"):
            for config in CONFIGS:
                jobs.append((name, ctrl, config, steps[name], False))
            for config in TRUTH_CONFIGS:
                jobs.append((name, ctrl, config, steps[name], True))
    with ProcessPoolExecutor(max_workers=2) as pool:
        runs = list(pool.map(_job, jobs))
    results = {j[:3] + (j[4],): (r, stats(r, T_END[j[0]])) for j, r in zip(jobs, runs)}

    def s_of(name, ctrl, config, truth=False):
        return results[(name, ctrl, config, truth)][1]

    # ---------------- the variants
    out("## What the project's default changes, and why")
    out("")
    out("| choice | `paper` | `project` (default) | why |")
    out("|---|---|---|---|")
    for key, (paper, project, why) in WHY.items():
        out(f"| {key} | {paper} | {project} | {why} |")
    out("")
    out("Both variants alike (not a difference between them):")
    out("")
    out("| item | both variants |")
    out("|---|---|")
    for item, text in SAME:
        out(f"| {item} | {text} |")
    out("")
    out("Each change measured on its own, from pixels (max |d - d_d| after the transient, mm; "
        "Lyapunov / fuzzy):")
    out("")
    out("| configuration | circle | sine | frames lost (circle, sine) |")
    out("|---|---|---|---|")
    for config in CONFIGS:
        cells = []
        lost = []
        for name in ("stereo_follow_circle", "stereo_follow_sine"):
            a, b = s_of(name, "lyapunov", config), s_of(name, "fuzzy", config)
            cells.append(f"{1000 * a['max_e']:.1f} / {1000 * b['max_e']:.1f}")
            lost.append(f"{a['lost']} / {b['lost']}")
        out(f"| {config} | {cells[0]} | {cells[1]} | {', '.join(lost)} |")
    out("")

    # ---------------- acceptance
    out(f"## Acceptance (issue 20): |d - d_d| <= {1000 * TOL:.0f} mm after the transient, depth error within "
        f"+-{1000 * TOL:.0f} mm; project variant from pixels")
    out("")
    out("| trajectory | controller | max abs(d - d_d) [mm] | max abs(d_est - d) [mm] | settled within 10 mm at [s] | pass |")
    out("|---|---|---|---|---|---|")
    for name in ("stereo_follow_circle", "stereo_follow_sine"):
        for ctrl in ("lyapunov", "fuzzy"):
            s = s_of(name, ctrl, "project")
            ok = s["max_e"] <= TOL and s["est_max"] <= TOL
            out(f"| {name.split('_')[-1]} | {ctrl} | {1000 * s['max_e']:.1f} | {1000 * s['est_max']:.1f} | "
                f"{s['settle']:.1f} | {'yes' if ok else 'NO'} |")
    out("")

    # ---------------- full table
    out("## Tracking after the transient (t >= 30 s, leader moving), true d and phi")
    out("")
    out("| trajectory | controller | configuration | perception | max abs(d-d_d) [mm] | RMS (d-d_d) [mm] "
        "| mean (d-d_d) [mm] | max abs(phi) [deg] | max abs(d_est-d) [mm] | mean (d_est-d) [mm] | frames lost |")
    out("|---|---|---|---|---|---|---|---|---|---|---|")
    for (name, ctrl, config, truth), (_, s) in results.items():
        out(f"| {name.split('_')[-1]} | {ctrl} | {config} | {'truth' if truth else 'stereo'} | {1000 * s['max_e']:.1f} | "
            f"{1000 * s['rms_e']:.1f} | {1000 * s['mean_e']:+.1f} | {s['max_phi']:.2f} | "
            f"{1000 * s['est_max']:.1f} | {1000 * s['est_mean']:+.1f} | {s['lost']} |")
    out("")
    v_t, k, lam = 0.2, 0.36, 5.0
    out(f"Eq. (46)'s predicted lag behind a straight leader at 200 mm/s: atanh(v_T/k_ev)/lambda_ev = "
        f"{1000 * math.atanh(v_t / k) / lam:.1f} mm; the fuzzy sets' FLC1 gives v = 200 mm/s at e = 120 mm.")
    out("")

    # ---------------- Lyapunov vs fuzzy
    out("## Lyapunov vs fuzzy from pixels: RMS errors after the transient, control effort over the whole run")
    out("")
    out("| trajectory | configuration | controller | RMS(d-d_d) [mm] | RMS phi [deg] | RMS v [mm/s] | RMS w [deg/s] "
        "| mean abs(dv/dt) [mm/s^2] | mean abs(dw/dt) [deg/s^2] |")
    out("|---|---|---|---|---|---|---|---|---|")
    for name in ("stereo_follow_circle", "stereo_follow_sine"):
        for config in ("paper", "project"):
            for ctrl in ("lyapunov", "fuzzy"):
                s = s_of(name, ctrl, config)
                out(f"| {name.split('_')[-1]} | {config} | {ctrl} | {1000 * s['rms_e']:.1f} | {s['rms_phi']:.2f} | "
                    f"{1000 * s['rms_v']:.0f} | {s['rms_w']:.2f} | {1000 * s['tv_v']:.1f} | {s['tv_w']:.2f} |")
    out("")
    verdict = []
    for config in ("paper", "project"):
        for name in ("stereo_follow_circle", "stereo_follow_sine"):
            a, b = s_of(name, "lyapunov", config)["rms_e"], s_of(name, "fuzzy", config)["rms_e"]
            better = "Lyapunov" if a < b else "fuzzy"
            verdict.append(f"{config}, {name.split('_')[-1]}: {better} by {1000 * abs(a - b):.1f} mm RMS")
    out("Which controller tracks closer: " + "; ".join(verdict) + ".")
    out("")

    # ---------------- depth curve
    dist = np.arange(0.4, 2.0001, 0.2 if args.quick else 0.05)
    curve = depth_curve(dist, (0.0, 0.1), 1 if args.quick else 3)
    err = 1000.0 * (curve[:, 4:6] - curve[:, 3:4])
    out("## Depth (distance d) estimation error, static leader facing the rig, 320x240, f = 246 px, baseline 0.12 m")
    out("")
    out("| d [m] | blob: mean err [mm] | blob: max abs err [mm] | Hough (paper): mean err [mm] | Hough: max abs err [mm] | found |")
    out("|---|---|---|---|---|---|")
    for d0 in dist:
        m = np.isclose(curve[:, 0], d0)
        e = err[m]
        out(f"| {d0:.2f} | {np.nanmean(e[:, 0]):+.1f} | {np.nanmax(np.abs(e[:, 0])):.1f} | {np.nanmean(e[:, 1]):+.1f} | "
            f"{np.nanmax(np.abs(e[:, 1])):.1f} | {int(np.sum(np.isfinite(e[:, 0])))}/{len(e)} |")
    out("")
    for j, lab in ((0, "blob"), (1, "Hough")):
        out(f"{lab}: max |err| = {np.nanmax(np.abs(err[:, j])):.1f} mm, RMS = {np.sqrt(np.nanmean(err[:, j] ** 2)):.1f} mm; ")
    out(f"one pixel of disparity at 2 m is {1000 * 2.0**2 / (246 * 0.12):.0f} mm. The paper reports +-10 mm (figs. 15-16).")
    out("")

    out("## Printed inconsistencies of 003 met on the way (noted, not reproduced)")
    out("")
    for p in PRINTED:
        out(f"- {p}")
    (OUT / "stereo_follow_tables.md").write_text("\n".join(lines) + "\n")
    _plot_depth(curve, err)
    _plot_runs(results)
    print(f"wrote {OUT / 'stereo_follow_tables.md'}, {OUT / 'stereo_follow_depth_error.png'}, {OUT / 'stereo_follow_runs.png'}")


def _plot_depth(curve: np.ndarray, err: np.ndarray) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 1, figsize=(7, 7), sharex=True)
    for y, mk in ((0.0, "o"), (0.1, "s")):
        m = np.isclose(curve[:, 1], y)
        ax[0].plot(curve[m, 3], curve[m, 4], mk, ms=3, label=f"estimated (blob), lateral {y:.1f} m")
        ax[1].plot(curve[m, 3], err[m, 0], mk, ms=3, label=f"blob, lateral {y:.1f} m")
        ax[1].plot(curve[m, 3], err[m, 1], mk, ms=3, mfc="none", label=f"Hough (paper), lateral {y:.1f} m")
    ax[0].plot([0.4, 2.0], [0.4, 2.0], "k-", lw=0.8, label="real")
    ax[0].set_ylabel("distance [m]")
    ax[0].legend(fontsize=8)
    ax[0].set_title("003 figs. 15-16 at 320x240: real and estimated distance, and the error")
    ax[1].axhspan(-10, 10, color="g", alpha=0.1, label="paper's +-10 mm")
    ax[1].set_ylabel("error [mm]")
    ax[1].set_xlabel("real distance [m]")
    ax[1].legend(fontsize=7)
    for a in ax:
        a.grid(alpha=0.3)
    fig.savefig(OUT / "stereo_follow_depth_error.png", dpi=110, bbox_inches="tight")
    plt.close(fig)


def _plot_runs(results: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 2, figsize=(11, 7), sharex="col")
    for j, name in enumerate(("stereo_follow_circle", "stereo_follow_sine")):
        for config, ls in (("paper", "--"), ("project", "-")):
            for ctrl in ("lyapunov", "fuzzy"):
                r, _ = results[(name, ctrl, config, False)]
                ax[0, j].plot(r["t"], 1000 * (r["d"] - 0.5), ls, lw=1, label=f"{ctrl}, {config}")
                ax[1, j].plot(r["t"], r["phi"], ls, lw=1, label=f"{ctrl}, {config}")
        ax[0, j].axhspan(-10, 10, color="g", alpha=0.1)
        ax[0, j].set_title(name)
        ax[0, j].set_ylabel("d - d_d [mm] (true)")
        ax[1, j].set_ylabel("phi [deg] (true)")
        ax[1, j].set_xlabel("t [s]")
        for a in ax[:, j]:
            a.grid(alpha=0.3)
            a.legend(fontsize=7)
    fig.savefig(OUT / "stereo_follow_runs.png", dpi=100, bbox_inches="tight")
    plt.close(fig)


if __name__ == "__main__":
    main()
