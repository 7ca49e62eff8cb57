name: servo_homography
description: a robot drives to its goal image by a homography
source: 000_591438af36df7527.txt, "Nonholonomic Visual Servoing - H based"
runtime_s: 2
seed: 0
sim: {dt: 0.1, steps: 400, executor: inprocess}
world:
  bounds: [-6, 6, -5, 5]
  descriptor_dim: 32
  landmarks:
    - {kind: plane, count: 50, origin: [5.0, -3.0, 0.1], u_axis: [0, 1, 0], v_axis: [0, 0, 1], size: [6.0, 2.0]}
  planes:
    - {kind: wall, p0: [5, -5], p1: [5, 5], height: 3.0, seed: 2}
agents:
  - group: robot
    count: 1
    body: {kind: unicycle, v_max: 0.5, w_max: 0.6}
    sensors:
      camera: {kind: pinhole, fx: 500, fy: 500, u0: 320, v0: 240, width: 640, height: 480,
               mount: {look: forward, position: [0, 0, 0.5]}, noise_px: 0.0}
    behaviour: servo_homography
    params: {T1: 15.0, T2: 30.0, d_over_nz: -5.0}
    init:
      poses: [[-4.0, 1.5, -0.2]]
    goal: {pose: [0, 0, 0]}
metrics: [servo_mean_position_error, servo_mean_heading_error, servo_settled_time, servo_switches, servo_last_switch]
goal: {servo_mean_heading_error: <= 1 deg, servo_mean_position_error: <= 0.02 m}   # success, checked after the run (swarm.verdict)
record: {every: 1, flush_every: 100}
# as a PettingZoo env (swarm.env)
env: {reward: servo_mean_position_error, reward_scale: -1.0}
