name: servo_epipole_homography
description: a robot drives by epipoles (far), then a homography (near)
source: 000_591438af36df7527.txt, "Visual control - epipoles + homography"
runtime_s: 50
seed: 0
sim: {dt: 0.1, steps: 450, executor: inprocess}
world:
  bounds: [-6, 6, -5, 5]
  descriptor_dim: 32
  landmarks:
    - {kind: plane, count: 50, origin: [5.0, -3.0, 0.1], u_axis: [0, 1, 0], v_axis: [0, 0, 1], size: [6.0, 2.0]}
    - {kind: box, count: 25, low: [3.0, -1.5, 0.0], high: [4.5, 1.5, 1.5]}
  planes:
    - {kind: floor, size: [14, 12], center: [0, 0], seed: 1}
    - {kind: wall, p0: [5, -5], p1: [5, 5], height: 3.0, seed: 2}
    - {kind: box, center: [3.8, 0.9, 0.5], size: [0.8, 0.8, 1.0], seed: 3}
    - {kind: box, center: [3.5, -1.0, 0.4], size: [0.6, 0.6, 0.8], seed: 4}
agents:
  - group: robot
    count: 1
    body: {kind: unicycle, v_max: 0.5, w_max: 0.6}
    sensors:
      camera: {kind: pinhole, fx: 500, fy: 500, u0: 320, v0: 240, width: 640, height: 480,
               mount: {look: forward, position: [0, 0, 0.5]}, noise_px: 0.0}
    behaviour: servo_epipole_homography
    params: {tau: 20.0, tau_blend: 6.0, tau_h: 20.0, rho_est: 4.0, d_over_nz: -5.0, plane_normal: [0, 0, -1]}
    init:
      poses: [[-4.0, 1.5, -0.2]]
    goal: {pose: [0, 0, 0]}
metrics: [servo_mean_position_error, servo_mean_heading_error, servo_settled_time, servo_switches, servo_last_switch]
goal: {servo_mean_heading_error: <= 1 deg, servo_mean_position_error: <= 0.02 m}   # success, checked after the run (swarm.verdict)
record: {every: 1, flush_every: 100}
# as a PettingZoo env (swarm.env)
env: {reward: servo_mean_position_error, reward_scale: -1.0}
