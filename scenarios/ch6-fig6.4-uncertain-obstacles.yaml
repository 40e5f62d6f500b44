# Fig. 6.4 (Ch. 6, second experiment): as Fig. 6.2, plus uncertain obstacles: each obstacle's
# [position; velocity] is known up to E(q_c0, diag(0.05^2, e^2, e^2, 0.1^2, e^2, e^2)) and its
# acceleration up to E(0, diag(0.1^2, e^2, e^2)) (6.51)-(6.52), e = 1e-3. In the simulator each
# obstacle starts at rest and moves with a bounded random acceleration |a_x| <= 0.1 m/s^2 (inside the
# modelled set). `robust` inflates each obstacle by its projected reach ellipsoid (Prop. 1).
name: ch6-fig6.4-uncertain-obstacles
description: Fig. 6.4, disturbance on the UAV and uncertain obstacle positions; robust MPC
duration: 10.0
seed: 64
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
    motion:                                      # (6.51)-(6.52), epsilon = 1e-3
      velocity: [0, 0, 0]
      acceleration_bound: [0.1, 0, 0]
      Q_state: [0.0025, 1.0e-6, 1.0e-6, 0.01, 1.0e-6, 1.0e-6]
      Q_accel: [0.01, 1.0e-6, 1.0e-6]
  - name: b
    vertices: [[0.8, -0.7, 0], [1.4, -0.7, 0], [1.3, -1.3, 0], [0.9, -1.3, 0],
               [0.8, -0.7, 1], [1.4, -0.7, 1], [1.3, -1.3, 1], [0.9, -1.3, 1]]
    motion:                                      # (6.51)-(6.52), epsilon = 1e-3
      velocity: [0, 0, 0]
      acceleration_bound: [0.1, 0, 0]
      Q_state: [0.0025, 1.0e-6, 1.0e-6, 0.01, 1.0e-6, 1.0e-6]
      Q_accel: [0.01, 1.0e-6, 1.0e-6]
  - name: c                                      # second pair moved by -0.9 m in y: blocks y = 0
    vertices: [[2.6, 0.4, 0], [3.2, 0.4, 0], [3.1, -0.2, 0], [2.7, -0.2, 0],
               [2.6, 0.4, 1], [3.2, 0.4, 1], [3.1, -0.2, 1], [2.7, -0.2, 1]]
    motion:                                      # (6.51)-(6.52), epsilon = 1e-3
      velocity: [0, 0, 0]
      acceleration_bound: [0.1, 0, 0]
      Q_state: [0.0025, 1.0e-6, 1.0e-6, 0.01, 1.0e-6, 1.0e-6]
      Q_accel: [0.01, 1.0e-6, 1.0e-6]
  - name: d
    vertices: [[2.6, -1.6, 0], [3.2, -1.6, 0], [3.1, -2.2, 0], [2.7, -2.2, 0],
               [2.6, -1.6, 1], [3.2, -1.6, 1], [3.1, -2.2, 1], [2.7, -2.2, 1]]
    motion:                                      # (6.51)-(6.52), epsilon = 1e-3
      velocity: [0, 0, 0]
      acceleration_bound: [0.1, 0, 0]
      Q_state: [0.0025, 1.0e-6, 1.0e-6, 0.01, 1.0e-6, 1.0e-6]
      Q_accel: [0.01, 1.0e-6, 1.0e-6]
disturbance:
  model: random
  center: [0, 0, 0]
  shape: [0.75, 0.19, 1.47]
  seed: 64
operator:                                        # aims for the opening (y = -0.9) between c and d
  model: pursuit
  path: [[0, 0, 0.5], [1.9, 0, 0.5], [2.4, -0.9, 0.5], [4.5, -0.9, 0.5]]
  speed: 0.8
  gains: { integral_gain: 0.1, integral_limit: 2 }   # a human keeps pushing after being held back (docs/operator.md)
physics: { rate: 1000 }
goal: { position: [4.2, -0.9, 0.5], tolerance: 0.3 }
