name: uav_adaptive_tracking
description: a quadrotor tracks an image sequence, learning its depth
source: 001_36124d192e7166e5.txt, section V (circle r = 1 at height 5, adaptive rho and b)
runtime_s: 50
seed: 0
sim: {dt: 0.01, steps: 10000, substeps: 1, executor: inprocess}
world:
  landmarks:
    # the planar target of sec. V: four corners of a square and its centre, on the ground z = 0
    - kind: points
      points: [[-0.5, -0.5, 0.0], [0.5, -0.5, 0.0], [0.5, 0.5, 0.0], [-0.5, 0.5, 0.0], [0.0, 0.0, 0.0]]
  bounds: [-6, 6, -6, 6]
agents:
  - group: uav
    count: 1
    body: {kind: quadrotor, mass: 1.5, inertia: [0.4, 0.4, 0.6], gravity: 10.0, input: thrust_rate,
           thrust_rate_max: 1000.0, torque_max: 100.0}
    sensors:
      # the paper's camera frame is its body frame with e3 down: the framework's 'down' mount
      # white image noise: --set agents[0].sensors.camera.noise_px=1.0 (pixels, std)
      camera: {kind: pinhole, fx: 300, fy: 300, u0: 800, v0: 600, width: 1600, height: 1200,
               mount: {look: down}, noise_px: 0.0}
      imu: {kind: imu}
    behaviour: uav_adaptive
    # Sec. V gains. The published set (k1 = 2.5, variant: paper) loses the target within 1 s
    # from this start: run it with --set agents[0].params.variant=paper --set agents[0].params.k1=2.5
    # (see agents/servo/uav_adaptive.py and benchmarks/bench_uav.py). The default is the
    # corrected run: k1 = 1.0, eq (26) sign fixed, Omega^v' fed forward in (26), adaptation gains
    # raised once |delta1| < 0.05.
    params: {k1: 1.0, k2: 1.2, k3: 2.0, k4: 2.5, k5: 1.0, gamma1: 0.0025, gamma2: 0.0125,
             rho_hat0: 0.25, period: 10.0, harmonics: 2, variant: corrected,
             gamma1_boost: 8.0, gamma2_boost: 0.1, boost_below: 0.05, omega_v_feedforward: true}
    init: {poses: [[5.0, 4.0, 12.0, 0.0]]}   # hovering at (5, 4, 12), sec. V
    goal:
      # the reference image at F* (3 m above the target, b = 3, rho = 1/3)
      reference: [0.0, 0.0, 3.0, 0.0]
      # the desired image sequence: one turn of the circle of radius 1 centred at (0, 0, 5),
      # sampled every period/12 s from t = 0
      path:
      - [1.000000, 0.000000, 5.0, 0.0]
      - [0.866025, 0.500000, 5.0, 0.0]
      - [0.500000, 0.866025, 5.0, 0.0]
      - [0.000000, 1.000000, 5.0, 0.0]
      - [-0.500000, 0.866025, 5.0, 0.0]
      - [-0.866025, 0.500000, 5.0, 0.0]
      - [-1.000000, 0.000000, 5.0, 0.0]
      - [-0.866025, -0.500000, 5.0, 0.0]
      - [-0.500000, -0.866025, 5.0, 0.0]
      - [-0.000000, -1.000000, 5.0, 0.0]
      - [0.500000, -0.866025, 5.0, 0.0]
      - [0.866025, -0.500000, 5.0, 0.0]
metrics: [uav_tracking_error, uav_rho_rel_error, uav_b_rel_error]
goal: {uav_b_rel_error: <= 0.02, uav_rho_rel_error: <= 0.02, uav_tracking_error: <= 0.05 m}   # success, checked after the run (swarm.verdict)
record: {every: 5, flush_every: 200}
# as a PettingZoo env (swarm.env)
env: {reward: uav_tracking_error, reward_scale: -1.0}
