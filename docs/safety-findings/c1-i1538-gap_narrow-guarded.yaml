# safeteleop campaign collision: campaign 1 run 1538: gap_narrow, pilot pursuit
# replay: safeteleop run collisions/c1-i1538-gap_narrow-guarded.yaml --no-timing
# written by safeteleop::io::write_scenario (docs/scenario-format.md)
name: "c1-i1538-gap_narrow"
description: "campaign 1 run 1538: gap_narrow, pilot pursuit"
duration: 6
seed: 6846031503038662617
vehicle:
  model: double_integrator
  radius: 0.22588784038828918
  initial: { position: [0, -0.42138648045629745, 1.2442510314677542], velocity: [0.8360219577593752, 0, 0] }
limits:
  acceleration: { lower: [-2.45490277818959, -0.7118839031554893, -1.7639730036955394], upper: [2.45490277818959, 0.7118839031554893, 1.7639730036955394] }
  velocity: { lower: [-1.6950529964043872, -0.4970157637086147, -1.4062572731246576], upper: [1.6950529964043872, 0.4970157637086147, 1.4062572731246576] }
assist:
  method: guarded
  rate: 30
  horizon: 1.3666666666666667
  safety_distance: 0.052577527357860435
  disturbance: { center: [0, 0, 0], shape: [0, 0, 0] }
  state_uncertainty: { center: [0, 0, 0, 0, 0, 0], shape: [0, 0, 0, 0, 0, 0] }
  predictor: hold
  predictor_time_constant: 0.5
  deadline_us: 0
  max_obstacles: 64
  max_vertices_per_obstacle: 32
  max_halfspaces_per_obstacle: 32
  brod_box_refinement: true
obstacles:
  - name: "wall_a"
    halfspaces:
      A: [[0.8802596182603564, 0, 0], [-0.8802596182603564, -0, -0], [0, 0.7443347267451079, 0], [-0, -0.7443347267451079, -0], [0, 0, 0.7766769191741326], [-0, -0, -0.7766769191741326]]
      b: [5.63957021562061, -5.375492330142503, 0.0167515301327713, 2.9773389069804317, 2.9384871204274274, 0]
  - name: "wall_b"
    vertices: [[6.1067124046494445, 0.18919065785337708, 0], [6.406712404649445, 0.18919065785337708, 0], [6.1067124046494445, 4, 0], [6.406712404649445, 4, 0], [6.1067124046494445, 0.18919065785337708, 3.7834098682268325], [6.406712404649445, 0.18919065785337708, 3.7834098682268325], [6.1067124046494445, 4, 3.7834098682268325], [6.406712404649445, 4, 3.7834098682268325]]
disturbance:
  model: none
  seed: 0
operator:
  model: pursuit
  path: [[0, -0.42138648045629745, 1.2442510314677542], [4.6067124046494445, 0.10584801507101482, 1.2442510314677542], [10.106712404649445, 0.10584801507101482, 1.2442510314677542]]
  speed: 1.5935883276035403
  seed: 495
sensor_noise: { center: [0, 0, 0, 0, 0, 0], shape: [0, 0, 0, 0, 0, 0], seed: 0 }
physics: { rate: 1000 }
goal: { position: [10.106712404649445, 0.10584801507101482, 1.2442510314677542], tolerance: 0.3 }
