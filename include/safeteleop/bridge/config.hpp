#pragma once
// The configuration file of `safeteleop bridge` (YAML; docs/bridges.md lists every key). It names a scenario
// file for the static map, the limits and the assistant's options (its operator and duration are not used),
// and the links. Loading validates everything once and throws InvalidArgument of the scenario files' form
//   <file>:<line>:<column>: <key path>: <what is wrong> (got <value>)
// e.g. "bridge.yaml:7:11: vehicle.listen: port must be an integer in [0, 65535] (got '127.0.0.1:99999')".

#include <string>
#include <string_view>

#include "safeteleop/bridge/bridge.hpp"
#include "safeteleop/bridge/dds.hpp"
#include "safeteleop/bridge/joystick.hpp"
#include "safeteleop/bridge/mavlink_links.hpp"
#include "safeteleop/bridge/px4_links.hpp"
#include "safeteleop/bridge/ros2_links.hpp"
#include "safeteleop/io/scenario.hpp"

namespace safeteleop::bridge {

enum class PilotKind : std::uint8_t { mavlink, joystick, ros2 };
enum class VehicleKind : std::uint8_t { mavlink, ros2, px4_dds };
[[nodiscard]] const char* to_string(PilotKind kind) noexcept;
[[nodiscard]] const char* to_string(VehicleKind kind) noexcept;

struct BridgeConfig {
  std::string scenario_path;  ///< as written, resolved against the config file's folder
  io::Scenario scenario;      ///< the map (static obstacles), limits and assist options
  bool use_map = true;        ///< `map: none`: the scenario's obstacles are not used (sensor obstacles only)
  BridgeOptions bridge;
  PilotKind pilot = PilotKind::mavlink;
  MavlinkPilotOptions mavlink_pilot;
  JoystickOptions joystick;
  Ros2PilotOptions ros2_pilot;
  VehicleKind vehicle_kind = VehicleKind::mavlink;
  MavlinkVehicleOptions vehicle;
  Ros2VehicleOptions ros2_vehicle;
  Px4Options px4;
  DdsOptions dds;  ///< the `dds:` section: domain, namespace, loopback (used by the ROS 2 and PX4 links)
  bool point_cloud = false;  ///< an `obstacles:` section: sensor obstacles from a ROS 2 PointCloud2 topic
  Ros2PointCloudOptions point_cloud_options;
  bool status = false;  ///< a `status:` section: the ROS 2 status topic
  Ros2StatusOptions status_options;
  [[nodiscard]] bool uses_dds() const noexcept {
    return pilot == PilotKind::ros2 || vehicle_kind != VehicleKind::mavlink || status || point_cloud;
  }
};

/// The links `config` names, the DDS ones sharing one participant. Throws InvalidArgument naming the field
/// (a port in use, a DDS topic that cannot be created, ...).
[[nodiscard]] BridgeLinks make_links(const BridgeConfig& config);
/// The static map of `config` (the scenario's obstacles, none with `map: none`).
[[nodiscard]] std::vector<geometry::Polytope> make_map(const BridgeConfig& config);

/// `source_name` names the text in errors; `base_dir` resolves a relative `scenario:` path.
[[nodiscard]] BridgeConfig parse_bridge_config(std::string_view yaml_text, std::string_view source_name,
                                               const std::string& base_dir);
[[nodiscard]] BridgeConfig load_bridge_config(const std::string& path);

}  // namespace safeteleop::bridge
