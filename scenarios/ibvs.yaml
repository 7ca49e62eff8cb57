name: ibvs
description: a free-flying camera servos on the points of a target image
source: '004_d58e16c6768b035c.txt, IBVS: v = -lambda L^+ (s - s*)'
runtime_s: 3
seed: 0
sim: {dt: 0.05, steps: 300, executor: inprocess}
world:
  bounds: [-2, 2, -2, 2]
  landmarks:
    # the planar target: 12 points on a 0.5 m square, vertical, 1 m north of the goal camera
    - {kind: plane, count: 12, origin: [-0.25, 1.0, 0.75], u_axis: [1, 0, 0], v_axis: [0, 0, 1], size: [0.5, 0.5]}
agents:
  - group: cam
    body: {kind: free_camera, v_max: 0.5, w_max: 0.8}
    sensors:
      camera: {kind: pinhole, fx: 500, fy: 500, u0: 320, v0: 240, width: 640, height: 480, noise_px: 0.0, mount: {look: body}}
    behaviour: ibvs
    params: {lam: 1.0, depth: current, goal_depth: 1.0, goal_normal: [0, 0, 1], v_max: 0.5, w_max: 0.8}
    # (x, y, z, roll, pitch, yaw); roll -pi/2 points the camera's optical axis north
    init: {poses: [[0.25, -0.6, 1.15, -1.4708, 0.1, 0.25]]}
    goal: {pose: [0, 0, 1, -1.5708, 0, 0]}
metrics: [final_pose_error_6dof, final_rotation_error_6dof, fov_violations, lyapunov_increase]
goal: {final_pose_error_6dof: <= 0.01 m, final_rotation_error_6dof: <= 1 deg, fov_violations: max == 0}   # success, checked after the run (swarm.verdict)
record: {every: 1, flush_every: 100}
# as a PettingZoo env (swarm.env)
env: {reward: final_pose_error_6dof, reward_scale: -1.0}
