# Fig. 7.8 (Ch. 7.4.2, second experiment): three obstacles blocking the path in front: a wall a with
# a gap below it (between a and b, y from -1.9 to 0.1), then c blocking the exit of that gap, passed
# above it (y > 0.3). Gaps and the channel between a and c are 2.0 m and 1.7 m wide, more than the
# 2 (R + d_s + 0.43 m) = 1.66 m the tube needs for this disturbance set (docs/experiments.md). The operator weaves through; tube MPC (7.31) under a random disturbance inside
# E(0, diag(0.75, 0.75, 1.47)) (7.35). Ts = 33 ms, |u| <= 3, |v| <= 1.5.
name: ch7-fig7.8-tube-three-blocking
description: Fig. 7.8, three obstacles blocking the path, random disturbance inside the modelled set; tube MPC
duration: 15.0
seed: 78
vehicle:
  model: double_integrator
  radius: 0.3
  initial: { position: [0, 0, 0.5], velocity: [0, 0, 0] }
limits:                                          # cubes of edge 6 and 3: |u| <= 3, |v| <= 1.5
  acceleration: { lower: [-3, -3, -3], upper: [3, 3, 3] }
  velocity:     { lower: [-1.5, -1.5, -1.5], upper: [1.5, 1.5, 1.5] }
assist:
  method: tube
  rate: 30.303030303030305                       # Ts = 33 ms
  horizon: 1.5
  safety_distance: 0.1
  disturbance: { center: [0, 0, 0], shape: [0.75, 0.75, 1.47] }   # (7.35)
obstacles:
  - { name: a, box: { min: [1.2, 0.1, 0.0], max: [1.7, 1.9, 1.0] } }
  - { name: b, box: { min: [1.2, -2.9, 0.0], max: [1.7, -1.9, 1.0] } }
  - { name: c, box: { min: [3.4, -2.5, 0.0], max: [3.9, 0.3, 1.0] } }
disturbance:
  model: random
  center: [0, 0, 0]
  shape: [0.75, 0.75, 1.47]
  seed: 78
operator:                                        # through the gap under a, then above c
  model: pursuit
  path: [[0, 0, 0.5], [0.6, -0.9, 0.5], [2.5, -0.9, 0.5], [2.55, 1.4, 0.5], [4.8, 1.4, 0.5]]
  speed: 0.8
  gains: { integral_gain: 0.1, integral_limit: 2 }   # a human keeps pushing after being held back (docs/operator.md)
physics: { rate: 1000 }
goal: { position: [4.5, 1.4, 0.5], tolerance: 0.3 }
