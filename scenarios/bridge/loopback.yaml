# `safeteleop bridge scenarios/bridge/loopback.yaml`: the whole chain on one machine (docs/bridges.md).
#   terminal 1: safeteleop sim-vehicle scenarios/bridge/wall.yaml --mavlink 127.0.0.1:14580 --remote 127.0.0.1:14540
#   terminal 2: safeteleop bridge scenarios/bridge/loopback.yaml
#   terminal 3: a ground station (QGroundControl with a joystick, UDP link to 127.0.0.1:14551) or any
#               MANUAL_CONTROL sender
scenario: wall.yaml          # the map, the limits and the assistant's options (relative to this file)
method: guarded
bridge:
  state_timeout: 0.06        # s: older state is never acted on
  pilot_timeout: 0.3         # s: then brake to hover
  on_stale_state: brake      # brake (zero-velocity setpoints) | hold (the last position)
  brake_time_constant: 0.5   # s
pilot:
  link: mavlink              # MANUAL_CONTROL from a ground station
  listen: 127.0.0.1:14551
  remote: 127.0.0.1:14550    # our heartbeats go here (QGroundControl's default port), so it sees a vehicle
  system_id: 1               # MANUAL_CONTROL.target we answer to
  axes: { forward: x, left: -y, up: z }
  throttle_centre: 500       # QGroundControl sends z in 0..1000
  hold_button: 0             # buttons bit 0 holds (brake to hover)
  stick: { dead_zone: 0.05, expo: 0.0 }
vehicle:
  link: mavlink
  listen: 127.0.0.1:14540    # PX4 SITL sends the onboard link here
  remote: 127.0.0.1:14580    # and listens here
  target_system: 1
  target_component: 1
  state: local_position_ned  # or odometry
  mode: none                 # none | px4_offboard | ardupilot_guided: a mode switch only when asked
  arm: false                 # never arms unless true
