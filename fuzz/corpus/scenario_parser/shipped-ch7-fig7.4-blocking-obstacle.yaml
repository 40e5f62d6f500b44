# Fig. 7.4 (Ch. 7.4.1, second experiment): one obstacle blocks the path and the operator holds full
# forward acceleration into it (the adversarial version of Fig. 4.7). `terminal` must stop the vehicle
# before the obstacle; unlike Ch. 4 it corrects throughout the flight (Fig. 7.5a vs 4.8a).
# Ts = 30 ms, limits (7.32)-(7.34); compare with `brod` (Ch. 4) and the default method.
name: ch7-fig7.4-blocking-obstacle
description: Fig. 7.4, a blocking obstacle, operator at full forward acceleration; the vehicle must stop
duration: 8.0
seed: 74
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
  - { name: block, box: { min: [3.0, -0.75, 0.0], max: [3.5, 0.75, 1.0] } }
disturbance: { model: none }
operator:
  model: constant
  constant: [2, 0, 0]                            # full forward acceleration, held
physics: { rate: 1000 }
