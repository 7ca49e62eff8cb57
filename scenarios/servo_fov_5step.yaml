name: servo_fov_5step
description: homography servoing in 5 steps, target kept in view
source: 000_591438af36df7527.txt, "Homography-based control with field of view constraints" (5 steps)
runtime_s: 10
seed: 0
sim: {dt: 0.05, steps: 1000, executor: inprocess}
world:
  bounds: [-4, 3, -3, 3]
  landmarks:
    # the observed target: a vertical plane 3 m ahead of the goal (0.4 m wide, 0.15-0.65 m high)
    - {kind: plane, count: 40, origin: [3.0, -0.2, 0.15], u_axis: [0, 1, 0], v_axis: [0, 0, 1], size: [0.4, 0.5]}
agents:
  - group: robot
    count: 3
    body: {kind: unicycle, v_max: 0.5, w_max: 1.0}
    sensors:
      camera: {kind: pinhole, fx: 400, fy: 400, u0: 320, v0: 240, width: 640, height: 480, noise_px: 0.0,
               mount: {look: forward, position: [0, 0, 0.4]}}
    behaviour: servo_fov_5step
    params: {k_v: 1.5, k_w: 1.5, v_max: 0.3, w_max: 0.6, normal: [0, 0, -1], smooth: 0.2, margin_px: 40}
    # about 3 m from the target and 40-50 deg around it: the straight line of the 3-step loses the target
    init: {poses: [[0.70, 1.93, -0.55], [0.70, -1.93, 0.55], [0.75, -2.68, 0.75]]}
    goal: {pose: [0, 0, 0]}
metrics: [servo_worst_position_error, servo_worst_heading_error, fov_violations, fov_min_margin, servo_law_step, servo_settled_time]
goal: {fov_violations: max == 0, servo_worst_heading_error: <= 1 deg, servo_worst_position_error: <= 0.02 m}   # success, checked after the run (swarm.verdict)
record: {every: 1, flush_every: 200}
# as a PettingZoo env (swarm.env)
env: {reward: servo_worst_position_error, reward_scale: -1.0}
