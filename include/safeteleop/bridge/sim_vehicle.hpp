#pragma once
// `safeteleop sim-vehicle`: our simulator behind MAVLink, acting as an autopilot does in SITL
// (docs/bridges.md).
//
// One SimVehicle::cycle(now), at SimVehicleOptions::rate (the autopilot's loop; 50 Hz default):
//   1. read what arrived: SET_POSITION_TARGET_LOCAL_NED (acceleration, velocity or position, by its
//   type_mask,
//      NED → ENU), COMMAND_LONG (mode / arm: acknowledged with COMMAND_ACK, accepted, recorded);
//   2. the acceleration the autopilot flies: the setpoint's acceleration; a velocity or position setpoint
//      through its own controller a = k_v (v_sp − v) [+ k_p (p_sp − p)]; no setpoint for longer than
//      setpoint_timeout (or none yet): its failsafe, braking to hover a = −k_v v;
//   3. one cycle of the scenario's flight (flight::Flight with method `none`: the command clipped to the
//      scenario's acceleration box, the vehicle model, disturbance and sensor noise of the file) — so the log
//      is the same log.csv / summary.json as `safeteleop run` writes, its a_operator column the command
//      flown;
//   4. send HEARTBEAT (1 Hz) and the state (LOCAL_POSITION_NED, and ODOMETRY when asked) to the remote.
// The simulated time advances by 1 / rate per cycle: call cycle() at that rate of wall-clock time.
// Setup throws InvalidArgument naming the field; cycle() does not throw (it allocates only the log row).

#include <array>
#include <cstdint>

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

struct SimVehicleCounters {
  std::uint64_t cycles = 0;
  std::uint64_t acceleration_setpoints = 0;
  std::uint64_t velocity_setpoints = 0;
  std::uint64_t position_setpoints = 0;
  std::uint64_t failsafe_cycles = 0;  ///< cycles flown on the failsafe (no fresh setpoint)
  std::uint64_t commands = 0;         ///< COMMAND_LONG received (acknowledged)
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
             flight::FlightOptions flight_options);
  /// One autopilot cycle at wall time `now` [s]. Precondition: !finished().
  void cycle(double now);
  [[nodiscard]] bool finished() const noexcept { return flight_.finished(); }
  [[nodiscard]] flight::Flight& flight() noexcept { return flight_; }
  [[nodiscard]] const flight::Flight& flight() const noexcept { return flight_; }
  [[nodiscard]] const SimVehicleCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] const SimVehicleOptions& options() const noexcept { return options_; }
  [[nodiscard]] Endpoint local() const noexcept { return socket_.local(); }
  /// The acceleration flown in the last cycle (before the box clip) [m/s², W].
  [[nodiscard]] const Vec3& last_command() const noexcept { return command_W_; }

 private:
  void read(double now);
  void transmit(std::size_t bytes) noexcept;

  SimVehicleOptions options_;
  flight::Flight flight_;
  UdpSocket socket_;
  mavlink::Parser parser_;
  mavlink::Encoder encoder_;
  mavlink::FrameBuffer out_{};
  std::array<std::uint8_t, 2048> in_{};
  SimVehicleCounters counters_;
  mavlink::SetPositionTargetLocalNed setpoint_{};
  double setpoint_at_ = -1e300;
  double next_heartbeat_ = -1e300;
  Vec3 command_W_ = Vec3::Zero();
};

}  // namespace safeteleop::bridge
