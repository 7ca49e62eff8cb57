name: heading_consensus
description: 12 robots align headings from compass readings (baseline)
source: consensus on headings, the baseline of epipole_consensus (no vision)
runtime_s: 1
seed: 0
sim: {dt: 0.1, steps: 300, executor: inprocess}
world:
  bounds: [-6, 6, -6, 6]
comms: {range: 3.0, loss: 0.0, latency: 0}
agents:
  - group: robot
    count: 12
    body: {kind: unicycle, v_max: 1.0, w_max: 2.0}
    sensors:
      compass: {noise: 0.0}
    behaviour: heading_consensus
    params: {K: 0.3, v: 0.1}
    init:
      random: {low: [-3, -3, -3.14159], high: [3, 3, 3.14159], min_separation: 0.3}
metrics: [heading_spread, connectivity, components]
goal: {heading_spread: <= 5 deg}   # success, checked after the run (swarm.verdict)
record: {every: 1, flush_every: 50}
env: {reward: heading_spread, reward_scale: -0.01}
