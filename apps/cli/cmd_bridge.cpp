// `safeteleop bridge CONFIG.yaml [--duration T] [--out DIR] [--status-period S]`: the assistant between a
// real pilot and a real vehicle over MAVLink, ROS 2 or PX4's DDS topics (bridge::Bridge at the scenario's
// assist.rate; docs/bridges.md). Prints what
// it does: the links at start, every link event at once (state lost / recovered, pilot lost / recovered,
// commands sent and their acknowledgements), a status line per period, and the totals at the end (SIGINT /
// SIGTERM or --duration). With --out, DIR/bridge_log.csv has one row per cycle.

#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "safeteleop/bridge/bridge.hpp"
#include "safeteleop/bridge/config.hpp"
#include "safeteleop/bridge/joystick.hpp"
#include "safeteleop/bridge/loop.hpp"
#include "safeteleop/bridge/mavlink_links.hpp"
#include "safeteleop/bridge/px4_links.hpp"
#include "safeteleop/bridge/ros2_links.hpp"
#include "safeteleop/io/log.hpp"

namespace safeteleop::cli {

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int /*signal*/) { g_stop.store(true); }

struct BridgeArgs {
  std::string config;
  double duration = 0.0;
  std::string out;
  double status_period = 1.0;
};

std::string faults(const bridge::LinkCounters& c) {
  return "malformed " + std::to_string(c.malformed) + ", out of order " + std::to_string(c.out_of_order) +
         ", duplicates " + std::to_string(c.duplicates) + ", sequence gaps " +
         std::to_string(c.sequence_gaps) + ", invalid " + std::to_string(c.invalid_values) +
         ", other target " + std::to_string(c.wrong_target) + ", wrong frame " +
         std::to_string(c.wrong_frame) + ", restarts " + std::to_string(c.restarts) + ", send failures " +
         std::to_string(c.send_failures);
}

const char* ack_text(std::uint8_t result) {
  switch (result) {
    case 0:
      return "accepted";
    case 1:
      return "temporarily rejected";
    case 2:
      return "denied";
    case 3:
      return "unsupported";
    case 4:
      return "failed";
    case 5:
      return "in progress";
    default:
      return "no answer yet";
  }
}

int run_bridge(const BridgeArgs& args) {
  require(args.duration >= 0.0, "--duration", "must be >= 0 (0 = until interrupted)", args.duration);
  require(args.status_period > 0.0, "--status-period", "must be > 0", args.status_period);
  const bridge::BridgeConfig config = bridge::load_bridge_config(args.config);
  std::vector<geometry::Polytope> map = bridge::make_map(config);

  bridge::BridgeLinks links = bridge::make_links(config);
  const auto* joystick = dynamic_cast<const bridge::JoystickPilotLink*>(links.pilot.get());
  const auto* mavlink_vehicle = dynamic_cast<const bridge::MavlinkVehicleLink*>(links.vehicle.get());
  const auto* px4_vehicle = dynamic_cast<const bridge::Px4VehicleLink*>(links.vehicle.get());
  std::string pilot_text;
  if (const auto* p = dynamic_cast<const bridge::MavlinkPilotLink*>(links.pilot.get())) {
    pilot_text = "MANUAL_CONTROL on " + p->local().to_string();
  } else if (const auto* r = dynamic_cast<const bridge::Ros2PilotLink*>(links.pilot.get())) {
    pilot_text = std::string("ROS 2 ") +
                 (config.ros2_pilot.input == bridge::Ros2PilotInput::joy ? "sensor_msgs/Joy"
                                                                         : "geometry_msgs/AccelStamped") +
                 " on DDS topic " + r->topic() + " (" + bridge::to_string(config.ros2_pilot.qos) + ")";
  } else {
    pilot_text = "game controller (SDL2), hold button '" + config.joystick.hold_button + "'";
  }
  std::string vehicle_text;
  if (mavlink_vehicle != nullptr) {
    vehicle_text =
        "MAVLink system " + std::to_string(int(config.vehicle.target_system)) + " on " +
        mavlink_vehicle->local().to_string() + ", sending to " +
        (config.vehicle.remote.valid() ? config.vehicle.remote.to_string() : std::string("its address")) +
        "; state from " + bridge::to_string(config.vehicle.state) +
        "; mode request: " + bridge::to_string(config.vehicle.mode) +
        ", arm: " + (config.vehicle.arm ? "yes" : "never");
  } else if (px4_vehicle != nullptr) {
    vehicle_text = "PX4 offboard over DDS (px4_msgs " + config.px4.version + ", domain " +
                   std::to_string(config.dds.domain_id) +
                   (config.dds.ros_namespace.empty() ? "" : ", namespace ") + config.dds.ros_namespace +
                   "); offboard request: " + (config.px4.offboard ? "yes" : "never") +
                   ", arm: " + (config.px4.arm ? "yes" : "never");
  } else {
    vehicle_text = "ROS 2 over DDS (domain " + std::to_string(config.dds.domain_id) +
                   "): nav_msgs/Odometry on " + config.ros2_vehicle.odom_topic +
                   ", geometry_msgs/AccelStamped to " + config.ros2_vehicle.accel_topic + " (frame " +
                   config.ros2_vehicle.world_frame + ")";
  }
  bridge::Bridge b(config.scenario.assist, std::move(map), config.bridge, std::move(links));
  const bridge::VehicleLink& vehicle = b.vehicle();

  std::cout << "bridge: " << assist::to_string(config.scenario.assist.method) << " at "
            << config.scenario.assist.rate << " Hz, map " << config.scenario.obstacles.size()
            << " obstacles of " << config.scenario_path << "\n  pilot: " << pilot_text
            << "\n  vehicle: " << vehicle_text << "; stale state (> " << config.bridge.state_timeout
            << " s): " << bridge::to_string(config.bridge.on_stale_state)
            << (config.status
                    ? "\n  status: diagnostic_msgs/DiagnosticArray on " + config.status_options.topic
                    : std::string())
            << std::endl;

  std::FILE* log = nullptr;
  if (!args.out.empty()) {
    std::filesystem::create_directories(args.out);
    log = std::fopen((args.out + "/bridge_log.csv").c_str(), "w");
    require(log != nullptr, "--out", "cannot write bridge_log.csv in", args.out);
    std::fputs(
        "t,mode,status,px,py,pz,vx,vy,vz,a_op_x,a_op_y,a_op_z,a_x,a_y,a_z,clearance,state_age,cycle_us\n",
        log);
  }
  std::vector<double> cycle_us;
  cycle_us.reserve(
      static_cast<std::size_t>(config.scenario.assist.rate * (args.duration > 0 ? args.duration : 3600)) +
      16);

  g_stop.store(false);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  double next_status = 0.0;
  int last_command = 0;
  std::uint8_t last_ack = 255;
  std::uint64_t commands_seen = 0;
  const bridge::LoopStats loop = bridge::run_at_rate(config.scenario.assist.rate, g_stop, [&](double now) {
    const bridge::CycleReport& r = b.cycle(now);
    if (cycle_us.size() < cycle_us.capacity()) cycle_us.push_back(r.cycle_us);
    if (r.events & bridge::kEventFirstState)
      std::cout << "t " << now << " s: first vehicle state" << std::endl;
    if (r.events & bridge::kEventStateLost)
      std::cout << "t " << now << " s: vehicle state LOST (none for " << config.bridge.state_timeout
                << " s): "
                << (config.bridge.on_stale_state == bridge::StaleAction::brake
                        ? "braking to hover (zero-velocity setpoints)"
                        : "holding the last position (position setpoints)")
                << std::endl;
    if (r.events & bridge::kEventStateRecovered)
      std::cout << "t " << now << " s: vehicle state back" << std::endl;
    if (r.events & bridge::kEventPilotLost)
      std::cout << "t " << now << " s: pilot input LOST (none for " << config.bridge.pilot_timeout
                << " s): braking to hover through the assistant" << std::endl;
    if (r.events & bridge::kEventPilotRecovered)
      std::cout << "t " << now << " s: pilot input back" << std::endl;
    if (px4_vehicle != nullptr && static_cast<std::uint64_t>(px4_vehicle->commands_sent()) != commands_seen) {
      commands_seen = static_cast<std::uint64_t>(px4_vehicle->commands_sent());
      std::cout << "t " << now << " s: sent VehicleCommand "
                << (commands_seen == 1 && config.px4.offboard ? "DO_SET_MODE (offboard)"
                                                              : "COMPONENT_ARM_DISARM (arm)")
                << std::endl;
    }
    if (mavlink_vehicle != nullptr) {
      const bridge::VehicleStatus& vs = mavlink_vehicle->status();
      if (static_cast<std::uint64_t>(vs.commands_sent) != commands_seen) {
        commands_seen = static_cast<std::uint64_t>(vs.commands_sent);
        std::cout << "t " << now << " s: sent COMMAND_LONG "
                  << (vs.last_command == 176
                          ? "DO_SET_MODE (" + std::string(bridge::to_string(config.vehicle.mode)) + ")"
                          : std::string("COMPONENT_ARM_DISARM (arm)"))
                  << std::endl;
      }
      if (vs.last_command != last_command || vs.last_ack_result != last_ack) {
        if (vs.last_ack_result != 255)
          std::cout << "t " << now << " s: COMMAND_ACK " << vs.last_command << ": "
                    << ack_text(vs.last_ack_result) << std::endl;
        last_command = vs.last_command;
        last_ack = vs.last_ack_result;
      }
    }
    if (now >= next_status) {
      next_status += args.status_period;
      char line[512];
      std::snprintf(
          line, sizeof line,
          "t %6.1f s  %-17s %-12s |a_corr| %.2f m/s2  clearance %.2f m  state age %.0f ms  cycle %.0f us  "
          "pilot %llu  state %llu  dropped %llu",
          now, bridge::to_string(r.mode), r.assistant_ran ? assist::to_string(r.result.status) : "-",
          r.result.a_corrective.norm(), r.clearance, 1e3 * r.state_age, r.cycle_us,
          static_cast<unsigned long long>(b.pilot().counters().accepted),
          static_cast<unsigned long long>(vehicle.counters().accepted),
          static_cast<unsigned long long>(b.pilot().counters().malformed + vehicle.counters().malformed +
                                          vehicle.counters().out_of_order + vehicle.counters().duplicates));
      std::cout << line << std::endl;
    }
    if (log != nullptr) {
      const Vec3& a = r.setpoint.a_W;
      std::fprintf(log,
                   "%.6f,%s,%s,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.3f\n",
                   now, bridge::to_string(r.mode), r.assistant_ran ? assist::to_string(r.result.status) : "-",
                   r.state.p_W.x(), r.state.p_W.y(), r.state.p_W.z(), r.state.v_W.x(), r.state.v_W.y(),
                   r.state.v_W.z(), r.a_operator.x(), r.a_operator.y(), r.a_operator.z(), a.x(), a.y(), a.z(),
                   r.clearance, r.state_age, r.cycle_us);
    }
    return args.duration <= 0.0 || now < args.duration;
  });
  if (log != nullptr) std::fclose(log);
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);

  const bridge::BridgeCounters& c = b.counters();
  std::cout << "bridge: " << c.cycles << " cycles (" << loop.overruns << " overruns, latest start "
            << loop.max_lateness_us << " us late); assisting " << c.cycles_by_mode[1] << ", pilot lost "
            << c.cycles_by_mode[2] << ", hold " << c.cycles_by_mode[3] << ", state stale "
            << c.cycles_by_mode[4] << ", waiting for state " << c.cycles_by_mode[0] << "; state lost "
            << c.state_lost << " times, pilot lost " << c.pilot_lost << " times\n";
  if (!cycle_us.empty()) {
    std::cout << "  cycle time: median " << io::percentile(cycle_us, 0.5) << " us, p99 "
              << io::percentile(cycle_us, 0.99) << " us, max " << io::percentile(cycle_us, 1.0) << " us\n";
  }
  std::cout << "  pilot (" << b.pilot().name() << "): " << b.pilot().counters().accepted << " samples; "
            << faults(b.pilot().counters()) << "\n  vehicle: " << vehicle.counters().accepted << " states, "
            << vehicle.counters().sent << " datagrams sent; " << faults(vehicle.counters()) << "\n";
  if (joystick != nullptr)
    std::cout << "  game controller: " << joystick->connects() << " connections, "
              << joystick->rumble_commands() << " rumble commands\n";
  if (const auto* cloud = dynamic_cast<const bridge::Ros2PointCloudLink*>(b.obstacle_link())) {
    const region::SensorFrameReport& f = cloud->sensor().report();
    std::cout << "  obstacles (" << cloud->name() << "): " << cloud->decode().frames << " frames; "
              << faults(cloud->counters()) << "; points beyond capacity " << cloud->decode().points_truncated
              << "; last frame: " << f.points_in << " points, " << f.voxels_confirmed << " confirmed voxels, "
              << f.obstacles << " obstacles" << (f.overflow ? " (a capacity was exceeded)" : "")
              << "; dropped beyond assist.max_obstacles " << b.counters().sensor_obstacles_dropped << "\n";
  }
  if (const bridge::StatusLink* status = b.status_link())
    std::cout << "  status (" << status->name() << "): " << status->counters().sent << " messages sent, "
              << status->counters().send_failures << " refused\n";
  if (!args.out.empty()) std::cout << "log: " << args.out << "/bridge_log.csv\n";
  return kExitOk;
}

}  // namespace

void add_bridge_command(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<BridgeArgs>();
  CLI::App* cmd = app.add_subcommand(
      "bridge", "put the assistant between a real pilot and a real vehicle (MAVLink, ROS 2, PX4 DDS)");
  cmd->add_option("config", args->config, "bridge configuration (YAML, docs/bridges.md)")->required();
  cmd->add_option("--duration", args->duration, "stop after T seconds (0 = until Ctrl-C)");
  cmd->add_option("--out", args->out, "folder for bridge_log.csv (one row per cycle)");
  cmd->add_option("--status-period", args->status_period, "seconds between status lines");
  cmd->callback([args, &exit_code] { exit_code = run_bridge(*args); });
}

}  // namespace safeteleop::cli
