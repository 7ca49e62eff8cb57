name: data_association_images
description: the same, on SIFT features of rendered camera images
source: 000_591438af36df7527.txt, "Distributed Data Association", on OpenCV SIFT features
runtime_s: 4
seed: 3
sim: {dt: 0.1, steps: 40, executor: inprocess}
world:
  bounds: [-6, 6, -6, 6]
  descriptor_dim: 32
  planes:                 # textures for rendered images (features: opencv; see the description)
    - {kind: wall, p0: [-6, -6], p1: [6, -6], height: 2.5, seed: 11}
    - {kind: wall, p0: [6, -6], p1: [6, 6], height: 2.5, seed: 12}
    - {kind: wall, p0: [6, 6], p1: [-6, 6], height: 2.5, seed: 13}
    - {kind: wall, p0: [-6, 6], p1: [-6, -6], height: 2.5, seed: 14}
    - {kind: floor, size: [12, 12], seed: 15}
  landmarks:
    - {kind: walls, count: 160, low: [-6, -6, 0.2], high: [6, 6, 2.0]}
    - {kind: box, count: 80, low: [-4, -4, 0.0], high: [4, 4, 1.5]}
comms: {range: 3.5, loss: 0.0, latency: 0}
agents:
  - group: robot
    count: 6
    body: {kind: unicycle, v_max: 0.5, w_max: 1.0}
    sensors:
      camera: {kind: pinhole, fx: 400, fy: 400, u0: 320, v0: 240, width: 640, height: 480, noise_px: 0.5, desc_noise: 0.1, max_range: 7.0,
               render: true, render_every: 1000}   # association uses the first image only
    behaviour: data_association
    params: {resolution: max_error_cut, features: opencv, max_dist: 150, ratio: 0.8}
    init:
      random: {low: [-4, -4, -3.14159], high: [4, 4, 3.14159], min_separation: 0.8}
metrics: [assoc_precision_3d, assoc_recall_3d, assoc_consistent, assoc_done, assoc_ticks_to_done, assoc_peers, assoc_rounds, assoc_msgs, assoc_kB, components]
goal: {assoc_consistent: == 1, assoc_done: == 1, assoc_precision_3d: '>= 0.95'}   # success, checked after the run (swarm.verdict)
record: {every: 1, flush_every: 50}
# as a PettingZoo env (swarm.env)
env: {reward: assoc_precision_3d, reward_scale: 1.0}
