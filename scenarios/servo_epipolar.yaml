name: servo_epipolar
description: a robot drives to its goal image by the epipoles
source: 000_591438af36df7527.txt, "Nonholonomic Epipolar Visual Servoing - FM based"
runtime_s: 11
seed: 0
sim: {dt: 0.1, steps: 400, executor: inprocess}
world:
  bounds: [-6, 10, -5, 5]
  descriptor_dim: 32
  landmarks:
    - {kind: box, count: 60, low: [5.0, -3.0, 0.0], high: [9.0, 3.0, 2.0]}
  planes:
    - {kind: floor, size: [24, 14], center: [2, 0], seed: 1}
    - {kind: wall, p0: [10, -5], p1: [10, 5], height: 3.0, seed: 2}
    - {kind: box, center: [6.0, 1.2, 0.6], size: [1.0, 1.0, 1.2], seed: 3}
    - {kind: box, center: [7.0, -1.5, 0.8], size: [1.2, 1.2, 1.6], seed: 4}
    - {kind: box, center: [8.2, 0.0, 0.5], size: [0.8, 1.6, 1.0], seed: 5}
agents:
  - group: robot
    count: 1
    body: {kind: unicycle, v_max: 0.5, w_max: 0.6}
    sensors:
      camera: {kind: pinhole, fx: 500, fy: 500, u0: 320, v0: 240, width: 640, height: 480,
               mount: {look: forward, position: [0, 0, 0.5]}, noise_px: 0.0}
    behaviour: servo_epipolar
    params: {tau: 20.0, rho_est: 4.0}
    init:
      poses: [[-4.0, 1.5, -0.2]]
    goal: {pose: [0, 0, 0]}
metrics: [servo_mean_position_error, servo_mean_heading_error, servo_settled_time, servo_switches, servo_last_switch]
goal: {servo_mean_heading_error: <= 1 deg, servo_mean_position_error: <= 0.02 m}   # success, checked after the run (swarm.verdict)
record: {every: 1, flush_every: 100}
# as a PettingZoo env (swarm.env)
env: {reward: servo_mean_position_error, reward_scale: -1.0}
