# Fig. 6.2 (Ch. 6, first experiment): two pairs, the second blocking the straight path (layout of
# Fig. 5.6); the vehicle is subject to a disturbance w in E(0, Q_w), Q_w = diag(0.75, 0.19, 1.47)
# (6.50). `robust` (6.47) keeps the state-deviation sets off the separating planes (Fig. 6.2b,d,f).
# The simulator applies a random disturbance inside the same (modelled) set, on the double integrator
# so that the truth matches the model. Ts = 30 ms, 1.5 s, limits (6.48)-(6.49), d_s = 10 cm.
name: ch6-fig6.2-disturbance
description: Fig. 6.2, two pairs blocked, disturbance inside E(0, diag(0.75, 0.19, 1.47)); robust MPC
duration: 10.0
seed: 62
vehicle:
  model: double_integrator
  radius: 0.3
  initial: { position: [0, 0, 0.5], velocity: [0, 0, 0] }
limits:                                          # (6.49)
  acceleration: { lower: [-2, -0.5, -2], upper: [2, 0.5, 2] }
  velocity:     { lower: [-1.5, -0.5, -1.5], upper: [1.5, 0.5, 1.5] }
assist:
  method: robust
  rate: 33.333333333333336                       # Ts = 30 ms
  horizon: 1.5
  safety_distance: 0.1
  disturbance: { center: [0, 0, 0], shape: [0.75, 0.19, 1.47] }   # (6.50)
obstacles:
  - name: a
    vertices: [[0.8, 0.7, 0], [1.4, 0.7, 0], [1.3, 1.3, 0], [0.9, 1.3, 0],
               [0.8, 0.7, 1], [1.4, 0.7, 1], [1.3, 1.3, 1], [0.9, 1.3, 1]]
  - name: b
    vertices: [[0.8, -0.7, 0], [1.4, -0.7, 0], [1.3, -1.3, 0], [0.9, -1.3, 0],
               [0.8, -0.7, 1], [1.4, -0.7, 1], [1.3, -1.3, 1], [0.9, -1.3, 1]]
  - name: c                                      # second pair moved by -0.9 m in y: blocks y = 0
    vertices: [[2.6, 0.4, 0], [3.2, 0.4, 0], [3.1, -0.2, 0], [2.7, -0.2, 0],
               [2.6, 0.4, 1], [3.2, 0.4, 1], [3.1, -0.2, 1], [2.7, -0.2, 1]]
  - name: d
    vertices: [[2.6, -1.6, 0], [3.2, -1.6, 0], [3.1, -2.2, 0], [2.7, -2.2, 0],
               [2.6, -1.6, 1], [3.2, -1.6, 1], [3.1, -2.2, 1], [2.7, -2.2, 1]]
disturbance:
  model: random
  center: [0, 0, 0]
  shape: [0.75, 0.19, 1.47]
  seed: 62
operator:                                        # aims for the opening (y = -0.9) between c and d
  model: pursuit
  path: [[0, 0, 0.5], [1.9, 0, 0.5], [2.4, -0.9, 0.5], [4.5, -0.9, 0.5]]
  speed: 0.8
  gains: { integral_gain: 0.1, integral_limit: 2 }   # a human keeps pushing after being held back (docs/operator.md)
physics: { rate: 1000 }
goal: { position: [4.2, -0.9, 0.5], tolerance: 0.3 }
