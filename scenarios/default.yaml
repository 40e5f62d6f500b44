# The README's first command: a short, visually clear flight. A corridor (two 4.3 m walls) ends in a
# wall; the operator model flies straight down the corridor at 1 m/s and into the end wall. The
# assistant (default method) lets it fly untouched along the corridor and stops it before the wall.
# The end wall touches both corridor walls (allowed: the loader only warns).
name: default
description: Corridor with an end wall; the operator flies straight into the wall
duration: 8.0
seed: 1
vehicle:
  model: double_integrator
  radius: 0.3
  initial: { position: [0, 0, 0.5], velocity: [0, 0, 0] }
limits:
  acceleration: { lower: [-2, -0.5, -2], upper: [2, 0.5, 2] }
  velocity:     { lower: [-1.5, -0.5, -1.5], upper: [1.5, 0.5, 1.5] }
assist:
  method: default
  rate: 30
  horizon: 1.5
  safety_distance: 0.1
obstacles:
  - { name: wall_left,  box: { min: [0.0, 0.9, 0.0], max: [4.3, 1.1, 1.5] } }
  - { name: wall_right, box: { min: [0.0, -1.1, 0.0], max: [4.3, -0.9, 1.5] } }
  - { name: end_wall,   box: { min: [4.0, -0.9, 0.0], max: [4.3, 0.9, 1.5] } }
disturbance: { model: none }
operator:
  model: pursuit
  path: [[0, 0, 0.5], [6, 0, 0.5]]
  speed: 1.0
  gains: { integral_gain: 0.1, integral_limit: 2 }   # a human keeps pushing after being held back (docs/operator.md)
physics: { rate: 1000 }
