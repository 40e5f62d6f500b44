# campaign 3 run 0: corridor, pilot full_acceleration
# written by safeteleop::io::write_scenario (docs/scenario-format.md)
name: "c3-i0-corridor"
description: "campaign 3 run 0: corridor, pilot full_acceleration"
duration: 8
seed: 2092789425003139053
vehicle:
  model: double_integrator
  radius: 0.2659643891317352
  initial: { position: [0, 0.25953406043669836, 1.4398807655146881], velocity: [0.10999701683824104, 0, 0] }
limits:
  acceleration: { lower: [-2.2762845887877807, -1.4879000164776701, -1.532143835869734], upper: [2.2762845887877807, 1.4879000164776701, 1.532143835869734] }
  velocity: { lower: [-1.9247190781172272, -0.9848563823452756, -1.2106851699626984], upper: [1.9247190781172272, 0.9848563823452756, 1.2106851699626984] }
assist:
  method: guarded
  rate: 25
  horizon: 1.52
  safety_distance: 0.054599735933005294
  disturbance: { center: [0, 0, 0], shape: [0, 0, 0] }
  state_uncertainty: { center: [0, 0, 0, 0, 0, 0], shape: [0, 0, 0, 0, 0, 0] }
  predictor: hold
  predictor_time_constant: 0.5
  deadline_us: 0
  max_obstacles: 64
  max_vertices_per_obstacle: 32
  max_halfspaces_per_obstacle: 32
obstacles:
  - name: "wall_left"
    vertices: [[-1, 1.0957546795600481, 0], [11.323856071750225, 1.0957546795600481, 0], [-1, 1.2957546795600483, 0], [11.323856071750225, 1.2957546795600483, 0], [-1, 1.0957546795600481, 2.9200118801785098], [11.323856071750225, 1.0957546795600481, 2.9200118801785098], [-1, 1.2957546795600483, 2.9200118801785098], [11.323856071750225, 1.2957546795600483, 2.9200118801785098]]
  - name: "wall_right"
    box: { min: [-1, -1.295754679560048, 0], max: [11.323856071750225, -1.0957546795600481, 2.9200118801785098] }
disturbance:
  model: none
  seed: 0
operator:
  model: constant
  constant: [2.2762845887877807, -0.2591628307283876, 0]
  seed: 974
sensor_noise: { center: [0, 0, 0, 0, 0, 0], shape: [0, 0, 0, 0, 0, 0], seed: 0 }
physics: { rate: 1000 }
