name: visual_memory_nav_omni
description: follows a taught route with an omnidirectional (bearing) camera
source: 000_591438af36df7527.txt, "Long-term navigation from a visual memory"
runtime_s: 20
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
      # 1D omnidirectional camera as in the seed (1024 px around 360 deg: 0.5 px = 0.0031 rad of noise)
      bearing: {kind: bearing, noise: 0.0, width: 1024, height: 192, mount_height: 0.4}
    behaviour: visual_memory_nav
    params: {camera: bearing, k_c: 1.0, k_t: 1.0, k_m: 2.0, v_max: 0.3, v_min: 0.05, sigma: 0.3, d_min: 0.6, eps_rise: 0.12, eps_window: 5}
    # eps_rise in panorama px (163 px/rad): the pinhole scenario's 0.3 px at fx = 400 is the same 0.75 mrad;
    # eps_window 5 (running median): with 0.5 px one noisy epsilon stopped the robot 53 cm early (measured)
    # starts 5 cm behind the first key pose, 5 cm to its left, turned 3 deg
    init: {poses: [[-3.05, -1.95, 0.05]]}
    # the taught route: straight 1.2 m, a 2 m-radius left turn of 86 deg, straight 1.8 m; key images every 0.6 m
    goal: {path: [[-3.0, -2.0, 0.0], [-2.4, -2.0, 0.0], [-1.8, -2.0, 0.0], [-1.209, -1.911, 0.3], [-0.671, -1.651, 0.6], [-0.233, -1.243, 0.9], [0.064, -0.725, 1.2], [0.195, -0.141, 1.5], [0.237, 0.457, 1.5], [0.28, 1.056, 1.5], [0.322, 1.654, 1.5]]}
metrics: [servo_worst_position_error, servo_worst_heading_error, servo_law_step, servo_route_deviation]
goal: {servo_worst_position_error: <= 0.02 m, servo_route_deviation: max <= 0.3 m}   # success, checked after the run (swarm.verdict)
record: {every: 1, flush_every: 200}
# as a PettingZoo env (swarm.env)
env: {reward: servo_worst_position_error, reward_scale: -1.0}
