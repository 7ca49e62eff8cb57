"""Small scenarios built in code, for the tests (imported by name: tests/support is on sys.path)."""

from __future__ import annotations


def consensus_raw(n: int = 6, steps: int = 40, **sim) -> dict:
    """A small heading_consensus scenario as a raw dict."""
    return {
        "name": "tiny_consensus",
        "seed": 3,
        "sim": {"dt": 0.1, "steps": steps, **sim},
        "comms": {"range": 3.0},
        "agents": [{
            "group": "robot", "count": n, "behaviour": "heading_consensus",
            "body": {"kind": "unicycle"}, "sensors": {"compass": {"noise": 0.01}},
            "params": {"K": 0.4, "v": 0.2},
            "init": {"random": {"low": [-1.5, -1.5, -2.5], "high": [1.5, 1.5, 2.5]}},
        }],
        "metrics": ["heading_spread", "connectivity"],
    }


def composed_raw(n: int = 4, steps: int = 40, **sim) -> dict:
    """Association composed with a consumer of its labels: each robot runs
    ``[data_association, epipole_consensus]``, the consensus pairing neighbours' features by the
    association's global labels (``correspondences: labels``)."""
    return {
        "name": "tiny_composed", "seed": 2,
        "sim": {"dt": 0.1, "steps": steps, **sim},
        "world": {"bounds": [-6, 6, -6, 6], "landmarks": [
            {"kind": "walls", "count": 200, "low": [-6, -6, 0.2], "high": [6, 6, 2.0]},
            {"kind": "box", "count": 60, "low": [-4, -4, 0.0], "high": [4, 4, 1.5]}]},
        "comms": {"range": 4.0, "loss": 0.1, "latency": 1},
        "agents": [{
            "group": "robot", "count": n, "behaviour": ["data_association", "epipole_consensus"],
            "body": {"kind": "unicycle", "v_max": 0.5, "w_max": 1.0},
            "sensors": {"camera": {"kind": "pinhole", "fx": 250, "fy": 250, "u0": 320, "v0": 240, "width": 640, "height": 480,
                                   "noise_px": 0.2, "desc_noise": 0.05, "max_range": 8.0}},
            "params": {"data_association": {"max_dist": 1.1, "ratio": 0.95},
                       "epipole_consensus": {"correspondences": "labels", "K": 0.3, "min_inliers": 8}},
            "init": {"random": {"low": [-1.5, -1.5, 0.6], "high": [1.5, 1.5, 2.0], "min_separation": 0.8}},
        }],
        "metrics": ["heading_spread"],
    }


# The scenarios whose every test costs several seconds on 2 cores (rendered images, long stereo
# runs, ten thousand robots): in tests parametrized over scenarios they go to the slow tier
# (`-m "not slow"` skips them).
HEAVY_SCENARIOS = frozenset({"data_association_images", "epipole_consensus", "mission", "stereo_follow_circle",
                             "stereo_follow_sine", "swarm_10k", "visual_memory_nav_omni"})


def by_weight(names):
    """``names`` for ``pytest.mark.parametrize``, the heavy scenarios marked slow."""
    import pytest

    return [pytest.param(n, marks=pytest.mark.slow) if n in HEAVY_SCENARIOS else n for n in names]


def run_validated(sc):
    """(simulation, per-step results) of a validated scenario run for its ``sim.steps``; the
    simulation is closed after, even when a step raises."""
    from swarm.runtime import Simulation

    sim = Simulation(sc)
    sim.reset()
    out = []
    try:
        for _ in range(sc.sim.steps):
            out.append(sim.step())
    finally:
        sim.close()
    return sim, out


def run_raw(raw: dict, executor: str | None = None):
    """:func:`run_validated` of a raw scenario (``executor`` overrides ``sim.executor``)."""
    from swarm import config

    if executor is not None:
        raw = {**raw, "sim": {**raw["sim"], "executor": executor}}
    return run_validated(config.validate(raw))


def run_scenario(name: str, overrides=()):
    """:func:`run_validated` of a shipped scenario with ``--set`` style overrides."""
    from swarm import config

    return run_validated(config.load(name, list(overrides)))
