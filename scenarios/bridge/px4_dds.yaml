# `safeteleop bridge scenarios/bridge/px4_dds.yaml`: PX4 offboard over uXRCE-DDS (docs/bridges.md).
#   PX4 SITL:   make px4_sitl gz_x500  and  MicroXRCEAgent udp4 -p 8888   (domain 0, no namespace)
#   or ours:    safeteleop sim-vehicle scenarios/bridge/wall.yaml --px4-dds --loopback --domain 43
# The map (wall.yaml) must be in PX4's local frame (ENU of its EKF origin).
scenario: wall.yaml
method: guarded
dds: { domain: 43, loopback_only: true }   # PX4 SITL: domain 0, loopback_only false
pilot: { link: ros2, input: joy, topic: /joy, hold_button: 0 }
vehicle:
  link: px4_dds
  px4_version: "1.15"        # the firmware's px4_msgs release: 1.14 ... 1.18
  offboard: false            # true: request offboard after command_delay of streaming
  arm: false                 # true: request arming (never unless asked)
  command_delay: 1.0
status: { topic: safeteleop/status }
