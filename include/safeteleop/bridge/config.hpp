#pragma once
// The configuration file of `safeteleop bridge` (YAML; docs/bridges.md lists every key). It names a scenario
// file for the static map, the limits and the assistant's options (its operator and duration are not used),
// and the links. Loading validates everything once and throws InvalidArgument of the scenario files' form
//   <file>:<line>:<column>: <key path>: <what is wrong> (got <value>)
// e.g. "bridge.yaml:7:11: vehicle.listen: port must be an integer in [0, 65535] (got '127.0.0.1:99999')".

#include <string>
#include <string_view>

#include "safeteleop/bridge/bridge.hpp"
#include "safeteleop/bridge/joystick.hpp"
#include "safeteleop/bridge/mavlink_links.hpp"
#include "safeteleop/io/scenario.hpp"

namespace safeteleop::bridge {

enum class PilotKind : std::uint8_t { mavlink, joystick };

struct BridgeConfig {
  std::string scenario_path;  ///< as written, resolved against the config file's folder
  io::Scenario scenario;      ///< the map (static obstacles), limits and assist options
  BridgeOptions bridge;
  PilotKind pilot = PilotKind::mavlink;
  MavlinkPilotOptions mavlink_pilot;
  JoystickOptions joystick;
  MavlinkVehicleOptions vehicle;
};

/// `source_name` names the text in errors; `base_dir` resolves a relative `scenario:` path.
[[nodiscard]] BridgeConfig parse_bridge_config(std::string_view yaml_text, std::string_view source_name,
                                               const std::string& base_dir);
[[nodiscard]] BridgeConfig load_bridge_config(const std::string& path);

}  // namespace safeteleop::bridge
