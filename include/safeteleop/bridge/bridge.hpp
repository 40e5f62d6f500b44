#pragma once
// The bridge: the assistant between a real pilot and a real vehicle (docs/bridges.md).
//
// One Bridge::cycle(now), at the assistant's rate, in this order:
//   1. poll every link (never blocks): the newest pilot sample and the newest vehicle state replace the held
//      ones; the sensor link (if any) gives this frame's obstacles, listed after the static map's;
//   2. the vehicle state: none yet → nothing is sent (Mode::waiting_for_state); older than
//      BridgeOptions::state_timeout → never acted on: the vehicle is told to brake to hover (a zero-velocity
//      setpoint, flown by the autopilot's own estimator) or to hold the last known position
//      (BridgeOptions::on_stale_state; Mode::state_stale);
//   3. the pilot's command: the stick sample shaped (dead zone, expo) and mapped (operators::HmiMapping) to
//      a_operator [m/s²], scaled per axis to the acceleration box; no sample for longer than
//      BridgeOptions::pilot_timeout (Mode::pilot_lost), or the hold button pressed (Mode::hold): a_operator =
//      braking to hover, −v / brake_time_constant clipped to the box, still through the assistant;
//   4. a_assisted = Assistant::step(now, state, a_operator, map obstacles);
//   5. the vehicle link sends a_assisted (an acceleration-only setpoint), the pilot link gets the cue (the
//      correction's size, for rumble / haptics), the cycle's CycleReport is filled and handed to the status
//      link (if any).
// A link fault is counted, never thrown: malformed frames, out-of-order or duplicate samples, sequence gaps,
// a vehicle that stops sending state (Event::state_lost after state_timeout, Event::state_recovered when
// fresh state comes back) and a pilot that stops sending (Event::pilot_lost / pilot_recovered). Real-time
// contract: construction allocates and validates (throws InvalidArgument naming the field); cycle() is
// noexcept and allocation-free (tests/bridge counts), its cost the assistant's step plus the parse of what
// arrived. Units: SI; frames: world W = ENU, z up (NED / FRD only inside the MAVLink and PX4 links).

#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/core/types.hpp"
#include "safeteleop/geometry/polytope.hpp"
#include "safeteleop/operator/hmi.hpp"

namespace safeteleop::bridge {

inline constexpr double kNever = -std::numeric_limits<double>::infinity();

/// The pilot's newest sample: normalised stick deflection per world axis (x forward = +x_W, y left = +y_W,
/// z up), each in [-1, 1], before shaping.
struct PilotSample {
  Vec3 stick = Vec3::Zero();
  /// A pilot link that receives accelerations (ROS 2 geometry_msgs/AccelStamped) sets `acceleration` and
  /// a_W [m/s², W]: a_operator = a_W, no shaping or mapping (the assistant still enforces the limits).
  bool acceleration = false;
  Vec3 a_W = Vec3::Zero();
  bool hold = false;           ///< the stop / hold button
  double t_received = kNever;  ///< bridge clock [s]
  std::uint64_t samples = 0;   ///< accepted since start
};

/// The vehicle's newest state, in W (ENU).
struct VehicleSample {
  State state{};
  double t_received = kNever;  ///< bridge clock [s]
  std::uint64_t samples = 0;
};

/// What the bridge asks of the vehicle this cycle.
struct Setpoint {
  enum class Kind : std::uint8_t {
    none,          ///< nothing sent (no state yet)
    acceleration,  ///< a_W: the assisted command
    velocity,      ///< v_W = 0: brake to hover with the autopilot's own estimate (stale state)
    position,      ///< p_W: hold the last known position (stale state)
  };
  Kind kind = Kind::none;
  Vec3 a_W = Vec3::Zero();
  Vec3 v_W = Vec3::Zero();
  Vec3 p_W = Vec3::Zero();
};

/// Faults and traffic of one link (all monotone counters).
struct LinkCounters {
  std::uint64_t datagrams = 0;      ///< received
  std::uint64_t accepted = 0;       ///< samples that became the newest one
  std::uint64_t malformed = 0;      ///< frames the parser dropped (bad CRC, truncated, signed, v1, bad flags)
  std::uint64_t unknown = 0;        ///< frames of messages the link does not use
  std::uint64_t out_of_order = 0;   ///< samples older than the newest one (dropped)
  std::uint64_t duplicates = 0;     ///< samples equal in time to the newest one (dropped)
  std::uint64_t sequence_gaps = 0;  ///< frames missing by the sender's sequence numbers
  std::uint64_t invalid_values = 0;  ///< NaN / out-of-range fields, unsupported frames (dropped)
  std::uint64_t wrong_target = 0;    ///< addressed to another system
  std::uint64_t wrong_frame = 0;    ///< a frame_id / coordinate frame other than the configured one (dropped)
  std::uint64_t sent = 0;           ///< datagrams sent
  std::uint64_t send_failures = 0;  ///< refused by the kernel
  std::uint64_t restarts = 0;       ///< the peer's clock went back (a reboot / restart): accepted
};

/// A source of the pilot's stick (game controller, MAVLink MANUAL_CONTROL, ...).
class PilotLink {
 public:
  virtual ~PilotLink() = default;
  /// Reads what waits (never blocks, never allocates) and updates `newest`; also sends the link's heartbeats.
  virtual void poll(double now, PilotSample& newest) noexcept = 0;
  /// The assistant's cue this cycle, in [0, 1] (0 = no correction): rumble / haptics where the device has
  /// them.
  virtual void cue(double /*strength*/) noexcept {}
  [[nodiscard]] virtual const LinkCounters& counters() const noexcept = 0;
  [[nodiscard]] virtual const char* name() const noexcept = 0;
};

/// The vehicle: its state in, the setpoints out.
class VehicleLink {
 public:
  virtual ~VehicleLink() = default;
  virtual void poll(double now, VehicleSample& newest) noexcept = 0;
  /// Called every cycle; Setpoint::Kind::none sends nothing but the link's own traffic (heartbeats).
  virtual void send(double now, const Setpoint& setpoint) noexcept = 0;
  [[nodiscard]] virtual const LinkCounters& counters() const noexcept = 0;
  [[nodiscard]] virtual const char* name() const noexcept = 0;
};

/// Obstacles the vehicle's sensors see (a point cloud each frame), in addition to the static map.
class ObstacleLink {
 public:
  virtual ~ObstacleLink() = default;
  /// Reads what waits (never blocks, throws or allocates); `state` is the newest vehicle state (the sensor's
  /// points near the vehicle are the vehicle itself). Returns the obstacles of the newest frame, valid until
  /// the next poll (ids unique and disjoint from the map's: the link numbers them from kSensorIdBase).
  virtual std::span<const assist::Obstacle> poll(double now, const State& state) noexcept = 0;
  [[nodiscard]] virtual const LinkCounters& counters() const noexcept = 0;
  [[nodiscard]] virtual const char* name() const noexcept = 0;
  static constexpr int kSensorIdBase = 1 << 20;
};

struct CycleReport;
/// Where the cycle's report goes (a ROS 2 status topic, ...): called at the end of every cycle.
class StatusLink {
 public:
  virtual ~StatusLink() = default;
  virtual void publish(const CycleReport& report) noexcept = 0;
  [[nodiscard]] virtual const LinkCounters& counters() const noexcept = 0;
  [[nodiscard]] virtual const char* name() const noexcept = 0;
};

/// The links of one bridge: a pilot and a vehicle are required, sensor obstacles and a status sink optional.
struct BridgeLinks {
  std::unique_ptr<PilotLink> pilot;
  std::unique_ptr<VehicleLink> vehicle;
  std::unique_ptr<ObstacleLink> obstacles;  ///< may be null
  std::unique_ptr<StatusLink> status;       ///< may be null
};

enum class StaleAction : std::uint8_t {
  brake,  ///< zero-velocity setpoint: the autopilot brakes to hover on its own estimate
  hold,   ///< position setpoint at the last known position
};
[[nodiscard]] const char* to_string(StaleAction action) noexcept;

struct BridgeOptions {
  double state_timeout = 0.06;  ///< [s] older state is never acted on (default: < 2 cycles at 30 Hz)
  double pilot_timeout = 0.3;   ///< [s] no pilot sample for longer: brake to hover
  StaleAction on_stale_state = StaleAction::brake;
  double brake_time_constant = 0.5;  ///< [s] a_operator = −v / τ while braking (pilot lost / hold)
  operators::StickShaping stick{};   ///< dead zone, expo
  /// The HMI mapping of the shaped stick (its sample_time is set to the assistant's period): position
  /// (default, a = gain · h, gain 1 = the full acceleration box at full deflection) or the thesis's velocity
  /// mapping (3.14).
  operators::HmiOptions hmi{operators::HmiMappingType::kPosition, 1.0, 1.0 / 30.0, 0.0};
  void validate() const;  ///< throws InvalidArgument naming "bridge.<field>"
};

enum class Mode : std::uint8_t {
  waiting_for_state,  ///< no vehicle state yet: nothing sent
  assisting,          ///< the pilot's command through the assistant
  pilot_lost,         ///< no pilot sample within pilot_timeout: braking through the assistant
  hold,               ///< the hold button: braking through the assistant
  state_stale,        ///< vehicle state older than state_timeout: brake / hold setpoint, no assistant
};
[[nodiscard]] const char* to_string(Mode mode) noexcept;

/// Bits of CycleReport::events: what changed in this cycle.
enum Event : std::uint32_t {
  kEventStateLost = 1U << 0,
  kEventStateRecovered = 1U << 1,
  kEventPilotLost = 1U << 2,
  kEventPilotRecovered = 1U << 3,
  kEventFirstState = 1U << 4,
};

struct CycleReport {
  double t = 0.0;  ///< bridge clock [s]
  std::uint64_t cycle = 0;
  Mode mode = Mode::waiting_for_state;
  std::uint32_t events = 0;        ///< Event bits
  State state{};                   ///< the state acted on (held)
  double state_age = kNever;       ///< [s] (+inf before the first)
  double pilot_age = kNever;       ///< [s]
  Vec3 a_operator = Vec3::Zero();  ///< [m/s²]
  assist::Result result{};         ///< the assistant's answer (default when it did not run)
  bool assistant_ran = false;
  Setpoint setpoint{};
  int sensor_obstacles = 0;  ///< obstacles of the sensor link this cycle
  double clearance =
      0.0;  ///< [m] to the map and the sensor obstacles (sphere of the vehicle radius), +inf with none
  double cycle_us = 0.0;  ///< the whole cycle [µs]
};

struct BridgeCounters {
  std::uint64_t cycles = 0;
  std::uint64_t state_lost = 0;  ///< times the state went stale
  std::uint64_t pilot_lost = 0;
  std::uint64_t cycles_by_mode[5] = {};
  std::uint64_t sensor_obstacles_dropped =
      0;  ///< beyond assist.max_obstacles with the map's (never, if configured right)
};

class Bridge {
 public:
  /// `map`: the static obstacles (W, offset 0), registered with the assistant here. Throws InvalidArgument
  /// naming the field for bad options; the pilot and vehicle links must be non-null.
  Bridge(const assist::Options& assist_options, std::vector<geometry::Polytope> map,
         const BridgeOptions& options, BridgeLinks links);
  Bridge(const assist::Options& assist_options, std::vector<geometry::Polytope> map,
         const BridgeOptions& options, std::unique_ptr<PilotLink> pilot, std::unique_ptr<VehicleLink> vehicle)
      : Bridge(assist_options, std::move(map), options,
               BridgeLinks{std::move(pilot), std::move(vehicle), {}, {}}) {}
  ~Bridge();
  Bridge(const Bridge&) = delete;
  Bridge& operator=(const Bridge&) = delete;

  /// One cycle at bridge time `now` [s] (monotone). noexcept, allocation-free.
  const CycleReport& cycle(double now) noexcept;

  [[nodiscard]] const CycleReport& last() const noexcept { return report_; }
  [[nodiscard]] const BridgeCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] const PilotLink& pilot() const noexcept { return *pilot_; }
  [[nodiscard]] const VehicleLink& vehicle() const noexcept { return *vehicle_; }
  [[nodiscard]] const ObstacleLink* obstacle_link() const noexcept { return obstacle_link_.get(); }
  [[nodiscard]] const StatusLink* status_link() const noexcept { return status_.get(); }
  [[nodiscard]] const assist::Assistant& assistant() const noexcept { return assistant_; }
  [[nodiscard]] const BridgeOptions& options() const noexcept { return options_; }
  [[nodiscard]] double period() const noexcept { return 1.0 / assistant_.options().rate; }

 private:
  Vec3 braking_command(const State& state) const noexcept;
  double clearance(const Vec3& p_W) const noexcept;

  assist::Assistant assistant_;
  BridgeOptions options_;
  std::unique_ptr<PilotLink> pilot_;
  std::unique_ptr<VehicleLink> vehicle_;
  std::unique_ptr<ObstacleLink> obstacle_link_;
  std::unique_ptr<StatusLink> status_;
  std::vector<geometry::Polytope> map_;
  std::vector<assist::Obstacle>
      obstacles_;  ///< the map's, then this cycle's sensor obstacles (capacity fixed)
  std::size_t map_count_ = 0;
  operators::HmiMapping hmi_;
  Vec3 full_scale_ = Vec3::Ones();
  PilotSample pilot_sample_;
  VehicleSample vehicle_sample_;
  bool state_was_fresh_ = false;
  bool pilot_was_fresh_ = false;
  CycleReport report_;
  BridgeCounters counters_;
};

}  // namespace safeteleop::bridge
