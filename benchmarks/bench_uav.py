"""UAV homography tracking with adaptive depth (seed 001, sec. V): the paper variant beside the default.

    python benchmarks/bench_uav.py             # every table, 100 s runs (about 40 min on 2 free cores)
    python benchmarks/bench_uav.py --quick     # 40 s runs, fewer seeds and starts
    python benchmarks/bench_uav.py --only noise --jobs 2    # one section (variants, paper, starts, identification, noise)

Prints the tables and writes them to benchmarks/out/uav_tables.md:

1. variants: every setting of ``paper`` (sec. IV-V as printed) and ``default``, why the default
   differs, and the default run with each one setting put back to the paper's value;
2. the paper variant from the sec. V start, with the scenario's camera and an unbounded image;
3. the paper variant from starts near the circle (where its claims hold, which of them);
4. identification of b with the paper's gains: predicted time constant against measured drift;
5. white image noise at 0, 0.5 and 1 px over seeds, with the acceptance of issue 20 (rho_hat and
   b_hat within 2 %, tracking within 5 cm after 80 s) and where the remaining error comes from.

Errors are against ground truth: the metric uav_tracking_error (distance to xi_d(t)) and
|rho_hat - 1/3| / (1/3), |b_hat - 3| / 3, their maxima over the window after ``--after`` s.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from agents.events import FEW_TARGET_POINTS

P = "agents[0].params."
CAM = "agents[0].sensors.camera."
UNBOUNDED = [f"{CAM}width=200000", f"{CAM}height=200000", f"{CAM}u0=100000", f"{CAM}v0=100000"]
PAPER = [f"{P}variant=paper"]
CIRCLE_START = (1.0, 0.0, 5.0)  # xi_d(0)
TWELVE = "[" + ", ".join(f"[{np.cos(2 * np.pi * k / 12):.6f}, {np.sin(2 * np.pi * k / 12):.6f}, 5.0, 0.0]" for k in range(12)) + "]"
#: the default before issue 20 (variant ``corrected``): eps from eq (10), no observer, 12 desired images
PREVIOUS = [f"{P}eps_estimate=eq10", f"{P}eps_filter=0.0", f"agents[0].goal.path={TWELVE}"]

WHY = {
    "k1": "from the sec. V start 9 m off, k1 = 2.5 asks V^v = b^ k1/m delta1 ~ 20 m/s: the tilt passes 90 deg "
          "(section 2); 1.0 keeps thrust > 0 and the tilt < 90 deg in the transient",
    "gamma1_boost": "with gamma1 = 1/400 the time constant of b~ is ~5e4 s (section 4); the gains step up once "
                    "|delta1| < 0.05 (a gain that only grows keeps S3 of (23) non-increasing); from t = 0 they flip it",
    "gamma2_boost": "the same step for rho_hat (gamma2 1/80 -> 0.1)",
    "eq26_sign": "(26) printed with +T'/T gives d/dt delta4 = (2 T'/T - k4) delta4; -T'/T gives -k4 delta4 "
                 "(kept for the derivation: T' ~ 0 on a level circle, no measurable effect here)",
    "omega_v_feedforward": "(26) neglects Omega^v' ('high gain'), with k4 = 2.5 it is not high: Omega^v' keeps "
                           "forcing delta4 along the circle and the estimates settle ~3 % off",
    "x_term": "the printed X has the opposite sign on its rho^ and b^ terms and m for m^2: D(F^v/m) = Y + X rho~ "
              "+ A rho^' holds with the derived X only (tests/agents/servo/uav/test_uav_terms.py)",
    "eps_estimate": "eq (10) fits the 8-parameter homography; with the INS attitude (which (10) uses for n "
                    "anyway) only eps is unknown: 3 parameters, 2.6x less depth noise and 20x less bias at 1 px",
    "eps_filter": "observer of eq (12) on eps (INS Omega and V, L = 2/s): removes the per-frame noise that "
                  "biases b^' = gamma1 delta1^T w upwards (a gamma1 k1/m |noise|^2 term)",
}


@contextlib.contextmanager
def noise_free_goals(which: str | None):
    """Goal images without pixel noise: ``reference`` (F*), ``sequence`` (the desired images) or
    ``both`` (the paper's setting: noise on the acquired images, the desired trajectory known)."""
    if which is None:
        yield
        return
    import msgspec

    from swarm.sensing.observe import Sensing

    orig = Sensing.views_at

    def views_at(self, world, group, T, rng):
        noisy = orig(self, world, group, T, rng)
        saved = {n: s.p for n, s in self.sensors[group].items()}
        for s in self.sensors[group].values():
            if hasattr(s.p, "noise_px"):
                s.p = msgspec.structs.replace(s.p, noise_px=0.0)
        try:
            clean = orig(self, world, group, T, copy.deepcopy(rng))
        finally:
            for n, s in self.sensors[group].items():
                s.p = saved[n]
        if which == "both":
            return clean
        return [clean[0]] + noisy[1:] if which == "reference" else [noisy[0]] + clean[1:]  # reference first

    Sensing.views_at = views_at
    try:
        yield
    finally:
        Sensing.views_at = orig


def run(job: tuple) -> dict:
    """One run of the shipped scenario with overrides; per step: t, tracking error, rho_hat, b_hat,
    the law's thrust, the body's tilt; and how it ended."""
    overrides, seconds, dt, clean = job
    from swarm.config import load
    from swarm.runtime.tick import AgentFailed, Simulation

    steps = int(round(seconds / dt))
    rec = {k: [] for k in ("t", "err", "rho", "b", "T", "tilt")}
    lost, end = None, "completed"
    t0 = time.process_time()
    with noise_free_goals(clean):
        sim = Simulation(load("uav_adaptive_tracking", [f"sim.dt={dt}", f"sim.steps={steps}", *overrides]))
        sim.reset()
        try:
            for _ in range(steps):
                r = sim.step()
                d = r.decisions[0]
                rec["t"].append(r.world.t)
                rec["err"].append(r.metrics["uav_tracking_error"])
                rec["rho"].append(d.info["rho_hat"] if d else np.nan)
                rec["b"].append(d.info["b_hat"] if d else np.nan)
                rec["T"].append(d.info.get("thrust", np.nan) if d else np.nan)
                rec["tilt"].append(float(np.degrees(np.arccos(np.clip(r.world.states[0][0, 14], -1, 1)))))
                if lost is None and any(FEW_TARGET_POINTS.matches(e) for _, e in r.events):
                    lost = r.world.t
        except AgentFailed as e:
            msg = str(e).split(": ", 1)[-1]
            end = (f"halted at {sim.world.t:.2f} s: {msg.split(' (')[0]}" if "halted" in str(e)
                   else f"failed at {sim.world.t:.2f} s: {msg.split(':')[-1].strip()[:60]}")
        finally:
            sim.close()
    out = {k: np.asarray(v) for k, v in rec.items()}
    out.update(end=end, lost=lost, cpu=time.process_time() - t0)
    return out


class Runs:
    """Runs by key, computed in parallel once each (``--jobs`` processes)."""

    def __init__(self, jobs: int, dt: float) -> None:
        self.jobs, self.dt, self.done = jobs, dt, {}

    def get(self, wanted: list[tuple[tuple[str, ...], float, str | None]]) -> list[dict]:
        todo = [w for w in dict.fromkeys(wanted) if w not in self.done]
        if todo:
            with ProcessPoolExecutor(self.jobs) as ex:
                for w, r in zip(todo, ex.map(run, [(list(o), s, self.dt, c) for o, s, c in todo])):
                    self.done[w] = r
        return [self.done[w] for w in wanted]


def window(r: dict, after: float) -> dict:
    m = r["t"] >= after
    if r["end"] != "completed" or not m.any():
        return {"err_max": np.nan, "err_mean": np.nan, "rho": np.nan, "b": np.nan}
    return {"err_max": r["err"][m].max(), "err_mean": r["err"][m].mean(),
            "rho": np.abs(r["rho"][m] * 3.0 - 1.0).max(), "b": np.abs(r["b"][m] / 3.0 - 1.0).max()}


def cells(r: dict, after: float) -> str:
    w = window(r, after)
    if np.isnan(w["err_max"]):
        return f"{r['end']} | - | - | - | -"
    return f"{r['end']} | {w['err_max'] * 100:.2f} | {w['err_mean'] * 100:.2f} | {w['rho'] * 100:.2f} | {w['b'] * 100:.2f}"


HEAD = "| outcome | err max [cm] | err mean [cm] | rho_hat max err [%] | b_hat max err [%] |"


def section_variants(runs: Runs, horizon: float, after: float) -> list[str]:
    from agents.servo.uav_adaptive import VARIANTS

    pa, de = VARIANTS["paper"], VARIANTS["default"]
    out = ["## 1. The two variants", "",
           "Settings of agents/servo/uav_adaptive.py (VARIANTS); equal in both: k2 = 1.2, k3 = 2.0, k4 = 2.5, "
           "k5 = 1.0 (not in the paper), gamma1 = 1/400, gamma2 = 1/80, rho_hat0 = 0.25, b_hat0 = 4.", "",
           "| setting | paper (as printed) | default | why |", "|---|---|---|---|"]
    diff = [k for k in pa if pa[k] != de[k]]
    for k in diff:
        out.append(f"| {k} | {pa[k]} | {de[k]} | {WHY.get(k, '')} |")
    out += ["", "Printed but not runnable as printed, the same in both variants: eq (17) reads F^v / k1 (it is F^v / m: "
            "an acceleration, else (16) does not follow); the printed Y lacks the eps_d''' term that assumption 1 "
            "requires and has a b^'^2 term with no origin in the derivation: both use the derived Y (appendix, "
            "checked against finite differences); (29) writes k3/m, k4/m where (24) per unit mass gives k3, k4.",
            "Scenario setup (both): the desired sequence is 100 images over one period (10 Hz; 12 before), "
            "the camera f = 300 px, 1600 x 1200 (the paper gives none and assumes the points stay in view).", "",
            f"Default with one setting put back to the paper's value ({horizon:.0f} s runs from the sec. V start, "
            f"seed 0; errors after {after:.0f} s):", "",
            "| run | noise [px] " + HEAD, "|---|---|---|---|---|---|---|"]
    rows = [("default", [])] + [(f"default, {k} = {pa[k]:.4g}" if isinstance(pa[k], float) else f"default, {k} = {pa[k]}",
                                 [f"{P}{k}={pa[k]}"] + ([f"{P}gamma2_boost={pa['gamma2_boost']}"] if k == "gamma1_boost" else []))
                                for k in diff if k != "gamma2_boost"]
    rows.append(("default, 12 desired images (the scenario before)", [f"agents[0].goal.path={TWELVE}"]))
    rows.append(("paper", PAPER))
    rows.append(("previous default (eq 10, no observer, 12 images)", PREVIOUS))
    wanted = [(tuple(o + [f"{CAM}noise_px={n}"]), horizon, None) for _, o in rows for n in (0.0, 1.0)]
    res = iter(runs.get(wanted))
    for name, _ in rows:
        for n in (0.0, 1.0):
            out.append(f"| {name} | {n} | {cells(next(res), after)} |")
    return out


def section_paper_start(runs: Runs) -> list[str]:
    rows = [("paper", PAPER), ("paper, unbounded image", PAPER + UNBOUNDED),
            ("paper, unbounded image, eq26_sign = -1, x_term derived", PAPER + UNBOUNDED + [f"{P}eq26_sign=-1", f"{P}x_term=derived"]),
            ("paper, unbounded image, k1 = 1.0", PAPER + UNBOUNDED + [f"{P}k1=1.0"]),
            ("paper, unbounded image, k1 = 1.0, eq26_sign = -1, x_term derived",
             PAPER + UNBOUNDED + [f"{P}k1=1.0", f"{P}eq26_sign=-1", f"{P}x_term=derived"]),
            ("default, unbounded image, k1 = 2.5", UNBOUNDED + [f"{P}k1=2.5"])]
    res = runs.get([(tuple(o), 10.0, None) for _, o in rows])
    out = ["## 2. The paper variant from the sec. V start (5, 4, 12), 10 s", "",
           "| run | outcome | target first lost [s] | min thrust of the law [N] | max tilt [deg] | error at end [m] |",
           "|---|---|---|---|---|---|"]
    for (name, _), r in zip(rows, res):
        lost = f"{r['lost']:.2f}" if r["lost"] is not None else "-"
        out.append(f"| {name} | {r['end']} | {lost} | {np.nanmin(r['T']):.2f} | {np.nanmax(r['tilt']):.0f} | {r['err'][-1]:.2f} |")
    out += ["", "What happens: 9 m from the circle, the first stage asks V^v = b^ (k1/m delta1 - R^T eps_d') ~ 20 m/s "
            "and the second a horizontal acceleration far above g: the attitude loop tilts the body past 90 deg "
            "within a second and the world halts the flipped quadrotor (the target has left a 1600 x 1200, "
            "f = 300 px image before). k1 = 2.5 flips whatever the other settings (with -T'/T and the derived X "
            "sooner: they follow the demanded tilt faster); k1 = 1.0 with the printed X flips later, with the "
            "derived X it completes."]
    return out


def starts(quick: bool) -> list[float]:
    return [0.0, 1.0, 2.0] if quick else [0.0, 0.5, 1.0, 1.5, 2.0, 3.0]


def section_starts(runs: Runs, horizon: float, after: float, quick: bool) -> list[str]:
    d = np.array([1.0, 0.0, 1.0]) / np.sqrt(2.0)
    poses = [np.array(CIRCLE_START) + s * d for s in starts(quick)]
    wanted = [(tuple(PAPER + [f"agents[0].init.poses=[[{p[0]:.4f}, {p[1]:.4f}, {p[2]:.4f}, 0.0]]"]), horizon, None) for p in poses]
    res = runs.get(wanted)
    out = [f"## 3. The paper variant from starts near the circle ({horizon:.0f} s, errors after {after:.0f} s)", "",
           "Start = xi_d(0) + s (1, 0, 1)/sqrt(2). The paper claims: the position tracks the circle, rho_hat -> 1/3, b_hat -> 3.", "",
           "| s [m] | start | " + HEAD[2:] + " rho_hat at end | b_hat at end |", "|---|---|---|---|---|---|---|---|---|"]
    for s, p, r in zip(starts(quick), poses, res):
        end = f"{r['rho'][-1]:.4f} | {r['b'][-1]:.4f}" if r["end"] == "completed" else "- | -"
        out.append(f"| {s} | ({p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f}) | {cells(r, after)} | {end} |")
    out += ["", "Where the claims hold (feasible starts): the vehicle tracks the circle, but with a standing "
            "error of about 9 cm (b_hat stays 4: delta1 ~ (m/k1) rho b~ w does not vanish), rho_hat converges "
            "to within 0.4 % of 1/3, and b_hat does not move (section 4). Starts 1.5 m off and farther flip the "
            "vehicle or put it on the ground."]
    return out


def tau_b(gamma1: float, k1: float, m: float = 1.5, rho: float = 1 / 3, radius: float = 1.0, period: float = 10.0) -> float:
    """Time constant of b~ near the desired path: with delta1 ~ (m/k1) rho b~ w, |w| = |eps_d'| = rho r omega,
    (15) gives b~' = -gamma1 (m/k1) rho |eps_d'|^2 b~."""
    w = 2 * np.pi / period
    return 1.0 / (gamma1 * m / k1 * rho * (rho * radius * w) ** 2)


def section_identification(runs: Runs, horizon: float) -> list[str]:
    on = [f"agents[0].init.poses=[[{CIRCLE_START[0]}, {CIRCLE_START[1]}, {CIRCLE_START[2]}, 0.0]]"]
    rows = [("paper, b_hat0 = 4", PAPER + on, 4.0, tau_b(1 / 400, 2.5)),
            ("paper, b_hat0 = 2", PAPER + on + [f"{P}b_hat0=2.0"], 2.0, tau_b(1 / 400, 2.5)),
            ("paper, faster circle (period 5 s)", PAPER + on + [f"{P}period=5.0"], 4.0, tau_b(1 / 400, 2.5, period=5.0)),
            ("paper, gammas read 400 and 80", PAPER + on + [f"{P}gamma1=400", f"{P}gamma2=80"], 4.0, tau_b(400, 2.5)),
            ("paper, gammas 8 and 0.1 from t = 0", PAPER + on + [f"{P}gamma1=8", f"{P}gamma2=0.1"], 4.0, tau_b(8, 2.5))]
    res = runs.get([(tuple(o), horizon, None) for _, o, _, _ in rows])
    out = [f"## 4. Identification of b with the paper's gains (start on the circle, {horizon:.0f} s)", "",
           "Excitation (assumption 2 holds: eps_d' never vanishes), but small: near the path delta1 ~ (m/k1) rho b~ w, "
           "so (15) gives b~' = -gamma1 (m/k1) rho |eps_d'|^2 b~ with |eps_d'| = rho r omega = 0.21 /s.", "",
           "| run | predicted tau_b [s] | predicted b_hat(end) | measured b_hat(end) | outcome | rho_hat(end) |", "|---|---|---|---|---|---|"]
    for (name, _, b0, tau), r in zip(rows, res):
        T = r["t"][-1] if len(r["t"]) else 0.0
        pred = 3.0 + (b0 - 3.0) * np.exp(-T / tau)
        done = r["end"] == "completed"
        out.append(f"| {name} | {tau:.3g} | {pred:.4f} | {r['b'][-1] if done else float('nan'):.4f} | {r['end']} | "
                   f"{r['rho'][-1] if done else float('nan'):.4f} |")
    de = tau_b(8.0, 1.0)
    out += ["", f"With the printed gamma1 = 1/400 the time constant is {tau_b(1 / 400, 2.5):.2g} s (12.7 h): the measured "
            "drift matches it, from above and from below; no feasible start helps (away from the path (15) adds "
            "gamma1 k1/m |delta1|^2 >= 0: a transient only pushes b_hat up). A 4x faster circle would divide tau by 4 "
            "(still ~3 h), and the printed law does not hold it. "
            "The paper's fig. 4 (b_hat at 3 within the mission) cannot come from these units; reading the gains "
            "as 400 and 80 flips the vehicle at once. The default raises gamma1 to 8 once |delta1| < 0.05 "
            f"(tau_b = {de:.2g} s with k1 = 1; the rho coupling makes it ~12 s in the runs)."]
    return out


def section_noise(runs: Runs, horizon: float, after: float, quick: bool) -> list[str]:
    seeds = [0, 1] if quick else [0, 1, 2, 3, 4]
    rows = []
    for n in (0.0, 0.5, 1.0):
        for s in (seeds if n > 0 else [0]):
            rows.append(("default", [], n, s, None))
    for n in (0.5, 1.0):
        for s in seeds[:3]:
            rows.append(("previous default", PREVIOUS, n, s, None))
    for clean in ("both", "reference", "sequence"):
        for s in seeds[:3]:
            rows.append((f"default, noise-free {'goal images' if clean == 'both' else clean}", [], 1.0, s, clean))
    wanted = [(tuple(o + [f"{CAM}noise_px={n}", f"seed={s}"]), horizon, c) for _, o, n, s, c in rows]
    res = runs.get(wanted)
    out = [f"## 5. White image noise ({horizon:.0f} s from the sec. V start, errors after {after:.0f} s)", "",
           "All images carry the noise (current, reference at F*, the desired sequence) unless the row says; "
           "the seed draws both. Acceptance (issue 20, at 1 px): rho_hat and b_hat within 2 %, tracking within 5 cm.", "",
           "| run | noise [px] | seed | " + HEAD[2:] + " acceptance |", "|---|---|---|---|---|---|---|---|---|"]
    for (name, _, n, s, _), r in zip(rows, res):
        w = window(r, after)
        ok = "yes" if w["err_max"] <= 0.05 and w["rho"] <= 0.02 and w["b"] <= 0.02 else "no"
        out.append(f"| {name} | {n} | {s} | {cells(r, after)} | {ok if n == 1.0 else ''} |")
    out += ["", "Where the error comes from at 1 px: the desired sequence's noise sets the tracking error (a fit "
            "of 5 Fourier terms per axis to noisy images: the depth of a 60 px target at 5 m is the noisiest), the "
            "reference image's noise sets the estimates' error (the law converges to the rho of the noisy F*). "
            "With noise-free goal images (the paper's sec. V: the desired trajectory is known) both are small."]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="40 s runs, fewer seeds and starts")
    ap.add_argument("--only", choices=["variants", "paper", "starts", "identification", "noise"], action="append")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--dt", type=float, default=0.01)
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "out" / "uav_tables.md")
    a = ap.parse_args()
    horizon = 40.0 if a.quick else 100.0
    after = horizon - 20.0
    runs = Runs(a.jobs, a.dt)
    only = set(a.only or ["variants", "paper", "starts", "identification", "noise"])
    t0 = time.time()
    parts = [f"# UAV (seed 001 sec. V): paper and default variants\n\n`python benchmarks/bench_uav.py{' --quick' if a.quick else ''}` "
             f"(dt = {a.dt} s)\n"]
    for name, fn in (("variants", lambda: section_variants(runs, horizon, after)), ("paper", lambda: section_paper_start(runs)),
                     ("starts", lambda: section_starts(runs, horizon, after, a.quick)),
                     ("identification", lambda: section_identification(runs, horizon)),
                     ("noise", lambda: section_noise(runs, horizon, after, a.quick))):
        if name in only:
            text = "\n".join(fn())
            print(text + "\n", flush=True)
            parts.append(text + "\n")
    cpu = sum(r["cpu"] for r in runs.done.values())
    parts.append(f"{len(runs.done)} runs, {cpu:.0f} s CPU, {time.time() - t0:.0f} s wall.\n")
    print(parts[-1])
    if only == {"variants", "paper", "starts", "identification", "noise"}:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        a.out.write_text("\n".join(parts))
        print(f"written: {a.out}")


if __name__ == "__main__":
    main()
