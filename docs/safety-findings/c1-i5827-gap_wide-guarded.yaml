# safeteleop campaign collision: campaign 1 run 5827: gap_wide, pilot full_acceleration
# replay: safeteleop run collisions/c1-i5827-gap_wide-guarded.yaml --no-timing
# written by safeteleop::io::write_scenario (docs/scenario-format.md)
name: "c1-i5827-gap_wide"
description: "campaign 1 run 5827: gap_wide, pilot full_acceleration"
duration: 6
seed: 17884086279903496743
vehicle:
  model: double_integrator
  radius: 0.28307867480040905
  initial: { position: [0, -0.027532671152527888, 1.189634232426597], velocity: [0.6135942173988362, 0, 0] }
limits:
  acceleration: { lower: [-1.7511506096773748, -1.6189900253666585, -1.5516937510501394], upper: [1.7511506096773748, 1.6189900253666585, 1.5516937510501394] }
  velocity: { lower: [-1.4009204877419, -1.08927278364555, -0.8279716696634912], upper: [1.4009204877419, 1.08927278364555, 0.8279716696634912] }
assist:
  method: guarded
  rate: 30
  horizon: 1.0666666666666667
  safety_distance: 0.09245438631200158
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
    vertices: [[3.955724697490194, -4, 0], [4.255724697490194, -4, 0], [3.955724697490194, -0.954246386908552, 0], [4.255724697490194, -0.954246386908552, 0], [3.955724697490194, -4, 2.6959513619743314], [4.255724697490194, -4, 2.6959513619743314], [3.955724697490194, -0.954246386908552, 2.6959513619743314], [4.255724697490194, -0.954246386908552, 2.6959513619743314]]
  - name: "wall_b"
    halfspaces:
      A: [[0.7413236670101181, 0, 0], [-0.7413236670101181, -0, -0], [0, 0.8519339913563881, 0], [-0, -0.8519339913563881, -0], [0, 0, 1.1938147604590388], [-0, -0, -1.1938147604590388]]
      b: [3.1548694385289564, -2.932472338425921, 3.4077359654255526, -0.039351710122915315, 3.2184665294046058, 0]
disturbance:
  model: none
  seed: 0
operator:
  model: constant
  constant: [1.7511506096773748, -0.18190625175225159, 0]
  seed: 362
sensor_noise: { center: [0, 0, 0, 0, 0, 0], shape: [0, 0, 0, 0, 0, 0], seed: 0 }
physics: { rate: 1000 }
