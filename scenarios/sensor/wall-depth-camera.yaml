# Full forward into a wall the assistant sees only through a depth camera (issue 19, docs/scenario-format.md
# `sensor:`): the camera (64 x 32 rays over 1.5 x 0.8 rad, 15 Hz, 2 cm range noise, 10 % dropouts as NaN,
# 0.5 % stray points) sees the wall 4 m ahead; region::SensorObstacles turns each frame into convex obstacles,
# which the assistant gets instead of the true wall. The true wall still decides the clearance in the log.
name: sensor-wall-depth-camera
description: Full forward into a wall seen only through a simulated depth camera
duration: 8.0
seed: 19
vehicle:
  model: double_integrator
  radius: 0.3
  initial: { position: [0, 0, 1.2], velocity: [0, 0, 0] }
limits:
  acceleration: { lower: [-2, -0.5, -2], upper: [2, 0.5, 2] }
  velocity:     { lower: [-1.5, -0.5, -1.5], upper: [1.5, 0.5, 1.5] }
assist:
  method: default
  rate: 30
  horizon: 1.5
  safety_distance: 0.1
obstacles:
  - { name: wall, box: { min: [4.0, -3.0, 0.0], max: [4.3, 3.0, 3.0] } }
disturbance: { model: none }
operator:
  model: constant
  constant: [2.0, 0.0, 0.0]   # full forward: the acceleration box's edge
physics: { rate: 1000 }
sensor:
  rate: 15
  depth: { width: 64, height: 32, fov_horizontal: 1.5, fov_vertical: 0.8, max_range: 10.0,
           range_noise: 0.02, dropout: 0.1, outlier_rate: 0.005, nan_dropouts: true, seed: 7 }
  obstacles: { voxel_size: 0.1, ego_radius: 0.5, max_range: 10.0, confirm_window: 3, confirm_frames: 2,
               keep_frames: 3, max_obstacles: 32 }
