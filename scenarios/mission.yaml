# The mission (issue 18): six ground robots with forward cameras and one flying camera above them,
# each its own OS process, over a range-limited graph with loss and latency. Each robot runs one
# composed behaviour (agents/multi/mission.py), each layer on the previous layer's output:
#   associate  distributed association of its SIFT features (rendered images) -> global labels
#   align      epipole attitude consensus on the features with equal global labels
#   form       the flying camera's homography formation commands (the camera sees the robots' markers)
# Phases switch by each robot's own conditions (labels done; |w_i| small for some steps with links).
# Variants by --set:
#   in one process:    sim.executor=inprocess           on Ray: sim.executor=ray
#   harsher network:   comms.loss=0.3 comms.latency=3
#   no flying camera link for a while: see tests/agents/multi/mission/test_mission.py (link cut)
name: mission
description: 6 robots label features, align, then form under a flying camera
source: 000_591438af36df7527.txt, multi-robot sections (association, epipole consensus, flying camera)
runtime_s: 60
seed: 0
sim: {dt: 0.1, steps: 250, executor: processes}
world:
  bounds: [-6, 6, -6, 6]
  planes:                 # textured walls and boxes: what the robots' cameras render
    - {kind: wall, p0: [-6, -6], p1: [6, -6], height: 3, seed: 1, texels_per_metre: 30}
    - {kind: wall, p0: [6, -6], p1: [6, 6], height: 3, seed: 2, texels_per_metre: 30}
    - {kind: wall, p0: [6, 6], p1: [-6, 6], height: 3, seed: 3, texels_per_metre: 30}
    - {kind: wall, p0: [-6, 6], p1: [-6, -6], height: 3, seed: 4, texels_per_metre: 30}
    - {kind: box, center: [2.5, 1.0, 0.5], size: [1, 1, 1], seed: 5}
    - {kind: box, center: [2.0, -1.5, 0.6], size: [1.2, 1.2, 1.2], seed: 6}
    - {kind: box, center: [3.5, 2.5, 0.4], size: [0.8, 0.8, 0.8], seed: 7}
comms: {range: 3.5, loss: 0.1, latency: 1}
agents:
  - group: camera
    count: 1
    body: {kind: flying_camera, v_max: 1.0, w_max: 1.0}
    sensors:
      camera:
        kind: formation_markers
        group: robot
        fx: 400
        fy: 400
        u0: 320
        v0: 240
        width: 640
        height: 480
        mount: {look: down}
        # the desired formation (world x, y, theta per robot) its goal image shows: a ring under the
        # camera, every robot facing +x (the textured boxes)
        goal_formation: [[-0.6, 0.0, 0.0], [-1.05, 0.78, 0.0], [-1.95, 0.78, 0.0],
                         [-2.4, 0.0, 0.0], [-1.95, -0.78, 0.0], [-1.05, -0.78, 0.0]]
    behaviour: flying_camera_formation
    params: {k_v: 0.8, k_w: 2.0, height_gain: 3.0, eps_rho: 0.0015}
    init: {poses: [[-1.5, 0.0, 3.0, 0.0]]}
    goal: {pose: [-1.5, 0.0, 3.0, 0.0]}
  - group: robot
    count: 6
    body: {kind: unicycle, v_max: 0.5, w_max: 2.0}
    sensors:
      camera: {kind: pinhole, fx: 140, fy: 140, u0: 160, v0: 120, width: 320, height: 240, render: true,
               mount: {look: forward, position: [0.0, 0.0, 0.3]}}
    behaviour: mission_robot
    params:
      data_association: {features: opencv, max_dist: 120, ratio: 0.8, max_features: 300}
      epipole_consensus: {correspondences: labels, features: image, model: planar, max_features: 300, relabel_distance: 150, K: 0.5,
                          min_inliers: 10, min_inlier_ratio: 0.15, ransac_threshold: 1.5}
      formation_robot: {v_max: 0.5, w_max: 2.0}
    init:
      random: {low: [-2.5, -1.3, -0.5], high: [-0.5, 1.3, 0.5], min_separation: 0.8}
metrics: [assoc_precision_3d, assoc_recall_3d, assoc_consistent, assoc_done, heading_spread, formation_shape_error,
          formation_orientation_error, mission_phase, mission_formed, msgs_sent, kB_sent, components]
goal: {assoc_consistent: == 1, assoc_precision_3d: ">= 0.95", heading_spread: <= 1 deg, formation_shape_error: <= 2 %,
       formation_orientation_error: <= 2 deg, mission_formed: == 1}   # success, checked after the run (swarm.verdict)
record: {every: 1, flush_every: 50}
