#pragma once
// `safeteleop sim-vehicle`: our simulator behind MAVLink, ROS 2 or PX4's DDS topics, acting as an autopilot
// does in SITL (docs/bridges.md).
//
// One SimVehicle::cycle(now), at SimVehicleOptions::rate (the autopilot's loop; 50 Hz default):
//   1. read what arrived through the transport (SimTransport): MAVLink SET_POSITION_TARGET_LOCAL_NED
//      (acceleration, velocity or position, by its type_mask, NED → ENU) and COMMAND_LONG (mode / arm:
//      acknowledged with COMMAND_ACK, accepted, recorded); ROS 2 geometry_msgs/AccelStamped (ros2_links.hpp);
//      PX4 OffboardControlMode + TrajectorySetpoint (finite fields = controlled) and VehicleCommand
//      (px4_links.hpp);
//   2. the acceleration the autopilot flies: the setpoint's acceleration; a velocity or position setpoint
//      through its own controller a = k_v (v_sp − v) [+ k_p (p_sp − p)]; no setpoint for longer than
//      setpoint_timeout (or none yet): its failsafe, braking to hover a = −k_v v;
//   3. one cycle of the scenario's flight (flight::Flight with method `none`: the command clipped to the
//      scenario's acceleration box, the vehicle model, disturbance and sensor noise of the file) — so the log
//      is the same log.csv / summary.json as `safeteleop run` writes, its a_operator column the command
//      flown;
//   4. publish the state: MAVLink HEARTBEAT (1 Hz) and LOCAL_POSITION_NED (+ ODOMETRY when asked); ROS 2
//      nav_msgs/Odometry; PX4 VehicleOdometry (NED, velocity in NED).
// The simulated time advances by 1 / rate per cycle: call cycle() at that rate of wall-clock time.
// Setup throws InvalidArgument naming the field; cycle() does not throw (it allocates only the log row).

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "safeteleop/bridge/mavlink.hpp"
#include "safeteleop/bridge/mavlink_links.hpp"
#include "safeteleop/bridge/udp.hpp"
#include "safeteleop/flight/flight.hpp"
#include "safeteleop/io/scenario.hpp"

namespace safeteleop::bridge {

struct SimVehicleOptions {
  Endpoint listen{kLoopback, 14580};  ///< where setpoints arrive (PX4 SITL's onboard port)
  Endpoint remote{kLoopback, 14540};  ///< where state goes (the bridge's vehicle.listen)
  std::uint8_t system_id = 1;
  std::uint8_t component_id = 1;  ///< MAV_COMP_ID_AUTOPILOT1
  double rate = 50.0;             ///< [Hz] autopilot loop and state messages
  bool odometry = false;          ///< also send ODOMETRY (frame LOCAL_NED, velocity in BODY_FRD, yaw 0)
  double setpoint_timeout = 0.5;  ///< [s] then the failsafe brakes
  double velocity_gain = 2.0;     ///< k_v [1/s]
  double position_gain = 1.0;     ///< k_p [1/s²]
  void validate() const;          ///< throws InvalidArgument naming "sim.<field>"
};

/// The setpoint the simulated autopilot flies (W, ENU), whichever transport brought it.
struct AutopilotSetpoint {
  bool acceleration = false, velocity = false, position = false;  ///< which parts are controlled
  Vec3 a_W = Vec3::Zero();
  Vec3 v_W = Vec3::Zero();
  Vec3 p_W = Vec3::Zero();
};

struct SimVehicleCounters;
/// The simulated autopilot's side of one transport. read(): the newest setpoint (and its arrival time) and
/// the commands that arrived (counted, arm / mode recorded); publish(): the state after the cycle.
class SimTransport {
 public:
  virtual ~SimTransport() = default;
  virtual void read(double now, AutopilotSetpoint& setpoint, double& received_at,
                    SimVehicleCounters& counters) = 0;
  virtual void publish(double now, double t_sim, const State& state, SimVehicleCounters& counters) = 0;
  [[nodiscard]] virtual std::string describe() const = 0;  ///< for the start line ("MAVLink system 1 on ...")
};

struct SimVehicleCounters {
  std::uint64_t cycles = 0;
  std::uint64_t acceleration_setpoints = 0;
  std::uint64_t velocity_setpoints = 0;
  std::uint64_t position_setpoints = 0;
  std::uint64_t failsafe_cycles = 0;  ///< cycles flown on the failsafe (no fresh setpoint)
  std::uint64_t commands = 0;         ///< COMMAND_LONG / VehicleCommand received (acknowledged on MAVLink)
  bool armed = false;                 ///< after an accepted arm request
  std::uint32_t custom_mode = 0;      ///< after an accepted mode request (its param2)
  std::uint64_t malformed = 0;        ///< frames the parser dropped
  std::uint64_t sent = 0;
};

class SimVehicle {
 public:
  /// `scenario`: the world and vehicle flown; its assist.rate is replaced by options.rate and its method by
  /// `none` (the assistance is the bridge's, not ours). `flight_options` as for flight::Flight (duration,
  /// seed, endless).
  SimVehicle(const io::Scenario& scenario, const SimVehicleOptions& options,
             flight::FlightOptions flight_options, std::unique_ptr<SimTransport> transport);
  /// Behind MAVLink (options.listen / remote / system_id / odometry).
  SimVehicle(const io::Scenario& scenario, const SimVehicleOptions& options,
             flight::FlightOptions flight_options);
  /// One autopilot cycle at wall time `now` [s]. Precondition: !finished().
  void cycle(double now);
  [[nodiscard]] bool finished() const noexcept { return flight_.finished(); }
  [[nodiscard]] flight::Flight& flight() noexcept { return flight_; }
  [[nodiscard]] const flight::Flight& flight() const noexcept { return flight_; }
  [[nodiscard]] const SimVehicleCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] const SimVehicleOptions& options() const noexcept { return options_; }
  [[nodiscard]] const SimTransport& transport() const noexcept { return *transport_; }
  /// The acceleration flown in the last cycle (before the box clip) [m/s², W].
  [[nodiscard]] const Vec3& last_command() const noexcept { return command_W_; }

 private:
  SimVehicleOptions options_;
  flight::Flight flight_;
  std::unique_ptr<SimTransport> transport_;
  SimVehicleCounters counters_;
  AutopilotSetpoint setpoint_{};
  double setpoint_at_ = -1e300;
  Vec3 command_W_ = Vec3::Zero();
};

/// MAVLink (UDP) transport: SimVehicleOptions::listen, remote, system_id, component_id, odometry.
[[nodiscard]] std::unique_ptr<SimTransport> make_mavlink_sim_transport(const SimVehicleOptions& options);

class DdsParticipant;
struct Ros2SimOptions {
  std::string odom_topic = "odom";
  std::string accel_topic = "cmd_accel";
  std::string world_frame = "odom";
  std::string body_frame = "base_link";
  /// [rad] the vehicle's constant heading (ENU, from east): the twist is in the body frame
  double yaw = 0.0;
  /// A simulated depth sensor: the points of `cloud_W` (the obstacles' surfaces, sensor_cloud()) within
  /// cloud_range of the vehicle, published as sensor_msgs/PointCloud2 (x, y, z FLOAT32, frame world_frame,
  /// BEST_EFFORT) on cloud_topic at cloud_rate. Empty: no cloud.
  std::vector<Vec3> cloud_W;
  std::string cloud_topic = "points";
  double cloud_rate = 15.0;  ///< [Hz]
  double cloud_range = 8.0;  ///< [m]
};
/// Points on (just inside) the surfaces of `obstacles`, `spacing` apart [m]: the returns a depth sensor would
/// give of them (a shell of thickness `spacing` of a grid; at most max_points, evenly thinned beyond).
[[nodiscard]] std::vector<Vec3> sensor_cloud(std::span<const geometry::Polytope> obstacles, double spacing,
                                             std::size_t max_points = 200000);
/// ROS 2 transport: reads geometry_msgs/AccelStamped (frame world_frame), publishes nav_msgs/Odometry (pose
/// in world_frame, twist in body_frame, REP 105).
[[nodiscard]] std::unique_ptr<SimTransport> make_ros2_sim_transport(
    std::shared_ptr<DdsParticipant> participant, const Ros2SimOptions& options);
struct Px4SimOptions {
  std::uint8_t system_id = 1;
  double yaw = 0.0;              ///< [rad] constant heading (ENU, from east); q of VehicleOdometry follows
  bool body_velocity = false;    ///< velocity_frame BODY_FRD (else NED)
  std::string version = "1.15";  ///< the px4_msgs release it speaks (px4_links.hpp kPx4Versions)
};
/// PX4 transport: reads fmu/in/{offboard_control_mode, trajectory_setpoint, vehicle_command}, publishes
/// fmu/out/vehicle_odometry (BEST_EFFORT, as PX4 does), in the px4_msgs layouts of `options.version`.
[[nodiscard]] std::unique_ptr<SimTransport> make_px4_sim_transport(
    std::shared_ptr<DdsParticipant> participant, const Px4SimOptions& options);

}  // namespace safeteleop::bridge
