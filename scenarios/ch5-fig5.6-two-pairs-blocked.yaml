# Fig. 5.6 (Ch. 5, second experiment): the second pair moved in y so that it blocks the straight path;
# the opening is between c and d (y from -1.6 to -0.2 m). The operator aims for the opening; the
# `reach` corrections (Fig. 5.7a) keep the minimum safe distance at the corners while interfering as
# little as possible. Limits (5.17) / (6.49), d_s = 10 cm, 40 Hz, 1.5 s.
name: ch5-fig5.6-two-pairs-blocked
description: Fig. 5.6, the second pair moved in y to block the straight path; reach guides through the opening
duration: 10.0
seed: 56
vehicle:
  model: omnicopter
  radius: 0.3
  initial: { position: [0, 0, 0.5], velocity: [0, 0, 0] }
limits:
  acceleration: { lower: [-2, -0.5, -2], upper: [2, 0.5, 2] }
  velocity:     { lower: [-1.5, -0.5, -1.5], upper: [1.5, 0.5, 1.5] }
assist:
  method: reach
  rate: 40
  horizon: 1.5
  safety_distance: 0.1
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
disturbance: { model: none }
operator:                                        # aims for the opening (y = -0.9) between c and d
  model: pursuit
  path: [[0, 0, 0.5], [1.9, 0, 0.5], [2.4, -0.9, 0.5], [4.5, -0.9, 0.5]]
  speed: 0.8
  gains: { integral_gain: 0.1, integral_limit: 2 }   # a human keeps pushing after being held back (docs/operator.md)
physics: { rate: 1000 }
goal: { position: [4.2, -0.9, 0.5], tolerance: 0.3 }
