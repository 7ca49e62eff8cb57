"""swarm: simulate teams of camera-equipped robots that control themselves from vision and
cooperate over a range-limited, switching wireless network.

The public surface is small::

    import swarm
    sc = swarm.load("heading_consensus", ["comms.range=2.5"])   # validated scenario
    sim = swarm.Simulation(sc); sim.reset(); sim.run()
    env = swarm.env.parallel_env("heading_consensus")           # PettingZoo
"""

__version__ = "0.1.0"


def __getattr__(name: str):
    # imported on first use: a process that needs one submodule (an agent or echo worker started
    # by spawn) does not pay for the scenario schema and the runtime
    if name in ("ConfigError", "load"):
        from swarm import config

        return getattr(config, name)
    if name in ("Simulation", "RunLog", "load_run"):
        from swarm import runtime

        return getattr(runtime, name)
    raise AttributeError(f"module 'swarm' has no attribute {name!r}")


__all__ = ["ConfigError", "Simulation", "RunLog", "load", "load_run"]
