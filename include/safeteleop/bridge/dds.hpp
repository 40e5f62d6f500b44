#pragma once
// DDS, as ROS 2 and PX4's uXRCE-DDS agent speak it, on Cyclone DDS (docs/bridges.md, "ROS 2 and PX4 over
// DDS"). No ROS installation is needed: the wire conventions are ROS 2's own —
//   - topic names: ROS name /a/b is DDS topic rt/a/b; a relative name (no leading '/') is resolved under
//     the namespace (DdsOptions::ros_namespace), as rclcpp does;
//   - types: ROS pkg/msg/Name is DDS type pkg::msg::dds_::Name_ (src/bridge/idl/*.idl, compiled by idlc);
//   - encoding XCDR1 (final types), set explicitly on every reader and writer;
//   - QoS profiles (DdsQos): ROS 2's default (RELIABLE, VOLATILE, KEEP_LAST 10) and sensor data
//     (BEST_EFFORT, VOLATILE, KEEP_LAST 5), set explicitly on every reader and writer.
// A DdsParticipant is one DDS domain participant, shared by the links of a process (std::shared_ptr).
// Construction throws InvalidArgument naming the field; the readers and writers built on it (private to
// src/bridge) never throw or block in a cycle.

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

namespace safeteleop::bridge {

enum class DdsQos : std::uint8_t {
  reliable,  ///< ROS 2 default: RELIABLE, VOLATILE, KEEP_LAST 10
  sensor,  ///< ROS 2 sensor data: BEST_EFFORT, VOLATILE, KEEP_LAST 5 (PX4's fmu/out writers are BEST_EFFORT)
};
[[nodiscard]] const char* to_string(DdsQos qos) noexcept;

struct DdsOptions {
  int domain_id = 0;          ///< ROS_DOMAIN_ID, in [0, 232] (RTPS port mapping)
  std::string ros_namespace;  ///< "" or "/name[/name...]" (e.g. "/uav1"), prepended to relative topic names
  /// Only 127.0.0.1, unicast discovery to 127.0.0.1 (no multicast): every participant on this machine, none
  /// elsewhere. For tests, CI and `sim-vehicle` on one machine. Otherwise Cyclone's configuration from
  /// CYCLONEDDS_URI (or its default: multicast discovery on the default interface), unless `interface` is
  /// set.
  bool loopback_only = false;
  std::string network_interface;  ///< an interface name or address for Cyclone ("" = its default)
  void validate() const;          ///< throws InvalidArgument naming "dds.<field>"
};

class DdsParticipant {
 public:
  explicit DdsParticipant(const DdsOptions& options);  ///< creates the domain (if new) and a participant
  ~DdsParticipant();
  DdsParticipant(const DdsParticipant&) = delete;
  DdsParticipant& operator=(const DdsParticipant&) = delete;

  /// The DDS topic of a ROS topic name: "/a/b" → "rt/a/b"; "b" → "rt" + namespace + "/b". Throws
  /// InvalidArgument naming `field` for a name ROS 2 would refuse (empty, "//", a trailing '/', characters
  /// other than [A-Za-z0-9_/~], a token starting with a digit).
  [[nodiscard]] std::string dds_topic(std::string_view ros_name, std::string_view field) const;
  [[nodiscard]] std::int32_t handle() const noexcept { return participant_; }
  [[nodiscard]] const DdsOptions& options() const noexcept { return options_; }

 private:
  void release() noexcept;
  DdsOptions options_;
  std::int32_t domain_ = 0;
  std::int32_t participant_ = 0;
};

/// Throws InvalidArgument naming `field` for a topic name ROS 2 would refuse (see DdsParticipant::dds_topic).
void check_ros_topic_name(std::string_view name, std::string_view field);

/// The Cyclone DDS XML configuration used for DdsOptions (empty: the environment's CYCLONEDDS_URI).
[[nodiscard]] std::string cyclone_config(const DdsOptions& options);

}  // namespace safeteleop::bridge
