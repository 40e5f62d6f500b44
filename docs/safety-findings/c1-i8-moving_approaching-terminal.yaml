# safeteleop campaign collision: campaign 1 run 8: moving_approaching, pilot pursuit
# replay: safeteleop run collisions/c1-i8-moving_approaching-terminal.yaml --no-timing
# written by safeteleop::io::write_scenario (docs/scenario-format.md)
name: "c1-i8-moving_approaching"
description: "campaign 1 run 8: moving_approaching, pilot pursuit"
duration: 6
seed: 5266705631892356520
vehicle:
  model: double_integrator
  radius: 0.22145130503791813
  initial: { position: [0, 0, 1.0030925067213496], velocity: [1.1655981823621315, 0, 0] }
limits:
  acceleration: { lower: [-2.138431308802069, -1.1544083108830479, -1.7978539133982165], upper: [2.138431308802069, 1.1544083108830479, 1.7978539133982165] }
  velocity: { lower: [-1.3685960376333242, -0.7388213189651507, -0.910871937080086], upper: [1.3685960376333242, 0.7388213189651507, 0.910871937080086] }
assist:
  method: terminal
  rate: 25
  horizon: 0.88
  safety_distance: 0.08280976547471018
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
  - name: "approacher"
    box: { min: [6.629902544738817, -0.4034366967005327, 0.8389779166036765], max: [6.958131724974164, -0.0752075164651865, 1.1672070968390227] }
    motion:
      velocity: [-0.2427077647814825, 0, 0]
      acceleration_bound: [0.08875006424270276, 0.08875006424270276, 0]
      Q_state: [0, 0, 0, 0, 0, 0]
      Q_accel: [0.0236297217092516, 0.0236297217092516, 0]
disturbance:
  model: none
  seed: 0
operator:
  model: pursuit
  path: [[0, 0, 1.0030925067213496], [12, 0, 1.0030925067213496]]
  speed: 1.3710863458694138
  seed: 280
sensor_noise: { center: [0, 0, 0, 0, 0, 0], shape: [0, 0, 0, 0, 0, 0], seed: 0 }
physics: { rate: 1000 }
goal: { position: [12, 0, 1.0030925067213496], tolerance: 0.3 }
