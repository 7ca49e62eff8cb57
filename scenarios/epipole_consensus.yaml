# Epipole-based attitude consensus (000_591438af36df7527.txt, "Multi robot control based on epipoles").
# 8 static robots, random headings on the whole circle, forward pinhole cameras (135 deg field of
# view) seeing landmarks in the arena and on its walls; features exchanged with one-hop neighbours.
# Variants by --set:
#   uncalibrated:  --set agents[0].params.beta=300 --set agents[0].init.random.low=[-2.5,-2.5,-1.4] --set agents[0].init.random.high=[2.5,2.5,1.4]
#   slides' geodesic (no pi disambiguation): --set agents[0].params.ambiguity=slides
#   moving:        --set agents[0].params.v=0.1        loss: --set comms.loss=0.2
#   pixel noise:   --set agents[0].sensors.camera.noise_px=0.5
#   heading_consensus's information pattern: --set agents[0].params.pairing=latest
#   rendered images + SIFT: see RENDERED in tests/agents/multi/epipole_consensus/test_epicons_scenario.py
name: epipole_consensus
description: 8 robots align their headings from epipoles of shared images
source: 000_591438af36df7527.txt, "Multi robot control based on epipoles"
runtime_s: 60
seed: 0
sim: {dt: 0.1, steps: 300, executor: inprocess}
world:
  bounds: [-10, 10, -10, 10]
  landmarks:
    - {kind: box, count: 400, low: [-9, -9, 0.0], high: [9, 9, 2.5]}
    - {kind: walls, count: 300, low: [-10, -10, 0.0], high: [10, 10, 3.0]}
comms: {range: 4.0, loss: 0.0, latency: 0}
agents:
  - group: robot
    count: 8
    body: {kind: unicycle, v_max: 1.0, w_max: 2.0}
    sensors:
      camera: {kind: pinhole, fx: 200, fy: 200, u0: 480, v0: 240, width: 960, height: 480, noise_px: 0.0,
               mount: {look: forward, position: [0.0, 0.0, 0.3]}, max_range: 12.0}
    behaviour: epipole_consensus
    params: {K: 0.3, v: 0.0, beta: null, ambiguity: oriented, pairing: synchronous}
    init:
      random: {low: [-2.5, -2.5, -3.14159], high: [2.5, 2.5, 3.14159], min_separation: 0.5}
metrics: [heading_spread, connectivity, components, epipole_links, epipole_connectivity, epipole_estimate_error, epipole_antisymmetry, epipole_sum_w]
goal: {heading_spread: <= 0.5 deg}   # success, checked after the run (swarm.verdict)
record: {every: 1, flush_every: 50}
# as a PettingZoo env (swarm.env)
env: {reward: heading_spread, reward_scale: -0.01}
