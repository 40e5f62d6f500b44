#pragma once
// The ROS 2 links of the bridge (DDS on the wire, no ROS installation; bridge/dds.hpp, docs/bridges.md):
//   Ros2PilotLink    pilot in: sensor_msgs/msg/Joy (through the stick shaping and the HMI mapping, like a
//                    game controller) or geometry_msgs/msg/AccelStamped (a_operator directly, in the world
//                    frame);
//   Ros2VehicleLink  state in: nav_msgs/msg/Odometry (pose in the world frame, twist in the child (body FLU)
//                    frame, REP 103/105); out: the assisted geometry_msgs/msg/AccelStamped in the world
//                    frame. Stale state: nothing is published (a ROS acceleration consumer applies its own
//                    command timeout); the status topic says state_stale;
//   Ros2PointCloudLink obstacles in: sensor_msgs/msg/PointCloud2 (fields x, y, z as FLOAT32 or FLOAT64,
//   little
//                    endian, in the world frame) through region::SensorObstacles (voxel grid, confirm / keep
//                    filter, clusters, convex prisms), the vehicle's own points excluded; the newest frame
//                    per cycle, its obstacles held until the next frame;
//   Ros2StatusLink   out: diagnostic_msgs/msg/DiagnosticArray, one DiagnosticStatus "safeteleop/assistant"
//                    per cycle: level OK / WARN (correcting, fallback, braking, pilot lost, hold) / ERROR (no
//                    or stale state), message "<mode>: <status>", and the values listed in kStatusKeys
//                    (numbers as text, SI units), which rqt, PlotJuggler and Foxglove plot.
// Faults are counted (LinkCounters), never acted on, never thrown: NaN or out-of-range values, a header
// frame_id other than the configured one (wrong_frame), stamps older than the newest (out_of_order) or equal
// (duplicates; a zero stamp means unstamped: ordered by arrival), a stamp that jumps back by more than
// restart_threshold (a restarted publisher: accepted, counted). Construction throws InvalidArgument naming
// the field; poll(), send() and publish() never block, throw or allocate (tests/bridge count).

#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include "safeteleop/bridge/bridge.hpp"
#include "safeteleop/bridge/dds.hpp"
#include "safeteleop/region/sensor_obstacles.hpp"

namespace safeteleop::bridge {

enum class Ros2PilotInput : std::uint8_t {
  joy,    ///< sensor_msgs/msg/Joy: axes in [-1, 1]
  accel,  ///< geometry_msgs/msg/AccelStamped: a_operator [m/s²] in the world frame
};
[[nodiscard]] const char* to_string(Ros2PilotInput input) noexcept;

/// One Joy axis per world axis (index into Joy.axes), optionally negated. ROS's joy conventions: +1 is left
/// and up on the sticks.
struct JoyAxis {
  int index = 0;
  bool negate = false;
};

struct Ros2PilotOptions {
  Ros2PilotInput input = Ros2PilotInput::joy;
  std::string topic = "joy";  ///< ROS name (relative: under the namespace)
  /// Reader QoS: sensor (BEST_EFFORT) matches both reliable and best-effort publishers.
  DdsQos qos = DdsQos::sensor;
  /// Mode 2 sticks of ROS 2 `joy`'s game_controller_node: right stick vertical forward (axis 3), right stick
  /// horizontal left (axis 2), left stick vertical up (axis 1).
  JoyAxis forward{3, false};
  JoyAxis left{2, false};
  JoyAxis up{1, false};
  int hold_button = -1;            ///< index into Joy.buttons that holds (brake to hover); -1 = none
  std::string frame_id = "odom";   ///< accel: the frame its header must name (the world frame)
  double restart_threshold = 0.5;  ///< [s]
  void validate() const;           ///< throws InvalidArgument naming "pilot.<field>"
};

class Ros2PilotLink final : public PilotLink {
 public:
  Ros2PilotLink(std::shared_ptr<DdsParticipant> participant, const Ros2PilotOptions& options);
  ~Ros2PilotLink() override;
  void poll(double now, PilotSample& newest) noexcept override;
  [[nodiscard]] const LinkCounters& counters() const noexcept override { return counters_; }
  [[nodiscard]] const char* name() const noexcept override { return "ros2"; }
  [[nodiscard]] const std::string& topic() const noexcept { return topic_; }
  [[nodiscard]] int matched() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  Ros2PilotOptions options_;
  std::string topic_;
  LinkCounters counters_;
  double last_stamp_ = kNever;
};

struct Ros2VehicleOptions {
  std::string odom_topic = "odom";
  DdsQos odom_qos = DdsQos::sensor;  ///< reader: matches reliable and best-effort publishers
  std::string accel_topic = "cmd_accel";
  DdsQos accel_qos = DdsQos::reliable;
  std::string world_frame = "odom";      ///< Odometry header.frame_id, AccelStamped frame_id
  std::string body_frame = "base_link";  ///< Odometry child_frame_id ("" = any)
  double restart_threshold = 0.5;        ///< [s]
  void validate() const;                 ///< throws InvalidArgument naming "vehicle.<field>"
};

class Ros2VehicleLink final : public VehicleLink {
 public:
  Ros2VehicleLink(std::shared_ptr<DdsParticipant> participant, const Ros2VehicleOptions& options);
  ~Ros2VehicleLink() override;
  void poll(double now, VehicleSample& newest) noexcept override;
  void send(double now, const Setpoint& setpoint) noexcept override;
  [[nodiscard]] const LinkCounters& counters() const noexcept override { return counters_; }
  [[nodiscard]] const char* name() const noexcept override { return "ros2"; }
  [[nodiscard]] int matched_state() const noexcept;
  [[nodiscard]] int matched_command() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  Ros2VehicleOptions options_;
  LinkCounters counters_;
  double last_stamp_ = kNever;
};

struct Ros2PointCloudOptions {
  std::string topic = "points";
  DdsQos qos = DdsQos::sensor;
  std::string frame_id = "odom";  ///< the frame the cloud must be in (the world frame)
  region::SensorObstaclesOptions sensor;
  void validate() const;  ///< throws InvalidArgument naming "obstacles.<field>" / "sensor.<field>"
};

/// What the last PointCloud2 frame held (besides SensorObstacles' own report).
struct PointCloudDecode {
  std::uint64_t frames = 0;            ///< clouds turned into obstacles
  std::uint64_t points_truncated = 0;  ///< points beyond sensor.max_points (total)
  std::uint32_t last_points = 0;       ///< points of the newest cloud
};

class Ros2PointCloudLink final : public ObstacleLink {
 public:
  Ros2PointCloudLink(std::shared_ptr<DdsParticipant> participant, const Ros2PointCloudOptions& options);
  ~Ros2PointCloudLink() override;
  std::span<const assist::Obstacle> poll(double now, const State& state) noexcept override;
  [[nodiscard]] const LinkCounters& counters() const noexcept override { return counters_; }
  [[nodiscard]] const char* name() const noexcept override { return "ros2 point cloud"; }
  [[nodiscard]] const region::SensorObstacles& sensor() const noexcept;
  [[nodiscard]] const PointCloudDecode& decode() const noexcept { return decode_; }
  [[nodiscard]] int matched() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  Ros2PointCloudOptions options_;
  LinkCounters counters_;
  PointCloudDecode decode_;
  double last_stamp_ = kNever;
};

/// The values of the status topic, in order (DiagnosticStatus.values keys).
inline constexpr std::array<const char*, 19> kStatusKeys{
    "mode",         "method",           "status",         "a_operator_x",   "a_operator_y",
    "a_operator_z", "a_corrective_x",   "a_corrective_y", "a_corrective_z", "a_assisted_x",
    "a_assisted_y", "a_assisted_z",     "clearance",      "cycle_us",       "state_age",
    "pilot_age",    "sensor_obstacles", "qp_iterations",  "cycle"};

struct Ros2StatusOptions {
  std::string topic = "safeteleop/status";
  DdsQos qos = DdsQos::reliable;
  int every = 1;                  ///< publish every n-th cycle (1 = every cycle)
  std::string frame_id = "odom";  ///< the header's frame
  void validate() const;          ///< throws InvalidArgument naming "status.<field>"
};

class Ros2StatusLink final : public StatusLink {
 public:
  Ros2StatusLink(std::shared_ptr<DdsParticipant> participant, const Ros2StatusOptions& options,
                 const char* method_name);
  ~Ros2StatusLink() override;
  void publish(const CycleReport& report) noexcept override;
  [[nodiscard]] const LinkCounters& counters() const noexcept override { return counters_; }
  [[nodiscard]] const char* name() const noexcept override { return "ros2"; }
  [[nodiscard]] int matched() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  Ros2StatusOptions options_;
  LinkCounters counters_;
};

}  // namespace safeteleop::bridge
