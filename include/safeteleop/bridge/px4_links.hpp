#pragma once
// PX4 offboard over DDS (uXRCE-DDS: PX4's client on the vehicle, the MicroXRCEAgent next to us;
// docs/bridges.md):
//   state in:  px4_msgs/msg/VehicleOdometry on fmu/out/vehicle_odometry (BEST_EFFORT reader: PX4's writers
//              are BEST_EFFORT); pose_frame NED (1), velocity_frame NED (1) or BODY_FRD (3, rotated by q);
//              other frames are counted (wrong_frame), never acted on;
//   out:       px4_msgs/msg/OffboardControlMode (the offboard heartbeat: PX4 leaves offboard below 2 Hz) and
//              px4_msgs/msg/TrajectorySetpoint on fmu/in/..., every cycle: the assisted acceleration
//              (position, velocity, jerk, yaw, yawspeed NaN = not controlled); with stale state a zero
//              velocity (brake) or the last position (hold), as the MAVLink link does; in NED;
//   commands:  px4_msgs/msg/VehicleCommand on fmu/in/vehicle_command, only when the configuration asks:
//              VEHICLE_CMD_DO_SET_MODE (1, 6 = offboard) and VEHICLE_CMD_COMPONENT_ARM_DISARM (1), once each
//              after `command_delay` of streaming setpoints (PX4 refuses offboard before it sees them).
// The message layouts are those of the px4_msgs release named by Px4Options::version (kPx4Versions). The
// `timestamp` we write is the agent's clock (CLOCK_REALTIME) [µs], as px4_ros_com does; the one we read
// orders the samples (timestamp_sample). Faults as in the ROS 2 links (ros2_links.hpp). Construction throws
// InvalidArgument naming the field; poll() and send() never block, throw or allocate.

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "safeteleop/bridge/bridge.hpp"
#include "safeteleop/bridge/dds.hpp"

namespace safeteleop::bridge {

/// The px4_msgs releases whose layouts this build has (checked against px4_msgs' release branches): 1.15 to
/// 1.18 share them (src/bridge/idl/px4.idl); 1.14's OffboardControlMode and VehicleCommand differ
/// (src/bridge/idl/px4_v1_14.idl).
inline constexpr std::array<std::string_view, 5> kPx4Versions{"1.14", "1.15", "1.16", "1.17", "1.18"};
[[nodiscard]] inline bool px4_v1_14_layout(std::string_view version) noexcept { return version == "1.14"; }

/// VehicleOdometry frames (px4_msgs POSE_FRAME_*, VELOCITY_FRAME_*).
inline constexpr std::uint8_t kPx4FrameNed = 1;
inline constexpr std::uint8_t kPx4FrameBodyFrd = 3;
/// VehicleCommand ids.
inline constexpr std::uint32_t kPx4CmdDoSetMode = 176;
inline constexpr std::uint32_t kPx4CmdArmDisarm = 400;

struct Px4Options {
  std::string version = "1.15";  ///< the firmware's px4_msgs release: one of kPx4Versions
  std::string odometry_topic = "fmu/out/vehicle_odometry";
  std::string setpoint_topic = "fmu/in/trajectory_setpoint";
  std::string control_mode_topic = "fmu/in/offboard_control_mode";
  std::string command_topic = "fmu/in/vehicle_command";
  DdsQos command_qos = DdsQos::reliable;  ///< our fmu/in writers (a reliable writer matches either reader)
  std::uint8_t target_system = 1;
  std::uint8_t target_component = 1;
  std::uint8_t source_system = 1;
  std::uint16_t source_component = 1;
  bool offboard = false;           ///< request the offboard mode (only if true)
  bool arm = false;                ///< request arming (only if true)
  double command_delay = 1.0;      ///< [s] of streaming setpoints before the requests
  double restart_threshold = 0.5;  ///< [s]
  void validate() const;           ///< throws InvalidArgument naming "vehicle.<field>"
};

class Px4VehicleLink final : public VehicleLink {
 public:
  Px4VehicleLink(std::shared_ptr<DdsParticipant> participant, const Px4Options& options);
  ~Px4VehicleLink() override;
  void poll(double now, VehicleSample& newest) noexcept override;
  void send(double now, const Setpoint& setpoint) noexcept override;
  [[nodiscard]] const LinkCounters& counters() const noexcept override { return counters_; }
  [[nodiscard]] const char* name() const noexcept override { return "px4_dds"; }
  [[nodiscard]] int commands_sent() const noexcept { return commands_sent_; }
  [[nodiscard]] int matched_state() const noexcept;
  [[nodiscard]] int matched_setpoint() const noexcept;

 private:
  void send_command(std::uint32_t command, float param1, float param2) noexcept;
  struct Impl;
  std::unique_ptr<Impl> impl_;
  Px4Options options_;
  LinkCounters counters_;
  double last_sample_us_ = kNever;
  double streaming_since_ = kNever;
  bool mode_sent_ = false;
  bool arm_sent_ = false;
  int commands_sent_ = 0;
};

}  // namespace safeteleop::bridge
