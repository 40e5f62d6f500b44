# Fig. 7.6 (Ch. 7.4.2, first experiment): two pairs, the second blocking the straight path (layout of
# Fig. 5.6, widened for the tube: see below). Ellipsoidal tube MPC (7.31) with K = [2.02 I, 2.81 I], k_eps = 3000: the RPI sets stay
# inside the polytopic safe region for any disturbance in E(0, diag(0.75, 0.75, 1.47)) (7.35). The
# simulator applies the worst case inside that set (pushing towards the nearest obstacle).
# Ts = 33 ms, |u| <= 3, |v| <= 1.5.
name: ch7-fig7.6-tube-two-pairs
description: Fig. 7.6, two pairs blocked, worst-case disturbance inside the modelled set; tube MPC
duration: 15.0
seed: 76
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
obstacles:                                       # the Fig. 5.6 layout widened (docs/experiments.md):
  - name: a                                      # the gaps are 2.0 m, more than the 2 (R + d_s + 0.43 m)
    vertices: [[0.8, 1.0, 0], [1.4, 1.0, 0], [1.3, 1.6, 0], [0.9, 1.6, 0],     # = 1.66 m the tube needs
               [0.8, 1.0, 1], [1.4, 1.0, 1], [1.3, 1.6, 1], [0.9, 1.6, 1]]
  - name: b
    vertices: [[0.8, -1.0, 0], [1.4, -1.0, 0], [1.3, -1.6, 0], [0.9, -1.6, 0],
               [0.8, -1.0, 1], [1.4, -1.0, 1], [1.3, -1.6, 1], [0.9, -1.6, 1]]
  - name: c                                      # blocks y = 0
    vertices: [[3.0, 0.4, 0], [3.6, 0.4, 0], [3.5, -0.2, 0], [3.1, -0.2, 0],
               [3.0, 0.4, 1], [3.6, 0.4, 1], [3.5, -0.2, 1], [3.1, -0.2, 1]]
  - name: d
    vertices: [[3.0, -2.2, 0], [3.6, -2.2, 0], [3.5, -2.8, 0], [3.1, -2.8, 0],
               [3.0, -2.2, 1], [3.6, -2.2, 1], [3.5, -2.8, 1], [3.1, -2.8, 1]]
disturbance:
  model: worst_case
  center: [0, 0, 0]
  shape: [0.75, 0.75, 1.47]
  seed: 76
operator:                                        # aims for the opening (y = -1.2) between c and d
  model: pursuit
  path: [[0, 0, 0.5], [2.0, 0, 0.5], [2.6, -1.2, 0.5], [4.8, -1.2, 0.5]]
  speed: 0.8
  gains: { integral_gain: 0.1, integral_limit: 2 }   # a human keeps pushing after being held back (docs/operator.md)
physics: { rate: 1000 }
goal: { position: [4.5, -1.2, 0.5], tolerance: 0.3 }
