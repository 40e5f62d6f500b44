#pragma once
// The MAVLink links of the bridge (UDP, MAVLink v2; docs/bridges.md):
//   MavlinkVehicleLink: to an autopilot (PX4, ArduPilot, `safeteleop sim-vehicle`): reads its HEARTBEAT and
//   its
//     state (LOCAL_POSITION_NED or ODOMETRY, NED → ENU here), sends our HEARTBEAT (1 Hz) and the setpoints
//     (SET_POSITION_TARGET_LOCAL_NED: acceleration only, type_mask 0x0C3F; zero velocity or a position when
//     the state is stale), and, only when the configuration asks, one mode switch and one arm request
//     (COMMAND_LONG, repeated until acknowledged, each one reported).
//   MavlinkPilotLink: from a ground station (QGroundControl, or any sender of MANUAL_CONTROL): appears to it
//   as
//     a vehicle (HEARTBEAT), reads MANUAL_CONTROL addressed to its system id.
// Samples out of order (older vehicle time, or a MANUAL_CONTROL sequence number behind the newest),
// duplicates, NaN fields, unsupported frames and other targets are dropped and counted (LinkCounters); a
// clock that goes back by more than restart_threshold, or after silence longer than it, is a restart of the
// peer: accepted, counted. poll() and send() never block, throw or allocate.

#include <array>
#include <cstdint>

#include "safeteleop/bridge/bridge.hpp"
#include "safeteleop/bridge/mavlink.hpp"
#include "safeteleop/bridge/udp.hpp"

namespace safeteleop::bridge {

inline constexpr std::uint32_t kLoopback = 0x7F000001;

/// Reads every datagram waiting on `socket` (never blocks) into `buffer` and parses each with `parser`,
/// calling on_frame(frame, sender) for every valid frame; returns the number of datagrams read. The one
/// receive loop of the MAVLink links and of sim-vehicle; allocation-free.
template <typename OnFrame>
std::size_t receive_frames(UdpSocket& socket, std::span<std::uint8_t> buffer, mavlink::Parser& parser,
                           OnFrame&& on_frame) noexcept {
  std::size_t datagrams = 0;
  Endpoint from;
  for (std::size_t n = socket.receive(buffer, from); n > 0; n = socket.receive(buffer, from)) {
    ++datagrams;
    parser.parse_datagram(buffer.first(n), [&](const mavlink::Frame& frame) { on_frame(frame, from); });
  }
  return datagrams;
}

enum class StateMessage : std::uint8_t { local_position_ned, odometry };
[[nodiscard]] const char* to_string(StateMessage message) noexcept;
/// The mode switch the vehicle link may request (MAV_CMD_DO_SET_MODE), only when configured.
enum class ModeRequest : std::uint8_t {
  none,              ///< never switch modes (the default)
  px4_offboard,      ///< base mode CUSTOM, PX4 main mode 6 (OFFBOARD)
  ardupilot_guided,  ///< base mode CUSTOM, ArduCopter mode 4 (GUIDED)
};
[[nodiscard]] const char* to_string(ModeRequest mode) noexcept;

struct MavlinkVehicleOptions {
  Endpoint listen{kLoopback, 14540};  ///< where the autopilot sends (PX4 SITL's offboard port)
  Endpoint remote{};                  ///< where we send; not set: the sender of the first valid frame
  std::uint8_t system_id = 1;         ///< ours: a companion computer of the vehicle's system
  std::uint8_t component_id = 191;    ///< MAV_COMP_ID_ONBOARD_COMPUTER
  std::uint8_t target_system = 1;     ///< the autopilot (frames of other systems are counted, dropped)
  std::uint8_t target_component = 1;
  StateMessage state = StateMessage::local_position_ned;
  ModeRequest mode = ModeRequest::none;
  bool arm = false;               ///< send MAV_CMD_COMPONENT_ARM_DISARM(1): only if true
  double heartbeat_period = 1.0;  ///< [s]
  double command_delay = 1.0;     ///< [s] of streaming setpoints before a mode / arm request (PX4 needs them)
  double restart_threshold = 0.5;  ///< [s], see the header comment
  void validate() const;           ///< throws InvalidArgument naming "vehicle.<field>"
};

/// What the vehicle link saw of the autopilot (for the status line).
struct VehicleStatus {
  double last_heartbeat = kNever;  ///< bridge clock [s]
  bool armed = false;
  std::uint32_t custom_mode = 0;
  std::uint8_t autopilot = 0;
  std::uint16_t last_command = 0;      ///< the last COMMAND_LONG we sent (0 = none)
  std::uint8_t last_ack_result = 255;  ///< its COMMAND_ACK result (0 = accepted; 255 = none yet)
  int commands_sent = 0;
};

class MavlinkVehicleLink final : public VehicleLink {
 public:
  explicit MavlinkVehicleLink(const MavlinkVehicleOptions& options);  ///< binds the socket (throws)
  void poll(double now, VehicleSample& newest) noexcept override;
  void send(double now, const Setpoint& setpoint) noexcept override;
  [[nodiscard]] const LinkCounters& counters() const noexcept override { return counters_; }
  [[nodiscard]] const char* name() const noexcept override { return "mavlink"; }
  [[nodiscard]] const VehicleStatus& status() const noexcept { return status_; }
  [[nodiscard]] const mavlink::ParserCounters& parser_counters() const noexcept { return parser_.counters(); }
  [[nodiscard]] Endpoint local() const noexcept { return socket_.local(); }
  [[nodiscard]] Endpoint remote() const noexcept { return remote_; }

 private:
  void handle(double now, const mavlink::Frame& frame, VehicleSample& newest) noexcept;
  void accept_state(double now, double vehicle_time, const State& state, VehicleSample& newest) noexcept;
  void transmit(std::size_t bytes) noexcept;
  void request_commands(double now) noexcept;

  MavlinkVehicleOptions options_;
  UdpSocket socket_;
  Endpoint remote_;
  mavlink::Parser parser_;
  mavlink::Encoder encoder_;
  mavlink::FrameBuffer out_{};
  std::array<std::uint8_t, 2048> in_{};
  LinkCounters counters_;
  VehicleStatus status_;
  double last_vehicle_time_ = kNever;
  double last_accepted_at_ = kNever;
  int last_seq_ = -1;
  double next_heartbeat_ = kNever;
  double streaming_since_ = kNever;
  double next_command_ = kNever;
  bool mode_done_ = false;
  bool arm_done_ = false;
};

/// MANUAL_CONTROL axes → world axes: each world axis takes one MANUAL_CONTROL axis (x, y, z, r), optionally
/// negated.
struct ManualAxis {
  char axis = 'x';  ///< 'x' | 'y' | 'z' | 'r'
  bool negate = false;
};

struct MavlinkPilotOptions {
  Endpoint listen{kLoopback, 14551};  ///< where the ground station sends MANUAL_CONTROL
  Endpoint remote{};           ///< where our heartbeats go; not set: the sender of the first valid frame
  std::uint8_t system_id = 1;  ///< the vehicle id the ground station sees (MANUAL_CONTROL.target)
  std::uint8_t component_id = 1;
  ManualAxis forward{'x', false};  ///< +x_W: pitch stick forward
  ManualAxis left{'y', true};      ///< +y_W: roll stick left (MANUAL_CONTROL y is right-positive)
  ManualAxis up{'z', false};       ///< +z_W: throttle up
  double throttle_centre = 500.0;  ///< z at which vertical is zero (QGroundControl sends z in 0..1000)
  double throttle_min = 0.0;       ///< z of full down (QGroundControl 0; a sender of -1000..1000: -1000)
  int hold_button = -1;            ///< bit of buttons that holds (brake to hover); -1 = none
  double heartbeat_period = 1.0;   ///< [s]
  void validate() const;           ///< throws InvalidArgument naming "pilot.<field>"
};

class MavlinkPilotLink final : public PilotLink {
 public:
  explicit MavlinkPilotLink(const MavlinkPilotOptions& options);
  void poll(double now, PilotSample& newest) noexcept override;
  [[nodiscard]] const LinkCounters& counters() const noexcept override { return counters_; }
  [[nodiscard]] const char* name() const noexcept override { return "mavlink"; }
  [[nodiscard]] const mavlink::ParserCounters& parser_counters() const noexcept { return parser_.counters(); }
  [[nodiscard]] Endpoint local() const noexcept { return socket_.local(); }

  /// The normalised stick of a MANUAL_CONTROL message under `options` (exposed for tests).
  [[nodiscard]] static Vec3 stick_of(const mavlink::ManualControl& m,
                                     const MavlinkPilotOptions& options) noexcept;

 private:
  MavlinkPilotOptions options_;
  UdpSocket socket_;
  Endpoint remote_;
  mavlink::Parser parser_;
  mavlink::Encoder encoder_;
  mavlink::FrameBuffer out_{};
  std::array<std::uint8_t, 2048> in_{};
  LinkCounters counters_;
  int last_seq_ = -1;
  double next_heartbeat_ = kNever;
};

}  // namespace safeteleop::bridge
