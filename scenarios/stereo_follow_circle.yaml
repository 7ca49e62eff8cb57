name: stereo_follow_circle
description: a robot follows a leader on a circle by stereo vision
source: "003_15bc755234cb4f6e.txt, circular leader trajectory (lyapunov | fuzzy: agents[1].params.controller; project | paper: agents[1].params.variant)"
runtime_s: 90
# Source 003_15bc755234cb4f6e.txt, Table 3. The paper is in mm and deg; everything here is SI:
# v_T = 200 mm/s = 0.2 m/s, w_T = 8 deg/s = 0.13963 rad/s, d_d = 500 mm = 0.5 m,
# k_ev = 360 mm/s = 0.36 m/s, lambda_ev = 0.005 /mm = 5 /m, k_ew = 10 deg/s = 0.17453 rad/s,
# lambda_ew = 0.1 /deg = 5.7296 /rad. Control period 0.3 s (section VII.A).
seed: 5
sim: {dt: 0.3, steps: 400, substeps: 1, executor: inprocess}
world:
  bounds: [-6, 6, -6, 6]
  # the lab has no red objects (003): the static textures' red chroma is clipped (max_cr)
  planes:
    - {kind: floor, size: [14, 14], center: [0, 0], seed: 11, texels_per_metre: 60, max_cr: 145}
    - {kind: wall, p0: [-6, 6], p1: [6, 6], height: 2.5, seed: 12, texels_per_metre: 60, max_cr: 145}
    - {kind: wall, p0: [6, 6], p1: [6, -6], height: 2.5, seed: 13, texels_per_metre: 60, max_cr: 145}
    - {kind: wall, p0: [6, -6], p1: [-6, -6], height: 2.5, seed: 14, texels_per_metre: 60, max_cr: 145}
    - {kind: wall, p0: [-6, -6], p1: [-6, 6], height: 2.5, seed: 15, texels_per_metre: 60, max_cr: 145}
    # the leader's target: a red disc of radius 0.1 m on a white 0.3 m board, centre 0.4 m up,
    # 0.1 m behind the leader's centre, facing backwards (towards the follower)
    - {kind: carried_target, group: leader, radius: 0.1, height: 0.4, offset: -0.1, colour: [0, 0, 230]}
comms: {range: 100.0}
agents:
  - group: leader
    body: {kind: unicycle, v_max: 0.5, w_max: 1.0, reverse: false}
    behaviour: stereo_leader
    params:
      segments: [{until: 100000000, v: 0.2, w: 0.13962634}]
    init: {poses: [[1.25, 0.0, 0.0]]}
  - group: follower
    # Pioneer 3-DX-like: wheel radius 97.5 mm, axle 381 mm (eqs 3-5)
    body: {kind: diffdrive, wheel_radius: 0.0975, axle_length: 0.381, wheel_speed_max: 12.0}
    sensors:
      odometry: {}   # wheel encoders (the law does not use them; the PettingZoo observation does)
      # Bumblebee2-like at 320x240: 3.8 mm lens, 66 deg horizontal field of view
      # (fx = 160 / tan(33 deg) = 246 px), baseline 0.12 m, 0.4 m above the floor, 0.15 m ahead
      # of the axle; rendered images with 2 grey levels of noise and 0.5 px blur
      stereo:
        fx: 246.0
        fy: 246.0
        u0: 159.5
        v0: 119.5
        width: 320
        height: 240
        baseline: 0.12
        mount: {look: forward, position: [0.15, 0.0, 0.4]}
        render: true
        image_noise: 2.0
        blur: 0.5
    behaviour: stereo_follower
    # variant project (default): the laws plus the leader's motion estimated by a Kalman filter on
    # the triangulated target (feed-forward), blob-centroid centres, row check between the eyes;
    # variant paper: eqs. 46-47 / 51-55 and section V-VI as printed (leader treated as static,
    # Hough centres). benchmarks/bench_stereo_follow.py compares them.
    params: {controller: lyapunov, variant: project, d_d: 0.5, k_ev: 0.36, lambda_ev: 5.0, k_ew: 0.17453293, lambda_ew: 5.72957795}
    init: {poses: [[0.0, 0.0, 0.0]]}
metrics: [stereo_follow_distance, stereo_follow_distance_error, stereo_follow_angle, stereo_follow_estimate_error]
goal: {stereo_follow_distance_error: ['>= -0.01 m', <= 0.01 m]}   # success, checked after the run (swarm.verdict)
record: {every: 1, flush_every: 50}
# as a PettingZoo env (swarm.env)
env: {learners: [follower], reward: stereo_follow_distance_error, reward_scale: -1.0}
