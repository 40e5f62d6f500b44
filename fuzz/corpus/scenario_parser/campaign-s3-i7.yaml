# campaign 3 run 7: moving_crossing, pilot full_acceleration
# written by safeteleop::io::write_scenario (docs/scenario-format.md)
name: "c3-i7-moving_crossing"
description: "campaign 3 run 7: moving_crossing, pilot full_acceleration"
duration: 8
seed: 16393961507643560470
vehicle:
  model: double_integrator
  radius: 0.24535428953561494
  initial: { position: [0, 0, 1.17440434429716], velocity: [1.44054039695494, 0, 0] }
limits:
  acceleration: { lower: [-2.3727798725156175, -1.8237833172401716, -2.141561203024759], upper: [2.3727798725156175, 1.8237833172401716, 2.141561203024759] }
  velocity: { lower: [-1.6839206671173277, -0.44896549637240213, -0.5192779431079814], upper: [1.6839206671173277, 0.44896549637240213, 0.5192779431079814] }
assist:
  method: guarded
  rate: 40
  horizon: 1.35
  safety_distance: 0.14900665295806714
  disturbance: { center: [0, 0, 0], shape: [0, 0, 0] }
  state_uncertainty: { center: [0, 0, 0, 0, 0, 0], shape: [0, 0, 0, 0, 0, 0] }
  predictor: hold
  predictor_time_constant: 0.5
  deadline_us: 0
  max_obstacles: 64
  max_vertices_per_obstacle: 32
  max_halfspaces_per_obstacle: 32
obstacles:
  - name: "crosser0"
    halfspaces:
      A: [[1.1432137127355622, 0, 0], [-1.1432137127355622, -0, -0], [0, 0.5720112403565487, 0], [-0, -0.5720112403565487, -0], [0, 0, 0.7220072142216074], [-0, -0, -0.7220072142216074]]
      b: [7.091215599797909, -6.69680994019261, -1.6252970059541352, 1.8226393471465168, 0.9724736835986264, -0.7233831343928654]
    motion:
      velocity: [0, 0.28425633922792, 0]
      acceleration_bound: [0.18457148233817128, 0.18457148233817128, 0]
      Q_state: [0, 0, 0, 0, 0, 0]
      Q_accel: [0.10219989627752962, 0.10219989627752962, 0]
disturbance:
  model: none
  seed: 0
operator:
  model: constant
  constant: [2.3727798725156175, 0, 0]
  seed: 841
sensor_noise: { center: [0, 0, 0, 0, 0, 0], shape: [0, 0, 0, 0, 0, 0], seed: 0 }
physics: { rate: 1000 }
