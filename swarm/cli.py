"""The ``swarm`` command line: run | list | validate | plot | replay | bench.

User mistakes (a bad scenario, a wrong flag value, a missing run folder) print one line
``swarm: error: ...`` and exit with code 2; an agent failure stops the run with code 1 and the
run folder keeps everything up to it; Ctrl-C exits with 130 and leaves the run log readable.
"""

from __future__ import annotations

import argparse
import gc
import os
import sys
import time
from pathlib import Path

DEFAULT_SCENARIO = "mission"  # the flagship


class UserError(Exception):
    """A mistake of the user's: reported in one line, exit code 2."""


def _overrides(args: argparse.Namespace) -> list[str]:
    sets = list(args.set or [])
    if getattr(args, "steps", None) is not None:
        sets.append(f"sim.steps={args.steps}")
    if getattr(args, "seed", None) is not None:
        sets.append(f"seed={args.seed}")
    if getattr(args, "executor", None) is not None:
        sets.append(f"sim.executor={args.executor}")
    return sets


def _load(args: argparse.Namespace):
    from swarm import config

    return config.load(args.scenario or DEFAULT_SCENARIO, _overrides(args))


CATEGORIES = {"agents.servo": "single-robot visual servoing", "agents.multi": "multi-robot, over the network"}


def scenario_category(sc) -> str:
    """What a scenario shows, from where its behaviours live (agents/servo, agents/multi)."""
    from swarm.registry import behaviour

    homes = {".".join(behaviour(n).__module__.split(".")[:2]) for g in sc.agents for n in g.layers()}
    if "agents.multi" in homes:
        return CATEGORIES["agents.multi"]
    return CATEGORIES.get(next(iter(homes), ""), "other")


def cmd_list(args: argparse.Namespace) -> int:
    from swarm import config
    from swarm.registry import scenario_files

    by_category: dict[str, list[str]] = {}
    for name, path in sorted(scenario_files().items()):
        sc = config.load(str(path))
        flag = "*" if name == DEFAULT_SCENARIO else " "
        took = f"~{sc.runtime_s:.0f} s" if sc.runtime_s is not None else ""
        by_category.setdefault(scenario_category(sc), []).append(f" {flag} {name:24s} {took:>6s}  {sc.description}")
    for category in sorted(by_category, key=lambda c: list(CATEGORIES.values()).index(c) if c in CATEGORIES.values() else 9):
        print(f"{category}:")
        print("\n".join(by_category[category]))
    print("(* the flagship, what `swarm run` runs; times: a typical `swarm run NAME` on 2 cores)")
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    from swarm import config

    sc = _load(args)
    sys.stdout.write(config.dump_yaml(sc))
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    from swarm.config import ConfigError
    from swarm.metrics import METRICS
    from swarm.report import plural, summary_table
    from swarm.runtime.runlog import RunFolderError, RunLog, RunLogError, claim_run_folder, new_run_folder
    from swarm.runtime.executors import AgentStartError
    from swarm.runtime.tick import AgentFailed, Simulation

    sc = _load(args)
    if args.address and sc.sim.executor != "ray":
        raise UserError(f"--address is the Ray cluster of the ray executor; this run's executor is {sc.sim.executor} "
                        "(add --executor ray)")
    if sc.sim.executor == "ray":
        try:
            import ray  # noqa: F401
        except ImportError:
            raise UserError("--executor ray needs Ray: pip install -e '.[ray]' in a checkout "
                            "(pip install 'swarm-vision[ray]' from a wheel)") from None
    viewer = None
    if getattr(args, "view", False):  # before the run folder: a viewer that cannot serve stops here
        try:
            from swarm.viz.live import LiveViewer
        except ImportError as e:
            raise UserError(f"--view: the live viewer is not available ({e})") from None
        viewer = LiveViewer(host=args.host, port=args.port, hold=not args.no_hold)
    # one folder, one run: a default folder is new (unique even for runs started at once); an
    # --out folder that already holds a run is refused, never mixed into or silently replaced
    try:
        if args.out:
            out = claim_run_folder(args.out, overwrite=args.overwrite)
        else:
            out = new_run_folder("runs", sc.name)
    except RunFolderError as e:
        raise UserError(f"{e}; choose another --out, or add --overwrite to replace that run") from None
    except OSError as e:
        raise UserError(f"run folder: {e}") from None
    log = RunLog(out, sc.record.every, sc.record.flush_every, sc.record.info)
    observers = [log] + ([viewer] if viewer is not None else [])
    sim = Simulation(sc, observers=observers, ray_address=args.address)
    bar = None
    if not args.quiet:
        from tqdm import tqdm

        bar = tqdm(total=sc.sim.steps, desc=sc.name, unit="step", file=sys.stderr, dynamic_ncols=True)
    code = 0
    t0 = time.perf_counter()
    try:
        sim.reset()
        # what exists now lives for the whole run (world, landmarks, specs, imported modules):
        # keep the cyclic collector from walking it again at every tick
        gc.freeze()
        if viewer is not None:
            print(f"live view: {viewer.url}", flush=True)
        sim.run(progress=(lambda k: bar.update(1)) if bar else None)
    except (AgentStartError, ConfigError) as e:  # the scenario cannot start (an agent's reset, the placement)
        sim.close("agent_failed")
        if not args.out and not any(out.iterdir()):
            out.rmdir()  # the default folder made for a run that never started
        raise UserError(str(e)) from None
    except AgentFailed as e:
        print(f"swarm: agent failure: {e}", file=sys.stderr)
        code = 1
    except RunLogError as e:  # a full disk, a folder gone: the complete chunks stay readable
        print(f"swarm: error: {e}", file=sys.stderr)
        code = 1
    except KeyboardInterrupt:
        started = (out / "meta.json").exists()
        print("\nswarm: interrupted; " + (f"the run log so far is in {out}" if started else "the run had not started"),
              file=sys.stderr)
        if not started and not args.out and not any(out.iterdir()):
            out.rmdir()  # the default folder made for a run that never started
        code = 130
    finally:
        if bar is not None:
            bar.close()
        sim.close("interrupted" if code == 130 else "agent_failed" if code == 1 else "completed")
    elapsed = time.perf_counter() - t0
    units = {k: m.unit for k, m in METRICS.items()}
    if code != 130:
        rate = log.steps / max(elapsed, 1e-9)
        print(f"{sc.name}: {plural(log.steps, 'step')}, {plural(len(sim.ids), 'agent')}, {elapsed:.2f} s "
              f"({rate:.3g} steps per second), executor {sc.sim.executor}")
        print(summary_table(log.summary(), units))
        verdict = log.verdict()
        print(verdict.line())
        print(f"run log: {out}")
        if code == 0 and args.require_goal and not verdict.met:
            code = 3
    if viewer is not None and viewer.holds and code != 130:
        print(f"live view: the run has ended; {viewer.url} stays up until Ctrl-C (--no-hold: exit at the end)", flush=True)
        viewer.hold()
    if viewer is not None:
        viewer.shutdown()
    return code


def _checked_run(path: str, rows: bool):
    """The run folder at ``path``, checked whole (runlog.check_run_folder): a damaged or missing
    file is a one-line UserError naming it; ``rows``: at least one complete chunk is needed."""
    from swarm.runtime.runlog import RunDamaged, check_run_folder

    try:
        run = check_run_folder(path)
    except (RunDamaged, FileNotFoundError) as e:
        raise UserError(str(e)) from None
    if rows and not len(run.arrays.get("k", ())):
        raise UserError(f"{path}: the run log has no complete chunk yet")
    return run


def cmd_plot(args: argparse.Namespace) -> int:
    from swarm.viz.plots import plot_run

    folder = Path(args.run)
    _checked_run(args.run, rows=True)
    try:
        paths = plot_run(folder, Path(args.out) if args.out else None)
    except OSError as e:
        raise UserError(f"plots: cannot write {e.filename or args.out or folder / 'plots'} ({e.strerror or e})") from None
    for p in paths:
        print(p)
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    folder = Path(args.run)
    _checked_run(args.run, rows=args.view)
    try:
        from swarm.viz.replay import replay
    except ImportError as e:
        raise UserError(f"replay is not available ({e})") from None
    return replay(folder, host=args.host, port=args.port, view=args.view)


def cmd_bench(args: argparse.Namespace) -> int:
    from swarm.bench import default_names, run_benchmarks, unknown_benchmark

    if args.only and args.names:
        raise UserError(f"bench: give --only NAME or names, not both (got --only {args.only} and {' '.join(args.names)})")
    names = [args.only] if args.only else (args.names or default_names())
    for n in names:
        error = unknown_benchmark(n)
        if error:
            raise UserError(error)
    run_benchmarks(names, quick=args.quick)
    return 0


class OneLineParser(argparse.ArgumentParser):
    """argparse, with a usage mistake reported in one line (and the hint where help is)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        from swarm.yaml_input import one_line

        self.exit(2, f"swarm: error: {one_line(message)} (see `{self.prog} --help`)\n")


def parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog="swarm", description="Simulate teams of camera-equipped robots that control "
                                "themselves from vision over a range-limited switching network.",
                                epilog="`swarm list` shows the scenarios; `swarm run` runs the flagship.")
    p.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = p.add_subparsers(dest="cmd", metavar="COMMAND", parser_class=OneLineParser)

    def scenario_args(sp: argparse.ArgumentParser) -> None:
        sp.add_argument("scenario", nargs="?", help=f"scenario name or YAML file (default {DEFAULT_SCENARIO})")
        sp.add_argument("--set", action="append", metavar="KEY=VALUE",
                        help="override a field (repeatable), e.g. comms.range=2.5 or agents[0].params.K=0.5")
        sp.add_argument("--steps", type=int, metavar="N", help="number of ticks (sim.steps)")
        sp.add_argument("--seed", type=int, metavar="N", help="the scenario's seed: same seed, same trajectories")
        sp.add_argument("--executor", choices=["inprocess", "processes", "ray"],
                        help="where the agents run: in this process, one OS process each, or Ray actors (sim.executor)")

    r = sub.add_parser("run", help="run a scenario")
    scenario_args(r)
    r.add_argument("--out", help="run folder (default: a new runs/<name>-<time>); refused if it holds a run")
    r.add_argument("--overwrite", action="store_true", help="with --out: replace the run already in that folder")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument("--require-goal", action="store_true",
                   help="exit with code 3 when the scenario's goal is not met (default: exit 0 either way)")
    r.add_argument("--view", action="store_true", help="serve the live 3D view in the browser")
    r.add_argument("--no-hold", action="store_true", help="with --view: close the view when the run ends "
                   "(default: it stays up until Ctrl-C)")
    r.add_argument("--host", default="127.0.0.1", help="viewer host (default 127.0.0.1)")
    r.add_argument("--port", type=int, default=8080, help="viewer port (default 8080)")
    r.add_argument("--address", help="Ray cluster address (with --executor ray)")
    r.set_defaults(fn=cmd_run)

    ls = sub.add_parser("list", help="list the scenarios")
    ls.set_defaults(fn=cmd_list)

    v = sub.add_parser("validate", help="print the resolved scenario as YAML")
    scenario_args(v)
    v.set_defaults(fn=cmd_validate)

    pl = sub.add_parser("plot", help="write PNG figures of a run")
    pl.add_argument("run", help="a run folder (runs/<name>-<time>)")
    pl.add_argument("--out", help="folder for the PNGs (default RUN/plots)")
    pl.set_defaults(fn=cmd_plot)

    rp = sub.add_parser("replay", help="replay a run log: a table of poses, or the 3D view with a time slider")
    rp.add_argument("run", help="a run folder (runs/<name>-<time>)")
    rp.add_argument("--view", action="store_true", help="serve the 3D view in the browser with a time slider")
    rp.add_argument("--host", default="127.0.0.1", help="viewer host (default 127.0.0.1)")
    rp.add_argument("--port", type=int, default=8080, help="viewer port (default 8080)")
    rp.set_defaults(fn=cmd_replay)

    b = sub.add_parser("bench", help="run the benchmarks (ratios against baselines in the same run)",
                       description="Speed as ratios against baselines measured in the same run. Before each "
                       "benchmark a line on stderr gives its estimated time; the tables go to stdout.")
    b.add_argument("names", nargs="*", metavar="NAME", help="benchmarks to run, in order (default: all but ray_scaling)")
    b.add_argument("--only", metavar="NAME", help="run this one benchmark (e.g. tick_processes, matcher)")
    b.add_argument("--quick", action="store_true",
                   help="shorter measurements (the default set in about 2 minutes on 2 cores; noisier ratios)")
    b.set_defaults(fn=cmd_bench)
    return p


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("swarm-vision")
    except PackageNotFoundError:
        return "(not installed)"


def main(argv: list[str] | None = None) -> int:
    from swarm.config import ConfigError
    from swarm.yaml_input import one_line

    p = parser()
    args = p.parse_args(argv)
    if args.cmd is None:
        p.print_help()
        return 0
    try:
        return args.fn(args)
    except (ConfigError, UserError) as e:
        print(f"swarm: error: {one_line(str(e))}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader went away (`swarm list | head`): stop quietly
        try:
            sys.stdout = open(os.devnull, "w")
        except OSError:
            pass
        return 0
    except KeyboardInterrupt:  # before or after a run (a run reports its own Ctrl-C)
        print("swarm: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
