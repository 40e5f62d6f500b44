# `safeteleop bridge scenarios/bridge/ros2.yaml`: the assistant as a ROS 2 node, over DDS, no ROS installation
# (docs/bridges.md, "ROS 2 and PX4 over DDS"). On one machine with our simulator:
#   terminal 1: safeteleop sim-vehicle scenarios/bridge/wall.yaml --ros2 --loopback --domain 42 --point-cloud
#   terminal 2: safeteleop bridge scenarios/bridge/ros2.yaml
#   terminal 3: a sensor_msgs/Joy publisher on /joy (ROS 2's joy game_controller_node, or any DDS peer)
# Next to a real ROS 2 graph: set domain to its ROS_DOMAIN_ID and loopback_only to false.
scenario: wall.yaml
method: guarded
dds: { domain: 42, loopback_only: true }
pilot:
  link: ros2
  input: joy                 # sensor_msgs/Joy (or accel: geometry_msgs/AccelStamped in the world frame)
  topic: /joy
  axes: { forward: 3, left: 2, up: 1 }   # mode 2 sticks of game_controller_node
  hold_button: 0
  stick: { dead_zone: 0.05, expo: 0.0 }
vehicle:
  link: ros2
  odom_topic: odom           # nav_msgs/Odometry: pose in world_frame, twist in body_frame (REP 105)
  accel_topic: cmd_accel     # geometry_msgs/AccelStamped: the assisted acceleration in world_frame
  world_frame: odom
  body_frame: base_link
obstacles:                   # also the obstacles a depth camera or lidar sees (in the world frame)
  link: ros2
  topic: points              # sensor_msgs/PointCloud2
  frame_id: odom
  sensor: { voxel_size: 0.1, confirm_frames: 2, keep_frames: 3, max_obstacles: 32 }
status: { topic: safeteleop/status }   # diagnostic_msgs/DiagnosticArray every cycle
