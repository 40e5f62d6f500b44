# Fig. 5.3 / 5.4 (Ch. 5, first experiment): two pairs of trapezoidal obstacles (the dashed trapezoids
# of the figures) with the straight path open between them. `svm` (Fig. 5.3) puts a plane for every
# undesirable set and blocks the way; `reach` (Fig. 5.4) only separates the reachable ones, with the
# reach set at the planned position as target point, and removes most corrections (Fig. 5.5a).
# b_u of (5.17); Ch. 5 gives no velocity box: that of Ch. 6 (6.49), same lab. d_s = 10 cm, 40 Hz.
name: ch5-fig5.4-two-pairs
description: Fig. 5.3/5.4, two pairs of obstacles, straight path open; svm vs reach
duration: 9.0
seed: 54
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
  - name: c
    vertices: [[2.6, 0.7, 0], [3.2, 0.7, 0], [3.1, 1.3, 0], [2.7, 1.3, 0],
               [2.6, 0.7, 1], [3.2, 0.7, 1], [3.1, 1.3, 1], [2.7, 1.3, 1]]
  - name: d
    vertices: [[2.6, -0.7, 0], [3.2, -0.7, 0], [3.1, -1.3, 0], [2.7, -1.3, 0],
               [2.6, -0.7, 1], [3.2, -0.7, 1], [3.1, -1.3, 1], [2.7, -1.3, 1]]
disturbance: { model: none }
operator:
  model: pursuit
  path: [[0, 0, 0.5], [4.5, 0, 0.5]]
  speed: 0.8
  gains: { integral_gain: 0.1, integral_limit: 2 }   # a human keeps pushing after being held back (docs/operator.md)
physics: { rate: 1000 }
goal: { position: [4.2, 0, 0.5], tolerance: 0.3 }
