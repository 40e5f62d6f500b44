// `safeteleop sim-vehicle SCENARIO [--mavlink LISTEN [--remote ADDR] [--odometry] | --ros2 | --px4-dds]
// [--domain D] [--namespace NS] [--loopback] [--rate HZ] [--duration T] [--seed S] [--out DIR]`: our
// simulator behind MAVLink (default), ROS 2 topics or PX4's uXRCE-DDS topics, as an autopilot in SITL
// (bridge::SimVehicle; docs/bridges.md). It runs in real time until the scenario's duration (or --duration)
// or SIGINT / SIGTERM, then writes the same report as `safeteleop run` (log.csv, summary.json, figures) for
// the time flown.

#include <atomic>
#include <cmath>
#include <csignal>
#include <iostream>
#include <memory>
#include <numbers>
#include <string>

#include "cli_method.hpp"
#include "commands.hpp"
#include "safeteleop/bridge/dds.hpp"
#include "safeteleop/bridge/loop.hpp"
#include "safeteleop/bridge/sim_vehicle.hpp"
#include "safeteleop/flight/runner.hpp"
#include "safeteleop/io/scenario.hpp"
#include "safeteleop/report/report.hpp"

namespace safeteleop::cli {

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int /*signal*/) { g_stop.store(true); }

struct SimArgs {
  std::string scenario;
  std::string listen = "127.0.0.1:14580";
  std::string remote = "127.0.0.1:14540";
  double rate = 50.0;
  bool odometry = false;
  bool ros2 = false;
  bool px4_dds = false;
  double yaw_deg = 0.0;
  bool point_cloud = false;
  double cloud_spacing = 0.05;
  bool body_velocity = false;
  std::string px4_version = "1.15";
  bridge::DdsOptions dds;
  double duration = 0.0;
  std::uint64_t seed = 0;
  bool seed_set = false;
  std::string out;
};

int run_sim(const SimArgs& args) {
  const io::Scenario scenario = io::load_scenario(args.scenario);
  print_warnings(scenario, args.scenario);
  bridge::SimVehicleOptions options;
  options.listen = bridge::Endpoint::parse(args.listen, "--mavlink");
  options.remote = bridge::Endpoint::parse(args.remote, "--remote");
  options.rate = args.rate;
  options.odometry = args.odometry;
  flight::FlightOptions flight_options;
  if (args.duration != 0.0) {
    require(args.duration > 0.0, "--duration", "must be > 0", args.duration);
    flight_options.duration = args.duration;
  }
  if (args.seed_set) flight_options.seed = args.seed;
  flight_options.record_timing = false;
  require(!(args.ros2 && args.px4_dds), "--ros2", "cannot be used together with --px4-dds");
  std::unique_ptr<bridge::SimTransport> transport;
  if (args.ros2 || args.px4_dds) {
    auto participant = std::make_shared<bridge::DdsParticipant>(args.dds);
    require(std::isfinite(args.yaw_deg), "--yaw", "must be finite", args.yaw_deg);
    const double yaw = args.yaw_deg * std::numbers::pi / 180.0;
    if (args.ros2) {
      bridge::Ros2SimOptions ros2;
      ros2.yaw = yaw;
      if (args.point_cloud) {
        std::vector<geometry::Polytope> shapes;
        for (const io::ObstacleSpec& o : scenario.obstacles)
          if (!o.motion) shapes.push_back(io::make_polytope(o));
        ros2.cloud_W = bridge::sensor_cloud(shapes, args.cloud_spacing);
        std::cout << "sim-vehicle: depth sensor of " << ros2.cloud_W.size() << " surface points ("
                  << args.cloud_spacing << " m apart, range " << ros2.cloud_range << " m) on "
                  << participant->dds_topic(ros2.cloud_topic, "--point-cloud") << " at " << ros2.cloud_rate
                  << " Hz" << std::endl;
      }
      transport = bridge::make_ros2_sim_transport(participant, ros2);
    } else {
      bridge::Px4SimOptions px4;
      px4.system_id = options.system_id;
      px4.yaw = yaw;
      px4.body_velocity = args.body_velocity;
      px4.version = args.px4_version;
      transport = bridge::make_px4_sim_transport(participant, px4);
    }
  } else {
    transport = bridge::make_mavlink_sim_transport(options);
  }
  bridge::SimVehicle sim(scenario, options, flight_options, std::move(transport));
  std::cout << "sim-vehicle: " << scenario.name << " (" << io::vehicle_model_name(scenario.vehicle.model)
            << "), " << sim.transport().describe() << ", state at " << options.rate << " Hz, "
            << sim.flight().scenario().duration << " s" << std::endl;

  g_stop.store(false);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  double next_status = 1.0;
  const bridge::LoopStats loop = bridge::run_at_rate(options.rate, g_stop, [&](double now) {
    sim.cycle(now);
    if (now >= next_status) {
      next_status += 1.0;
      const State x = sim.flight().true_state();
      std::cout << "t " << sim.flight().t() << " s  p [" << x.p_W.transpose() << "]  v [" << x.v_W.transpose()
                << "]  clearance " << sim.flight().clearance() << " m  setpoints "
                << sim.counters().acceleration_setpoints
                << (sim.counters().failsafe_cycles > 0 ? "  failsafe cycles " : "")
                << (sim.counters().failsafe_cycles > 0 ? std::to_string(sim.counters().failsafe_cycles) : "")
                << std::endl;
    }
    return !sim.finished();
  });
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);

  const flight::RunOutput run = flight::output_of(sim.flight());
  const bridge::SimVehicleCounters& c = sim.counters();
  std::cout << "sim-vehicle: " << c.cycles << " cycles (" << loop.overruns
            << " overruns), setpoints: acceleration " << c.acceleration_setpoints << ", velocity "
            << c.velocity_setpoints << ", position " << c.position_setpoints << "; failsafe cycles "
            << c.failsafe_cycles << ", commands " << c.commands << ", malformed frames " << c.malformed
            << "\n";
  std::cout << report::summary_table(run.summary, run.scenario.goal.has_value());
  if (!args.out.empty()) {
    (void)report::write_run(run, args.out);
    std::cout << "report: " << args.out << "/ (log.csv, summary.json, figures)\n";
  }
  return kExitOk;
}

}  // namespace

void add_sim_vehicle_command(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<SimArgs>();
  CLI::App* cmd = app.add_subcommand(
      "sim-vehicle", "our simulator behind MAVLink, ROS 2 or PX4 DDS, like an autopilot in SITL");
  cmd->add_option("scenario", args->scenario, "scenario file (world, vehicle model, limits)")->required();
  cmd->add_option("--mavlink", args->listen, "address to listen on for setpoints (HOST:PORT)");
  cmd->add_option("--remote", args->remote, "address the state is sent to (the bridge's vehicle.listen)");
  cmd->add_option("--rate", args->rate, "autopilot loop and state rate [Hz]");
  cmd->add_flag("--odometry", args->odometry, "send ODOMETRY as well as LOCAL_POSITION_NED");
  cmd->add_flag("--ros2", args->ros2,
                "ROS 2 topics instead of MAVLink: nav_msgs/Odometry on odom, geometry_msgs/AccelStamped from "
                "cmd_accel (frame odom)");
  cmd->add_flag("--px4-dds", args->px4_dds,
                "PX4 uXRCE-DDS topics instead of MAVLink: fmu/out/vehicle_odometry, fmu/in/{offboard_control_"
                "mode, trajectory_setpoint, vehicle_command}");
  cmd->add_option(
      "--yaw", args->yaw_deg,
      "DDS: the vehicle's constant heading [deg, ENU from east] in the odometry (body-frame twist)");
  cmd->add_flag(
      "--point-cloud", args->point_cloud,
      "--ros2: also publish a simulated depth sensor's sensor_msgs/PointCloud2 of the static obstacles "
      "on points");
  cmd->add_option("--cloud-spacing", args->cloud_spacing, "--point-cloud: surface point spacing [m]");
  cmd->add_flag("--body-velocity", args->body_velocity, "--px4-dds: VehicleOdometry velocity in BODY_FRD");
  cmd->add_option("--px4-version", args->px4_version,
                  "--px4-dds: the px4_msgs release to speak (1.14 ... 1.18)");
  cmd->add_option("--domain", args->dds.domain_id, "DDS domain id (ROS_DOMAIN_ID)");
  cmd->add_option("--namespace", args->dds.ros_namespace, "ROS namespace of the topics (e.g. /uav1)");
  cmd->add_flag("--loopback", args->dds.loopback_only, "DDS on 127.0.0.1 only (unicast discovery)");
  cmd->add_option("--duration", args->duration, "seconds to fly (default: the scenario's duration)");
  cmd->add_option("--seed", args->seed, "run seed (default: the scenario's)")
      ->each([args](const std::string&) { args->seed_set = true; });
  cmd->add_option("--out", args->out, "folder for the report (log.csv, summary.json, figures)");
  cmd->callback([args, &exit_code] { exit_code = run_sim(*args); });
}

}  // namespace safeteleop::cli
