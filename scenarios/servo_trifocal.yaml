name: servo_trifocal
description: an omnidirectional robot servos by the 1D trifocal tensor
source: 000_591438af36df7527.txt, "Visual control - TT based"
runtime_s: 2
seed: 0
sim: {dt: 0.1, steps: 400, executor: inprocess}
world:
  bounds: [-8, 8, -7, 7]
  descriptor_dim: 32
  landmarks:
    - {kind: walls, count: 40, low: [-7.0, -6.0, 0.0], high: [7.0, 6.0, 2.0]}
  # textured walls on the landmarks' rectangle, for the rendered panoramas (bearing sensor
  # render: true, params.features: image); unused by the default (bearing) run
  planes:
    - {kind: wall, p0: [-7, -6], p1: [7, -6], height: 2.5, seed: 11, texels_per_metre: 40}
    - {kind: wall, p0: [7, -6], p1: [7, 6], height: 2.5, seed: 12, texels_per_metre: 40}
    - {kind: wall, p0: [7, 6], p1: [-7, 6], height: 2.5, seed: 13, texels_per_metre: 40}
    - {kind: wall, p0: [-7, 6], p1: [-7, -6], height: 2.5, seed: 14, texels_per_metre: 40}
agents:
  - group: robot
    count: 1
    body: {kind: unicycle, v_max: 0.5, w_max: 0.6}
    sensors:
      # 1024 px around 360 deg: 0.5 px of noise is 0.5 * 2 pi / 1024 = 0.0031 rad.
      # Rendered case (1024 x 192 cylindrical panoramas; the deck's are 1024 x 768, only columns matter):
      #   --set agents[0].sensors.bearing.render=true --set agents[0].params.features=image
      bearing: {kind: bearing, noise: 0.0, width: 1024, height: 192, mount_height: 0.5, image_noise: 2.0}
    behaviour: servo_trifocal
    params: {tau: 25.0, T_N: 5.0, T_h: 0.002}
    init:
      poses: [[-4.0, 1.5, -0.2]]
    goal: {pose: [0, 0, 0]}
metrics: [servo_mean_position_error, servo_mean_heading_error, servo_settled_time, servo_switches, servo_last_switch]
goal: {servo_mean_heading_error: <= 1 deg, servo_mean_position_error: <= 0.02 m}   # success, checked after the run (swarm.verdict)
record: {every: 1, flush_every: 100}
# as a PettingZoo env (swarm.env)
env: {reward: servo_mean_position_error, reward_scale: -1.0}
