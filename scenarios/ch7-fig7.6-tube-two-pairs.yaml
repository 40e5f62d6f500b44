# Fig. 7.6 (Ch. 7.4.2, first experiment): two pairs, the second blocking the straight path (layout of
# Fig. 5.6). Ellipsoidal tube MPC (7.31) with K = [2.02 I, 2.81 I], k_eps = 3000: the RPI sets stay
# inside the polytopic safe region for any disturbance in E(0, diag(0.75, 0.75, 1.47)) (7.35). The
# simulator applies the worst case inside that set (pushing towards the nearest obstacle).
# Ts = 33 ms, |u| <= 3, |v| <= 1.5.
name: ch7-fig7.6-tube-two-pairs
description: Fig. 7.6, two pairs blocked, worst-case disturbance inside the modelled set; tube MPC
duration: 10.0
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
  model: worst_case
  center: [0, 0, 0]
  shape: [0.75, 0.75, 1.47]
  seed: 76
operator:                                        # aims for the opening (y = -0.9) between c and d
  model: pursuit
  path: [[0, 0, 0.5], [1.9, 0, 0.5], [2.4, -0.9, 0.5], [4.5, -0.9, 0.5]]
  speed: 0.8
  gains: { integral_gain: 0.1, integral_limit: 2 }   # a human keeps pushing after being held back (docs/operator.md)
physics: { rate: 1000 }
goal: { position: [4.2, -0.9, 0.5], tolerance: 0.3 }
