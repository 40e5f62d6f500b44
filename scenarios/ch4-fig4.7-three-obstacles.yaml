# Fig. 4.7 (Ch. 4, second experiment): three obstacles, two beside the path and one in front of it.
# With `brod` only the front obstacle is dangerous (Fig. 4.9a) and gets a separating plane; the
# corrective commands (Fig. 4.8a) stop the vehicle before it. The operator keeps flying forward.
name: ch4-fig4.7-three-obstacles
description: Fig. 4.7, two side obstacles and one in front; only the front one is dangerous
duration: 10.0
seed: 47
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
  - { name: left,  box: { min: [1.0, 0.8, 0.0], max: [1.8, 1.3, 1.0] } }
  - { name: right, box: { min: [1.0, -1.3, 0.0], max: [1.8, -0.8, 1.0] } }
  - { name: front, box: { min: [3.2, -0.6, 0.0], max: [3.7, 0.6, 1.0] } }
disturbance: { model: none }
operator:
  model: pursuit
  path: [[0, 0, 0.5], [4.5, 0, 0.5]]
  speed: 0.8
  gains: { integral_gain: 0.1, integral_limit: 2 }   # a human keeps pushing after being held back (docs/operator.md)
physics: { rate: 1000 }
