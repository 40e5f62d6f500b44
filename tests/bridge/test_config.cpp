// bridge.yaml: the shipped configurations load; every bad value is an error naming the file position and the
// key.
#include "safeteleop/bridge/config.hpp"

#include <gtest/gtest.h>

#include <string>

namespace safeteleop::bridge {
namespace {

const std::string kDir = std::string(SAFETELEOP_SOURCE_DIR) + "/scenarios/bridge";

TEST(BridgeConfig, TheShippedConfigurationsLoad) {
  const BridgeConfig loopback = load_bridge_config(kDir + "/loopback.yaml");
  EXPECT_EQ(loopback.pilot, PilotKind::mavlink);
  EXPECT_EQ(loopback.scenario.assist.method, assist::Method::guarded);
  EXPECT_EQ(loopback.scenario.obstacles.size(), 1U);
  EXPECT_EQ(loopback.vehicle.listen, (Endpoint{kLoopback, 14540}));
  EXPECT_EQ(loopback.vehicle.remote, (Endpoint{kLoopback, 14580}));
  EXPECT_EQ(loopback.mavlink_pilot.hold_button, 0);
  EXPECT_FALSE(loopback.vehicle.arm);
  EXPECT_EQ(loopback.vehicle.mode, ModeRequest::none);
  const BridgeConfig joystick = load_bridge_config(kDir + "/joystick.yaml");
  EXPECT_EQ(joystick.pilot, PilotKind::joystick);
  EXPECT_EQ(joystick.joystick.forward.axis, "righty");
  EXPECT_TRUE(joystick.joystick.forward.negate);
  EXPECT_EQ(joystick.bridge.stick.expo, 0.3);
  const BridgeConfig ros2 = load_bridge_config(kDir + "/ros2.yaml");
  EXPECT_EQ(ros2.pilot, PilotKind::ros2);
  EXPECT_EQ(ros2.vehicle_kind, VehicleKind::ros2);
  EXPECT_EQ(ros2.dds.domain_id, 42);
  EXPECT_TRUE(ros2.dds.loopback_only);
  EXPECT_EQ(ros2.ros2_pilot.topic, "/joy");
  EXPECT_EQ(ros2.ros2_pilot.forward.index, 3);
  EXPECT_TRUE(ros2.point_cloud);
  EXPECT_EQ(ros2.point_cloud_options.sensor.max_obstacles, 32);
  EXPECT_TRUE(ros2.status);
  EXPECT_TRUE(ros2.uses_dds());
  const BridgeConfig px4 = load_bridge_config(kDir + "/px4_dds.yaml");
  EXPECT_EQ(px4.vehicle_kind, VehicleKind::px4_dds);
  EXPECT_EQ(px4.px4.version, "1.15");
  EXPECT_FALSE(px4.px4.arm);
  EXPECT_FALSE(px4.px4.offboard);
}

std::string error_of(const std::string& yaml) {
  try {
    (void)parse_bridge_config(yaml, "b.yaml", kDir);
  } catch (const InvalidArgument& e) {
    return e.what();
  }
  return "no error";
}

TEST(BridgeConfig, BadValuesNameTheKey) {
  const std::string head = "scenario: wall.yaml\npilot: { link: mavlink }\n";
  const std::string vehicle = "vehicle: { link: mavlink }\n";
  struct Case {
    std::string yaml;
    std::string expected;
  };
  const Case cases[] = {
      {head + "vehicle: { link: mavlink, listen: '127.0.0.1:99999' }\n", "b.yaml:3:"},
      {head + "vehicle: { link: mavlink, listen: '127.0.0.1:99999' }\n", "vehicle.listen: port must be"},
      {head + "vehicle: { link: mavlink, listen: 'nohost.invalid:1' }\n", "does not resolve"},
      {head + "vehicle: { link: dds }\n", "vehicle.link: must be one of mavlink | ros2 | px4_dds (got dds)"},
      {head + "vehicle: { link: px4_dds, px4_version: '1.13' }\n",
       "vehicle.px4_version: must be a px4_msgs layout this build knows"},
      {head + "vehicle: { link: px4_dds, odom_topic: odom }\n",
       "vehicle.odom_topic: is not a key of vehicle.link px4_dds"},
      {head + "vehicle: { link: ros2, listen: '127.0.0.1:1' }\n",
       "vehicle.listen: is not a key of vehicle.link ros2"},
      {head + "vehicle: { link: ros2, odom_topic: 'odom//x' }\n",
       "vehicle.odom_topic: must not contain '//'"},
      {head + "vehicle: { link: ros2, accel_topic: 'cmd accel' }\n", "vehicle.accel_topic: may contain only"},
      {head + "vehicle: { link: ros2, odom_qos: fast }\n",
       "vehicle.odom_qos: must be one of reliable | sensor"},
      {head + vehicle + "dds: { domain: 233 }\n", "dds.domain: must be in [0, 232]"},
      {head + vehicle + "dds: { namespace: uav1 }\n", "dds.namespace: a namespace must start with '/'"},
      {head + vehicle + "dds: { namespace: /2uav }\n",
       "dds.namespace: a name token must not start with a digit"},
      {head + vehicle + "dds: { loopback_only: true, interface: eth0 }\n",
       "dds.interface: cannot be set together"},
      {head + vehicle + "status: { every: 0 }\n", "status.every: must be in [1, 1000]"},
      {head + vehicle + "map: everything\n", "map: must be scenario (its static obstacles) or none"},
      {head + vehicle + "obstacles: { link: ros2, sensor: { max_obstacles: 100 } }\n",
       "exceed the scenario's assist.max_obstacles"},
      {head + vehicle + "obstacles: { link: ros2, sensor: { voxel_size: -1 } }\n",
       "obstacles.sensor.voxel_size: must be > 0"},
      {head + vehicle + "obstacles: { link: ros2, sensor: { confirm_frames: 5 } }\n",
       "sensor.confirm_frames"},
      {head + vehicle + "obstacles: { link: mavlink }\n", "obstacles.link: must be ros2"},
      {"scenario: wall.yaml\npilot: { link: ros2, axes: { forward: x } }\n" + vehicle,
       "pilot.axes.forward: must be a Joy axis index"},
      {"scenario: wall.yaml\npilot: { link: ros2, input: twist }\n" + vehicle,
       "pilot.input: must be one of joy | accel"},
      {"scenario: wall.yaml\npilot: { link: ros2, listen: '127.0.0.1:1' }\n" + vehicle,
       "pilot.listen: is not a key of pilot.link ros2"},
      {head + "vehicle: { link: mavlink, state: attitude }\n", "vehicle.state: must be one of"},
      {head + "vehicle: { link: mavlink, target_system: 0 }\n", "vehicle.target_system: must be in [1, 255]"},
      {head + "vehicle: { link: mavlink, arm: yes }\n", "vehicle.arm: must be true or false"},
      {head + vehicle + "bridge: { state_timeout: -1 }\n", "bridge.state_timeout: must be > 0"},
      {head + vehicle + "bridge: { on_stale_state: land }\n",
       "bridge.on_stale_state: must be one of brake | hold"},
      {head + vehicle + "bridge: { state_timout: 1 }\n", "did you mean 'state_timeout'"},
      {"scenario: wall.yaml\npilot: { link: mavlink, axes: { forward: w } }\n" + vehicle,
       "pilot.axes.forward"},
      {"scenario: wall.yaml\npilot: { link: mavlink, rumble: true }\n" + vehicle,
       "pilot.rumble: is not a key of pilot.link mavlink"},
      {"scenario: wall.yaml\npilot: { link: joystick, axes: { up: wheel } }\n" + vehicle, "pilot.axes.up"},
      {"scenario: wall.yaml\npilot: { link: joystick, hold_button: trigger } \n" + vehicle,
       "pilot.hold_button"},
      {"scenario: wall.yaml\npilot: { link: mavlink, stick: { dead_zone: 0.7 } }\n" + vehicle,
       "pilot.stick.dead_zone: must be in [0, 0.5]"},
      {"scenario: wall.yaml\npilot: { link: mavlink, hold_button: 16 }\n" + vehicle,
       "pilot.hold_button: must be in"},
      {"scenario: missing.yaml\npilot: { link: mavlink }\n" + vehicle, "cannot open the scenario file"},
      {"scenario: wall.yaml\nmethod: fancy\npilot: { link: mavlink }\n" + vehicle, "method"},
      {"scenario: wall.yaml\n" + vehicle, "pilot: missing required key"},
      {"scenario: [\n", "malformed YAML"},
      {"", "must be a map of keys"},
      {"- a\n- b\n", "must be a map of keys"},
  };
  for (const Case& c : cases)
    EXPECT_NE(error_of(c.yaml).find(c.expected), std::string::npos) << c.yaml << "\n-> " << error_of(c.yaml);
}

TEST(BridgeConfig, RefusesAMovingObstacleInTheMap) {
  const std::string moving =
      std::string(SAFETELEOP_SOURCE_DIR) + "/scenarios/ch6-fig6.4-uncertain-obstacles.yaml";
  const std::string e =
      error_of("scenario: " + moving + "\npilot: { link: mavlink }\nvehicle: { link: mavlink }\n");
  EXPECT_NE(e.find("moves: the bridge's map is static"), std::string::npos) << e;
}

}  // namespace
}  // namespace safeteleop::bridge
