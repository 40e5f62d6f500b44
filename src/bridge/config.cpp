#include "safeteleop/bridge/config.hpp"

#include <charconv>
#include <filesystem>

#include "safeteleop/io/detail/sensor_yaml.hpp"
#include "safeteleop/io/detail/yaml_field.hpp"
#include "safeteleop/io/files.hpp"

namespace safeteleop::bridge {

namespace {

using io::yaml::Context;
using io::yaml::Field;
using io::yaml::MapField;
using io::yaml::NameEntry;

constexpr std::array<NameEntry<PilotKind>, 3> kPilotKinds{
    {{"mavlink", PilotKind::mavlink}, {"joystick", PilotKind::joystick}, {"ros2", PilotKind::ros2}}};
constexpr std::array<NameEntry<VehicleKind>, 3> kVehicleKinds{
    {{"mavlink", VehicleKind::mavlink}, {"ros2", VehicleKind::ros2}, {"px4_dds", VehicleKind::px4_dds}}};
constexpr std::array<NameEntry<Ros2PilotInput>, 2> kRos2Inputs{
    {{"joy", Ros2PilotInput::joy}, {"accel", Ros2PilotInput::accel}}};
constexpr std::array<NameEntry<DdsQos>, 2> kQos{{{"reliable", DdsQos::reliable}, {"sensor", DdsQos::sensor}}};
constexpr std::array<NameEntry<StaleAction>, 2> kStaleActions{
    {{"brake", StaleAction::brake}, {"hold", StaleAction::hold}}};
constexpr std::array<NameEntry<StateMessage>, 2> kStateMessages{
    {{"local_position_ned", StateMessage::local_position_ned}, {"odometry", StateMessage::odometry}}};
constexpr std::array<NameEntry<ModeRequest>, 3> kModeRequests{
    {{"none", ModeRequest::none},
     {"px4_offboard", ModeRequest::px4_offboard},
     {"ardupilot_guided", ModeRequest::ardupilot_guided}}};
constexpr std::array<NameEntry<operators::HmiMappingType>, 2> kHmiTypes{
    {{"position", operators::HmiMappingType::kPosition}, {"velocity", operators::HmiMappingType::kVelocity}}};

/// Runs `check` (a validate() of a lower module, which names the field) and re-throws with the file position.
template <typename F>
void checked(const Field& field, F&& check) {
  try {
    check();
  } catch (const InvalidArgument& e) {
    io::yaml::fail_text(*field.ctx, field.node.Mark(), e.what());
  }
}

Endpoint endpoint(const Field& f) {
  const std::string text = f.as_string();
  Endpoint e;
  checked(f, [&] { e = Endpoint::parse(text, f.path); });
  return e;
}

std::uint8_t id8(const Field& f, int min_value) {
  return static_cast<std::uint8_t>(f.as_int(min_value, 255));
}

ManualAxis manual_axis(const Field& f) {
  const std::string text = f.as_string();
  ManualAxis a;
  std::string_view name = text;
  if (!name.empty() && name.front() == '-') {
    a.negate = true;
    name.remove_prefix(1);
  }
  if (name.size() != 1 || (name[0] != 'x' && name[0] != 'y' && name[0] != 'z' && name[0] != 'r'))
    f.fail("must be one of x, y, z, r (MANUAL_CONTROL axes), optionally negated: -y");
  a.axis = name[0];
  return a;
}

JoystickAxis joystick_axis(const Field& f) {
  const std::string text = f.as_string();
  JoystickAxis a;
  a.negate = !text.empty() && text.front() == '-';
  a.axis = a.negate ? text.substr(1) : text;
  return a;
}

/// A Joy axis: its index, "-N" for the negated axis N.
JoyAxis joy_axis(const Field& f) {
  const std::string text = f.as_string();
  JoyAxis a;
  std::string_view digits = text;
  if (!digits.empty() && digits.front() == '-') {
    a.negate = true;
    digits.remove_prefix(1);
  }
  const auto r = std::from_chars(digits.data(), digits.data() + digits.size(), a.index);
  if (digits.empty() || r.ec != std::errc() || r.ptr != digits.data() + digits.size() || a.index < 0 ||
      a.index > 63)
    f.fail("must be a Joy axis index in [0, 63], optionally negated: -3");
  return a;
}

/// Fails on `key` when present but not a key of this link kind.
void only(const MapField& m, std::string_view key, bool allowed, std::string_view section,
          std::string_view kind) {
  if (!allowed && m.has(key)) {
    const Field f = *m.optional(key);
    f.fail_no_value(std::string("is not a key of ") + std::string(section) + ".link " + std::string(kind));
  }
}

void parse_dds(const Field& field, DdsOptions& d) {
  const MapField m(field, {"domain", "namespace", "loopback_only", "interface"});
  if (auto f = m.optional("domain")) d.domain_id = f->as_int(0, 232);
  if (auto f = m.optional("namespace")) d.ros_namespace = f->as_string();
  if (auto f = m.optional("loopback_only")) d.loopback_only = f->as_bool();
  if (auto f = m.optional("interface")) d.network_interface = f->as_string();
  checked(field, [&] { d.validate(); });
}

void parse_status(const Field& field, Ros2StatusOptions& o) {
  const MapField m(field, {"topic", "qos", "every", "frame_id"});
  if (auto f = m.optional("topic")) o.topic = f->as_string();
  if (auto f = m.optional("qos")) o.qos = f->as_enum(kQos);
  if (auto f = m.optional("every")) o.every = f->as_int(1, 1000);
  if (auto f = m.optional("frame_id")) o.frame_id = f->as_string();
  checked(field, [&] { o.validate(); });
}

void parse_obstacles(const Field& field, Ros2PointCloudOptions& o) {
  const MapField m(field, {"link", "topic", "qos", "frame_id", "sensor"});
  const std::string link = m.required("link").as_string();
  if (link != "ros2") m.required("link").fail("must be ros2 (a sensor_msgs/PointCloud2 topic)");
  if (auto f = m.optional("topic")) o.topic = f->as_string();
  if (auto f = m.optional("qos")) o.qos = f->as_enum(kQos);
  if (auto f = m.optional("frame_id")) o.frame_id = f->as_string();
  if (auto f = m.optional("sensor")) io::yaml::parse_sensor_obstacles(*f, o.sensor);
  checked(field, [&] { o.validate(); });
}

void parse_bridge(const Field& field, BridgeOptions& b) {
  const MapField m(field, {"state_timeout", "pilot_timeout", "on_stale_state", "brake_time_constant"});
  if (auto f = m.optional("state_timeout")) b.state_timeout = f->as_positive();
  if (auto f = m.optional("pilot_timeout")) b.pilot_timeout = f->as_positive();
  if (auto f = m.optional("on_stale_state")) b.on_stale_state = f->as_enum(kStaleActions);
  if (auto f = m.optional("brake_time_constant")) b.brake_time_constant = f->as_positive();
}

void parse_pilot(const Field& field, BridgeConfig& c) {
  const MapField m(field, {"link", "stick", "hmi", "listen", "remote", "system_id", "component_id", "axes",
                           "throttle_centre", "throttle_min", "hold_button", "rumble", "rumble_threshold",
                           "input", "topic", "qos", "frame_id"});
  c.pilot = m.required("link").as_enum(kPilotKinds);
  const char* kind = to_string(c.pilot);
  if (auto f = m.optional("stick")) {
    const MapField s(*f, {"dead_zone", "expo"});
    if (auto g = s.optional("dead_zone")) c.bridge.stick.dead_zone = g->as_double();
    if (auto g = s.optional("expo")) c.bridge.stick.expo = g->as_double();
    checked(*f, [&] { c.bridge.stick.validate(f->path); });
  }
  if (auto f = m.optional("hmi")) {
    const MapField h(*f, {"type", "gain", "filter_time_constant"});
    if (auto g = h.optional("type")) c.bridge.hmi.type = g->as_enum(kHmiTypes);
    if (auto g = h.optional("gain")) c.bridge.hmi.gain = g->as_positive();
    if (auto g = h.optional("filter_time_constant")) c.bridge.hmi.filter_time_constant = g->as_nonnegative();
  }
  const bool mavlink = c.pilot == PilotKind::mavlink;
  const bool ros2 = c.pilot == PilotKind::ros2;
  for (const std::string_view key :
       {"listen", "remote", "system_id", "component_id", "throttle_centre", "throttle_min"})
    only(m, key, mavlink, "pilot", kind);
  for (const std::string_view key : {"rumble", "rumble_threshold"})
    only(m, key, c.pilot == PilotKind::joystick, "pilot", kind);
  for (const std::string_view key : {"input", "topic", "qos", "frame_id"}) only(m, key, ros2, "pilot", kind);
  if (ros2) {
    Ros2PilotOptions& p = c.ros2_pilot;
    if (auto f = m.optional("input")) p.input = f->as_enum(kRos2Inputs);
    if (p.input == Ros2PilotInput::accel) p.topic = "pilot/accel";
    if (auto f = m.optional("topic")) p.topic = f->as_string();
    if (auto f = m.optional("qos")) p.qos = f->as_enum(kQos);
    if (auto f = m.optional("frame_id")) p.frame_id = f->as_string();
    if (auto f = m.optional("hold_button")) p.hold_button = f->as_int(-1, 63);
    if (auto f = m.optional("axes")) {
      const MapField a(*f, {"forward", "left", "up"});
      if (auto g = a.optional("forward")) p.forward = joy_axis(*g);
      if (auto g = a.optional("left")) p.left = joy_axis(*g);
      if (auto g = a.optional("up")) p.up = joy_axis(*g);
    }
    checked(field, [&] { p.validate(); });
  } else if (mavlink) {
    MavlinkPilotOptions& p = c.mavlink_pilot;
    if (auto f = m.optional("listen")) p.listen = endpoint(*f);
    if (auto f = m.optional("remote")) p.remote = endpoint(*f);
    if (auto f = m.optional("system_id")) p.system_id = id8(*f, 1);
    if (auto f = m.optional("component_id")) p.component_id = id8(*f, 0);
    if (auto f = m.optional("throttle_centre")) p.throttle_centre = f->as_double();
    if (auto f = m.optional("throttle_min")) p.throttle_min = f->as_double();
    if (auto f = m.optional("hold_button")) p.hold_button = f->as_int(-1, 15);
    if (auto f = m.optional("axes")) {
      const MapField a(*f, {"forward", "left", "up"});
      if (auto g = a.optional("forward")) p.forward = manual_axis(*g);
      if (auto g = a.optional("left")) p.left = manual_axis(*g);
      if (auto g = a.optional("up")) p.up = manual_axis(*g);
    }
    checked(field, [&] { p.validate(); });
  } else {
    JoystickOptions& j = c.joystick;
    if (auto f = m.optional("hold_button")) j.hold_button = f->as_string();
    if (auto f = m.optional("rumble")) j.rumble = f->as_bool();
    if (auto f = m.optional("rumble_threshold")) j.rumble_threshold = f->as_double();
    if (auto f = m.optional("axes")) {
      const MapField a(*f, {"forward", "left", "up"});
      if (auto g = a.optional("forward")) j.forward = joystick_axis(*g);
      if (auto g = a.optional("left")) j.left = joystick_axis(*g);
      if (auto g = a.optional("up")) j.up = joystick_axis(*g);
    }
    checked(field, [&] { j.validate(); });
  }
}

void parse_vehicle(const Field& field, BridgeConfig& c) {
  const MapField m(field, {"link",
                           "listen",
                           "remote",
                           "system_id",
                           "component_id",
                           "target_system",
                           "target_component",
                           "state",
                           "mode",
                           "arm",
                           "heartbeat_period",
                           "command_delay",
                           "odom_topic",
                           "odom_qos",
                           "accel_topic",
                           "accel_qos",
                           "world_frame",
                           "body_frame",
                           "px4_version",
                           "odometry_topic",
                           "setpoint_topic",
                           "control_mode_topic",
                           "command_topic",
                           "source_system",
                           "source_component",
                           "offboard"});
  c.vehicle_kind = m.required("link").as_enum(kVehicleKinds);
  const char* kind = to_string(c.vehicle_kind);
  const bool mavlink = c.vehicle_kind == VehicleKind::mavlink;
  const bool ros2 = c.vehicle_kind == VehicleKind::ros2;
  const bool px4 = c.vehicle_kind == VehicleKind::px4_dds;
  for (const std::string_view key :
       {"listen", "remote", "system_id", "component_id", "state", "mode", "heartbeat_period"})
    only(m, key, mavlink, "vehicle", kind);
  for (const std::string_view key :
       {"odom_topic", "odom_qos", "accel_topic", "accel_qos", "world_frame", "body_frame"})
    only(m, key, ros2, "vehicle", kind);
  for (const std::string_view key : {"px4_version", "odometry_topic", "setpoint_topic", "control_mode_topic",
                                     "command_topic", "source_system", "source_component", "offboard"})
    only(m, key, px4, "vehicle", kind);
  for (const std::string_view key : {"target_system", "target_component", "arm", "command_delay"})
    only(m, key, !ros2, "vehicle", kind);
  if (mavlink) {
    MavlinkVehicleOptions& v = c.vehicle;
    if (auto f = m.optional("listen")) v.listen = endpoint(*f);
    if (auto f = m.optional("remote")) v.remote = endpoint(*f);
    if (auto f = m.optional("system_id")) v.system_id = id8(*f, 1);
    if (auto f = m.optional("component_id")) v.component_id = id8(*f, 0);
    if (auto f = m.optional("target_system")) v.target_system = id8(*f, 1);
    if (auto f = m.optional("target_component")) v.target_component = id8(*f, 0);
    if (auto f = m.optional("state")) v.state = f->as_enum(kStateMessages);
    if (auto f = m.optional("mode")) v.mode = f->as_enum(kModeRequests);
    if (auto f = m.optional("arm")) v.arm = f->as_bool();
    if (auto f = m.optional("heartbeat_period")) v.heartbeat_period = f->as_positive();
    if (auto f = m.optional("command_delay")) v.command_delay = f->as_nonnegative();
    checked(field, [&] { v.validate(); });
  } else if (ros2) {
    Ros2VehicleOptions& v = c.ros2_vehicle;
    if (auto f = m.optional("odom_topic")) v.odom_topic = f->as_string();
    if (auto f = m.optional("odom_qos")) v.odom_qos = f->as_enum(kQos);
    if (auto f = m.optional("accel_topic")) v.accel_topic = f->as_string();
    if (auto f = m.optional("accel_qos")) v.accel_qos = f->as_enum(kQos);
    if (auto f = m.optional("world_frame")) v.world_frame = f->as_string();
    if (auto f = m.optional("body_frame")) v.body_frame = f->as_string();
    checked(field, [&] { v.validate(); });
  } else {
    Px4Options& v = c.px4;
    if (auto f = m.optional("px4_version")) v.version = f->as_string();
    if (auto f = m.optional("odometry_topic")) v.odometry_topic = f->as_string();
    if (auto f = m.optional("setpoint_topic")) v.setpoint_topic = f->as_string();
    if (auto f = m.optional("control_mode_topic")) v.control_mode_topic = f->as_string();
    if (auto f = m.optional("command_topic")) v.command_topic = f->as_string();
    if (auto f = m.optional("target_system")) v.target_system = id8(*f, 1);
    if (auto f = m.optional("target_component")) v.target_component = id8(*f, 0);
    if (auto f = m.optional("source_system")) v.source_system = id8(*f, 0);
    if (auto f = m.optional("source_component"))
      v.source_component = static_cast<std::uint16_t>(f->as_int(0, 65535));
    if (auto f = m.optional("offboard")) v.offboard = f->as_bool();
    if (auto f = m.optional("arm")) v.arm = f->as_bool();
    if (auto f = m.optional("command_delay")) v.command_delay = f->as_nonnegative();
    checked(field, [&] { v.validate(); });
  }
}

BridgeConfig parse_root(const Context& ctx, const YAML::Node& root, const std::string& base_dir) {
  if (!root.IsMap())
    io::yaml::fail_text(ctx, root.Mark(),
                        "the configuration must be a map of keys (scenario, method, bridge, pilot, vehicle)");
  const Field top{&ctx, root, ""};
  const MapField m(top,
                   {"scenario", "method", "map", "bridge", "pilot", "vehicle", "dds", "status", "obstacles"});
  BridgeConfig c;
  const Field scenario = m.required("scenario");
  c.scenario_path = scenario.as_string();
  std::filesystem::path path(c.scenario_path);
  if (path.is_relative()) path = std::filesystem::path(base_dir) / path;
  checked(scenario, [&] { c.scenario = io::load_scenario(path.string()); });
  if (auto f = m.optional("method")) {
    const std::string name = f->as_string();
    checked(*f, [&] { c.scenario.assist.method = assist::parse_method(name, "method"); });
  }
  if (auto f = m.optional("map")) {
    const std::string map = f->as_string();
    if (map != "scenario" && map != "none")
      f->fail("must be scenario (its static obstacles) or none (sensor obstacles only)");
    c.use_map = map == "scenario";
    if (!c.use_map) c.scenario.obstacles.clear();
  }
  for (std::size_t i = 0; i < c.scenario.obstacles.size(); ++i) {
    if (c.scenario.obstacles[i].motion) {
      scenario.fail_no_value(
          "obstacle '" + c.scenario.obstacles[i].name +
          "' moves: the bridge's map is static (only the scenario's static obstacles are used)");
    }
  }
  parse_bridge(m.optional("bridge").value_or(Field{&ctx, YAML::Node(YAML::NodeType::Map), "bridge"}),
               c.bridge);
  parse_pilot(m.required("pilot"), c);
  parse_vehicle(m.required("vehicle"), c);
  if (auto f = m.optional("dds")) parse_dds(*f, c.dds);
  if (auto f = m.optional("status")) {
    c.status = true;
    parse_status(*f, c.status_options);
  }
  if (auto f = m.optional("obstacles")) {
    c.point_cloud = true;
    parse_obstacles(*f, c.point_cloud_options);
    const int room = c.scenario.assist.max_obstacles - static_cast<int>(c.scenario.obstacles.size());
    if (c.point_cloud_options.sensor.max_obstacles > room)
      f->fail_no_value("sensor.max_obstacles (" + std::to_string(c.point_cloud_options.sensor.max_obstacles) +
                       ") + the map's obstacles (" + std::to_string(c.scenario.obstacles.size()) +
                       ") exceed the scenario's assist.max_obstacles (" +
                       std::to_string(c.scenario.assist.max_obstacles) + ")");
  }
  checked(top, [&] { c.bridge.validate(); });
  return c;
}

}  // namespace

const char* to_string(PilotKind kind) noexcept {
  switch (kind) {
    case PilotKind::mavlink:
      return "mavlink";
    case PilotKind::joystick:
      return "joystick";
    case PilotKind::ros2:
      return "ros2";
  }
  return "?";
}

const char* to_string(VehicleKind kind) noexcept {
  switch (kind) {
    case VehicleKind::mavlink:
      return "mavlink";
    case VehicleKind::ros2:
      return "ros2";
    case VehicleKind::px4_dds:
      return "px4_dds";
  }
  return "?";
}

std::vector<geometry::Polytope> make_map(const BridgeConfig& config) {
  std::vector<geometry::Polytope> map;
  for (const io::ObstacleSpec& o : config.scenario.obstacles) map.push_back(io::make_polytope(o));
  return map;
}

BridgeLinks make_links(const BridgeConfig& config) {
  std::shared_ptr<DdsParticipant> participant;
  if (config.uses_dds()) participant = std::make_shared<DdsParticipant>(config.dds);
  BridgeLinks links;
  switch (config.pilot) {
    case PilotKind::mavlink:
      links.pilot = std::make_unique<MavlinkPilotLink>(config.mavlink_pilot);
      break;
    case PilotKind::joystick:
      links.pilot = std::make_unique<JoystickPilotLink>(config.joystick);
      break;
    case PilotKind::ros2:
      links.pilot = std::make_unique<Ros2PilotLink>(participant, config.ros2_pilot);
      break;
  }
  switch (config.vehicle_kind) {
    case VehicleKind::mavlink:
      links.vehicle = std::make_unique<MavlinkVehicleLink>(config.vehicle);
      break;
    case VehicleKind::ros2:
      links.vehicle = std::make_unique<Ros2VehicleLink>(participant, config.ros2_vehicle);
      break;
    case VehicleKind::px4_dds:
      links.vehicle = std::make_unique<Px4VehicleLink>(participant, config.px4);
      break;
  }
  if (config.point_cloud)
    links.obstacles = std::make_unique<Ros2PointCloudLink>(participant, config.point_cloud_options);
  if (config.status)
    links.status = std::make_unique<Ros2StatusLink>(participant, config.status_options,
                                                    assist::to_string(config.scenario.assist.method));
  return links;
}

BridgeConfig parse_bridge_config(std::string_view yaml_text, std::string_view source_name,
                                 const std::string& base_dir) {
  const Context ctx{std::string(source_name)};
  if (yaml_text.size() > io::kMaxFileBytes)
    io::yaml::fail_text(ctx, YAML::Mark::null_mark(), "the file is larger than a configuration may be");
  YAML::Node root;
  try {
    root = YAML::Load(std::string(yaml_text));
  } catch (const YAML::Exception& e) {
    io::yaml::fail_text(ctx, e.mark, "malformed YAML: " + e.msg);
  }
  try {
    return parse_root(ctx, root, base_dir);
  } catch (const YAML::Exception& e) {
    io::yaml::fail_text(ctx, e.mark, "invalid configuration: " + e.msg);
  }
}

BridgeConfig load_bridge_config(const std::string& path) {
  const std::string text = io::read_input_file(path, io::kMaxFileBytes, "bridge configuration");
  const std::filesystem::path p(path);
  return parse_bridge_config(text, path, p.has_parent_path() ? p.parent_path().string() : ".");
}

}  // namespace safeteleop::bridge
