# Fig. 4.4 (Ch. 4, first experiment): two obstacles beside a straight path. Compare `svm` (SCRF+MPC,
# Fig. 4.4a: the SVM planes block the way and cause needless corrections, Fig. 4.5a) with `brod`
# (BROD+SCRF+MPC, Fig. 4.4b: both obstacles are unreachable within the horizon, no correction).
# Limits (4.26)-(4.28), 40 Hz, 1.5 s horizon; Ch. 4 has no safety distance. Layout: docs/experiments.md.
name: ch4-fig4.4-side-obstacles
description: Fig. 4.4, two obstacles beside the path; svm intervenes, brod does not
duration: 8.0
seed: 44
vehicle:
  model: omnicopter
  radius: 0.3
  initial: { position: [0, 0, 0.5], velocity: [0, 0, 0] }
limits:                                          # (4.27), (4.28)
  acceleration: { lower: [-2, -0.3, -2], upper: [2, 0.3, 2] }
  velocity:     { lower: [-1.5, -0.3, -1.5], upper: [1.5, 0.3, 1.5] }
assist:
  method: brod
  rate: 40
  horizon: 1.5
  safety_distance: 0.0
obstacles:
  - { name: left,  box: { min: [1.5, 0.8, 0.0], max: [2.5, 1.3, 1.0] } }
  - { name: right, box: { min: [1.5, -1.3, 0.0], max: [2.5, -0.8, 1.0] } }
disturbance: { model: none }
operator:
  model: pursuit
  path: [[0, 0, 0.5], [4.5, 0, 0.5]]
  speed: 0.8
  gains: { integral_gain: 0.1, integral_limit: 2 }   # a human keeps pushing after being held back (docs/operator.md)
physics: { rate: 1000 }
goal: { position: [4.2, 0, 0.5], tolerance: 0.3 }
