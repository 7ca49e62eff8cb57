# Issue 9 (000_591438af36df7527.txt, "Multi robot control with flying camera (H)"). Variants by --set:
#   robots 4..12: agents[1].count=N together with agents[0].sensors.camera.goal_formation=[[x, y, th], ...] (N rows)
#     square: [[0.6,0.6,0],[-0.6,0.6,1.57],[-0.6,-0.6,3.14],[0.6,-0.6,-1.57]]
#     line:   [[-0.9,0,1.57],[-0.3,0,1.57],[0.3,0,1.57],[0.9,0,1.57]]
#     vee:    [[0,0.6,0],[-0.4,0.2,0.5],[0.4,0.2,-0.5],[-0.8,-0.2,1],[0.8,-0.2,-1]]
#   moving camera (the law composed with a scripted flight that owns the camera's action):
#     agents[0].behaviour=[flying_camera_formation,scripted_flight] agents[0].params={}
#     then camera drifting: agents[0].params.scripted_flight.velocity=[0.2,0.1,0.0] agents[0].params.scripted_flight.period=12
#          camera yawing:   agents[0].params.scripted_flight.yaw_rate=0.35
#   pixel noise:     agents[0].sensors.camera.noise_px=0.5 agents[0].params.eps_rho=0.003
#   rendered image:  agents[0].sensors.camera.render=true agents[0].params.detect=image
# The camera keeps the height of its goal pose (the desired image's): the deck's constrained H has h33 = 1.
name: flying_camera_formation
description: a flying camera drives 6 robots into a formation it sees
source: 000_591438af36df7527.txt, "Multi robot control with flying camera (H)"
runtime_s: 10
seed: 0
sim: {dt: 0.1, steps: 400, executor: inprocess}
world:
  bounds: [-3, 3, -3, 3]
  descriptor_dim: 32
comms: {range: 5.0, loss: 0.0, latency: 0}
agents:
  - group: camera
    count: 1
    body: {kind: flying_camera, v_max: 1.0, w_max: 1.0}
    sensors:
      camera:
        kind: formation_markers
        group: robot
        fx: 500
        fy: 500
        u0: 320
        v0: 240
        width: 640
        height: 480
        mount: {look: down}
        noise_px: 0.0
        code_dim: 32
        # the layout the image of the desired configuration is taken of (x, y, theta per robot)
        goal_formation: [[0.8, 0.0, 1.5708], [0.4, 0.69, 3.1416], [-0.4, 0.69, 3.1416],
                         [-0.8, 0.0, -1.5708], [-0.4, -0.69, 0.0], [0.4, -0.69, 0.0]]
    behaviour: flying_camera_formation
    params: {k_v: 0.8, k_w: 2.0, height_gain: 3.0, eps_rho: 0.0015}
    init: {poses: [[0.2, -0.1, 3.5, 0.3]]}
    goal: {pose: [0.0, 0.0, 3.5, 0.0]}
  - group: robot
    count: 6
    body: {kind: unicycle, v_max: 0.5, w_max: 2.0}
    behaviour: formation_robot
    params: {v_max: 0.5, w_max: 2.0}
    # The robots are blind: the camera decides. A compass and wheel odometry give a learning
    # policy (swarm.env) something of its own beside the camera's commands; the law ignores them.
    sensors: {compass: {noise: 0.01}, odometry: {}}
    init:
      random: {low: [-1.1, -0.9, -3.14159], high: [1.1, 0.9, 3.14159], min_separation: 0.3}
metrics: [formation_shape_error, formation_orientation_error, formation_scale]
goal: {formation_orientation_error: <= 2 deg, formation_shape_error: <= 2 %}   # success, checked after the run (swarm.verdict)
record: {every: 1, flush_every: 100}
# as a PettingZoo env (swarm.env)
env: {learners: [robot], reward: formation_shape_error, reward_scale: -1.0}
