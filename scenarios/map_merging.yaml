name: map_merging
description: robots localise in one frame and merge their landmark maps
source: 000_591438af36df7527.txt, "Distributed Data Association" (map merging)
runtime_s: 2
seed: 5
sim: {dt: 0.1, steps: 60, executor: inprocess}
world:
  bounds: [-7, 7, -7, 7]
  descriptor_dim: 32
  landmarks:
    - {kind: walls, count: 120, low: [-7, -7, 0.3], high: [7, 7, 1.8]}
comms: {range: 3.2, loss: 0.0, latency: 0}
agents:
  - group: robot
    count: 8
    body: {kind: unicycle}
    sensors:
      stereo: {kind: stereo, fx: 400, fy: 400, u0: 320, v0: 240, width: 640, height: 480, baseline: 0.3, noise_px: 0.3, desc_noise: 0.08, max_range: 9.0}
      ranges: {kind: relative_robots, noise: 0.08, max_range: 3.2}
    behaviour: map_merging
    params: {anchor: 0, association: {max_dist: 1.0, ratio: 0.9, resolution: max_error_cut}}
    init:
      poses: [[-4.5, -0.5, 0.3], [-2.5, 0.8, 2.0], [-0.8, -1.0, -1.2], [1.0, 0.6, 3.0], [2.8, -0.6, 0.9], [4.3, 0.9, -2.4], [0.2, 2.2, 1.6], [-1.6, -2.6, -0.4]]
metrics: [mm_pose_error, mm_map_error, mm_map_error_mean, mm_unmerged, assoc_done, assoc_peers, assoc_msgs, assoc_kB, connectivity]
goal: {assoc_done: == 1, mm_map_error: <= 0.2 m, mm_pose_error: <= 0.05 m, mm_unmerged: == 0}   # success, checked after the run (swarm.verdict)
record: {every: 1, flush_every: 50}
# as a PettingZoo env (swarm.env)
env: {unavailable: "the robots stay where they are: map merging runs on fixed relative measurements, there is nothing for a policy to drive"}
