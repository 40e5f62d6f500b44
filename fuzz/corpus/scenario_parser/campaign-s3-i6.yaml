# campaign 3 run 6: overhead_beam, pilot pursuit
# written by safeteleop::io::write_scenario (docs/scenario-format.md)
name: "c3-i6-overhead_beam"
description: "campaign 3 run 6: overhead_beam, pilot pursuit"
duration: 8
seed: 2493001065868230072
vehicle:
  model: double_integrator
  radius: 0.3438703809361626
  initial: { position: [0, 0, 1.4039543668622652], velocity: [0.05032394770630191, 0, 0] }
limits:
  acceleration: { lower: [-1.8050636510177105, -0.9527775086283048, -2.0497083808031107], upper: [1.8050636510177105, 0.9527775086283048, 2.0497083808031107] }
  velocity: { lower: [-1.4079496477938145, -0.7431664567300779, -1.4763725350919321], upper: [1.4079496477938145, 0.7431664567300779, 1.4763725350919321] }
assist:
  method: guarded
  rate: 40
  horizon: 1.025
  safety_distance: 0.0984544968326743
  disturbance: { center: [0, 0, 0], shape: [0, 0, 0] }
  state_uncertainty: { center: [0, 0, 0, 0, 0, 0], shape: [0, 0, 0, 0, 0, 0] }
  predictor: hold
  predictor_time_constant: 0.5
  deadline_us: 0
  max_obstacles: 64
  max_vertices_per_obstacle: 32
  max_halfspaces_per_obstacle: 32
obstacles:
  - name: "beam"
    points: [[3.60243558024284, -4, 1.4228894787758914], [3.9024355802428397, -4, 1.4228894787758914], [3.60243558024284, 4, 1.4228894787758914], [3.9024355802428397, 4, 1.4228894787758914], [3.60243558024284, -4, 1.8228894787758914], [3.9024355802428397, -4, 1.8228894787758914], [3.60243558024284, 4, 1.8228894787758914], [3.9024355802428397, 4, 1.8228894787758914], [3.86387474748169, 2.899503554167064, 1.6415424177211986], [3.786153984066935, 0.5909402272538791, 1.4901341525574903], [3.620349425694392, -1.839747000214747, 1.5102364169080933]]
disturbance:
  model: none
  seed: 0
operator:
  model: pursuit
  path: [[0, 0, 1.4039543668622652], [3.60243558024284, 0, 1.6228894787758914], [8.60243558024284, 0, 1.7228894787758915]]
  speed: 1.1631052081865372
  seed: 66
sensor_noise: { center: [0, 0, 0, 0, 0, 0], shape: [0, 0, 0, 0, 0, 0], seed: 0 }
physics: { rate: 1000 }
goal: { position: [8.60243558024284, 0, 1.7228894787758915], tolerance: 0.3 }
