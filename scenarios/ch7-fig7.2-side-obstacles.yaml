# Fig. 7.2 (Ch. 7.4.1, first experiment): two obstacles on the two sides of the path (as Fig. 4.4);
# the operator flies through the opening. `terminal` (v[N] = 0 (7.3c), SVM region, previous
# constraints as fallback, weights 1000 -> 1 (7.4)) acts more conservatively than Ch. 4 (Fig. 7.3a
# vs 4.5a) to keep the terminal constraint feasible. Ts = 30 ms, limits (7.32)-(7.34).
name: ch7-fig7.2-side-obstacles
description: Fig. 7.2, two side obstacles; terminal constraint keeps recursive feasibility
duration: 8.0
seed: 72
vehicle:
  model: omnicopter
  radius: 0.3
  initial: { position: [0, 0, 0.5], velocity: [0, 0, 0] }
limits:                                          # (7.33), (7.34)
  acceleration: { lower: [-2, -0.3, -2], upper: [2, 0.3, 2] }
  velocity:     { lower: [-1.5, -0.3, -1.5], upper: [1.5, 0.3, 1.5] }
assist:
  method: terminal
  rate: 33.333333333333336                       # Ts = 30 ms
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
