"""The behaviour, scenario, metrics and figure are discovered; the message crosses the codec."""

import numpy as np

from agents.multi.epipole_consensus import EpipoleConsensusFeatures
from comms.messages import decode, encode
from swarm.metrics import METRICS
from swarm.registry import behaviours, scenario_files


def test_discovered():
    from swarm.viz import plots

    plots._discover()
    assert "epipole_consensus" in behaviours()
    assert "epipole_consensus" in scenario_files()
    for m in ("epipole_estimate_error", "epipole_antisymmetry", "epipole_sum_w", "epipole_links", "epipole_connectivity"):
        assert m in METRICS
    assert plots.FIGURES.get("epipole_consensus")


def test_message_round_trip():
    m = EpipoleConsensusFeatures(k=3, index=1, uv=np.random.default_rng(0).random((5, 2)),
                                 desc=np.ones((5, 32), np.float32), size=(960, 480), K=np.eye(3))
    back = decode(encode(m))
    assert isinstance(back, EpipoleConsensusFeatures)
    assert np.array_equal(back.uv, m.uv) and back.desc.dtype == np.float32 and back.k == 3
    assert tuple(back.size) == (960, 480) and np.array_equal(back.K, np.eye(3))
