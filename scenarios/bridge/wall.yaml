# The bridge's loopback demonstration (docs/bridges.md): the pilot pushes full forward towards a wall 3 m ahead.
# `safeteleop run` flies it with the constant operator below; `sim-vehicle` + `bridge` + a MAVLink pilot holding
# the stick full forward fly the same flight over real sockets (tests/bridge/closed_loop.mjs compares the two).
name: bridge-wall
description: Full forward into a wall 3 m ahead (the bridge's loopback chain)
duration: 6.0
seed: 1
vehicle:
  model: double_integrator
  radius: 0.3
  initial: { position: [0, 0, 1.0], velocity: [0, 0, 0] }
limits:
  acceleration: { lower: [-2, -0.5, -2], upper: [2, 0.5, 2] }
  velocity:     { lower: [-1.5, -0.5, -1.5], upper: [1.5, 0.5, 1.5] }
assist:
  method: default
  rate: 30
  horizon: 1.5
  safety_distance: 0.1
obstacles:
  - { name: wall, box: { min: [3.0, -2.0, 0.0], max: [3.2, 2.0, 2.5] } }
disturbance: { model: none }
operator:
  model: constant
  constant: [2.0, 0.0, 0.0]   # full forward: the stick at +1 is the acceleration box's edge (+2 m/s^2)
physics: { rate: 1000 }
