name: visual_memory_nav
description: a robot follows a taught route from its key images
source: 000_591438af36df7527.txt, "Long-term navigation from a visual memory"
runtime_s: 6
seed: 0
sim: {dt: 0.05, steps: 700, executor: inprocess}
world:
  bounds: [-5, 3, -4, 4]
  landmarks:
    # textured room: points on the four walls, 0-1.5 m high
    - {kind: walls, count: 600, low: [-5, -4, 0.0], high: [3, 4, 1.5]}
    # clutter away from the route (furniture), so no view sees a single plane (F would degenerate)
    - {kind: box, count: 80, low: [-4.5, -3.8, 0.0], high: [2.5, -2.7, 1.5]}
    - {kind: box, count: 80, low: [1.0, -3.8, 0.0], high: [2.8, 3.8, 1.5]}
    - {kind: box, count: 80, low: [-4.5, -1.2, 0.0], high: [-0.8, 3.8, 1.5]}
agents:
  - group: robot
    count: 1
    body: {kind: unicycle, v_max: 0.5, w_max: 1.0}
    sensors:
      camera: {kind: pinhole, fx: 400, fy: 400, u0: 320, v0: 240, width: 640, height: 480, noise_px: 0.0,
               mount: {look: forward, position: [0, 0, 0.4]}}
    behaviour: visual_memory_nav
    params: {k_c: 1.0, k_t: 1.0, k_m: 2.0, v_max: 0.3, v_min: 0.05, sigma: 0.3, d_min: 0.6, eps_rise: 0.3}
    # starts 5 cm behind the first key pose, 5 cm to its left, turned 3 deg
    init: {poses: [[-3.05, -1.95, 0.05]]}
    # the taught route: straight 1.2 m, a 2 m-radius left turn of 86 deg, straight 1.8 m; key images every 0.6 m
    goal: {path: [[-3.0, -2.0, 0.0], [-2.4, -2.0, 0.0], [-1.8, -2.0, 0.0], [-1.209, -1.911, 0.3], [-0.671, -1.651, 0.6], [-0.233, -1.243, 0.9], [0.064, -0.725, 1.2], [0.195, -0.141, 1.5], [0.237, 0.457, 1.5], [0.28, 1.056, 1.5], [0.322, 1.654, 1.5]]}
metrics: [servo_worst_position_error, servo_worst_heading_error, servo_law_step, servo_route_deviation]
goal: {servo_worst_position_error: <= 0.02 m, servo_route_deviation: max <= 0.3 m}   # success, checked after the run (swarm.verdict)
record: {every: 1, flush_every: 200}
# as a PettingZoo env (swarm.env)
env: {reward: servo_worst_position_error, reward_scale: -1.0}
