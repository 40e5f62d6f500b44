#pragma once
// A closed-loop flight that advances one assistant cycle at a time: the steppable core of
// flight::run_scenario (runner.hpp) and of `safeteleop serve` (a person flies it live in a browser).
//
// One step_cycle() is cycle k of the runner's time base (runner.hpp): at t_k = k Ts the observed
// state, the operator command (the scenario's operator model, or the caller's a_operator), the
// assistant, the log row; then the physics steps up to the next cycle (or the end of the duration).
// The numbers are exactly those of run_scenario, which is a loop of step_cycle() calls: same seeds,
// same random draws, same order of operations, so batch runs are unchanged byte for byte.
//
// Bounded flights (FlightOptions::endless = false) end after the scenario's duration (finished());
// endless flights (the live server) go on until reset, and their log grows by one row per cycle
// (about 150 bytes: one hour at 30 Hz is 16 MB).
// The flight owns one assist::Assistant built from the scenario's `assist:` options, for every method;
// `none` is the assistant's own pass-through (a_operator clipped to the acceleration box, status
// inactive; like every method it answers a non-finite or out-of-range state or command with
// invalid_input and braking). The obstacle shapes are registered at setup (Assistant::prepare; not for
// `none`, whose step never looks at the obstacles).
// A scenario with a `sensor:` section (io::SensorSpec) gives the assistant, instead of the true obstacles,
// the obstacles region::SensorObstacles makes of a simulated depth frame (sim::DepthSensor from the true
// position against the true obstacles at their current offsets), one frame at each cycle t_k >= n / rate
// (frame n), the same list in the cycles between frames; those shapes are registered in step() as they
// appear (nothing prepared). The true obstacles still give clearance, collisions and the summary. The
// frame (rays, clustering) runs inside step_cycle() without allocating.
// Setup (constructor, reset(), set_method()) allocates and throws InvalidArgument naming the field;
// step_cycle() allocates only for the log row (vector growth) and the optional records, never inside
// the assistant's step.
// Units: SI (m, s, m/s, m/s²); frame: world W, z up.

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/assist/diagnostics.hpp"
#include "safeteleop/geometry/polytope.hpp"
#include "safeteleop/io/log.hpp"
#include "safeteleop/io/scenario.hpp"
#include "safeteleop/region/sensor_obstacles.hpp"

namespace safeteleop::flight {

/// A plane a^T p <= b of the assistant's region (|a| = 1, b already tightened by its margin).
struct SnapshotPlane {
  Vec3 a = Vec3::UnitX();
  double b = 0.0;
  int step = 1;  ///< horizon step k
};
/// Position reach ellipsoid E(center, shape) of horizon step k.
struct SnapshotEllipsoid {
  Vec3 center = Vec3::Zero();
  Mat3 shape = Mat3::Zero();
  int step = 0;
};
/// What the assistant showed at that instant (empty for method none).
struct SnapshotSets {
  std::vector<SnapshotPlane> planes;          ///< the half-spaces of horizon step 1
  std::vector<SnapshotEllipsoid> ellipsoids;  ///< reach ellipsoids at k = N/4, N/2, 3N/4, N
  std::vector<Vec3> planned_p_W;              ///< the plan p[0..N]
};
/// The vehicle and its surroundings at one instant (for the top-view figure).
struct Snapshot {
  double t = 0.0;
  Vec3 p_W = Vec3::Zero();
  std::vector<Vec3> obstacle_offsets_W;  ///< per obstacle
  SnapshotSets sets;
};

struct FlightOptions {
  std::optional<assist::Method> method;  ///< overrides scenario.assist.method
  std::optional<std::uint64_t> seed;     ///< overrides scenario.seed
  std::optional<double> duration;        ///< overrides scenario.duration [s], > 0
  /// true: no end (finished() is never true); the scenario's duration is ignored.
  bool endless = false;
  /// false: cycle_us = 0 and, unless the scenario sets assist.deadline_us, the QP deadline is lifted
  /// (1e9 µs) so that the result does not depend on machine load (see RunOptions::record_timing).
  bool record_timing = true;
  bool record_obstacle_log = true;       ///< obstacle_log(): one row per cycle per moving obstacle
  bool record_physics_positions = true;  ///< physics_positions(): true p every 10th physics step
  /// Called about once per simulated second with (t, duration); for progress lines.
  std::function<void(double, double)> progress;
  void validate() const;
};

class Flight {
 public:
  /// Applies the overrides, validates the rates and builds vehicle, operator, noise, disturbance,
  /// obstacle motion and assistant (throws InvalidArgument naming the field).
  Flight(const io::Scenario& scenario, FlightOptions options = {});
  ~Flight();
  Flight(Flight&&) noexcept;
  Flight& operator=(Flight&&) noexcept;
  Flight(const Flight&) = delete;
  Flight& operator=(const Flight&) = delete;

  /// One assistant cycle and the physics steps that follow it. `a_operator` replaces the scenario's
  /// operator model for this cycle (a person's command [m/s²]; the assistant clips it to the input
  /// box). Returns the cycle's log row (clearance_min complete). Precondition: !finished().
  const io::LogRow& step_cycle(const std::optional<Vec3>& a_operator = std::nullopt);
  /// Bounded flight: every cycle of the duration has run.
  [[nodiscard]] bool finished() const noexcept;

  /// Back to the initial state, t = 0, empty logs, same method and seed (allocates).
  void reset();
  /// Switches the assistance method from the next cycle on; the flight goes on from where it is
  /// (a new assistant: no previous plan). Throws InvalidArgument if the method cannot be built.
  void set_method(assist::Method method);

  // ---- what the flight is ----
  [[nodiscard]] const io::Scenario& scenario() const noexcept;  ///< as flown (overrides applied)
  [[nodiscard]] std::uint64_t seed() const noexcept;
  [[nodiscard]] assist::Method method() const noexcept;
  [[nodiscard]] double Ts() const noexcept;                                         ///< assistant period [s]
  [[nodiscard]] double h() const noexcept;                                          ///< physics step [s]
  [[nodiscard]] const std::vector<geometry::Polytope>& obstacles() const noexcept;  ///< at offset 0
  [[nodiscard]] const std::vector<std::string>& obstacle_names() const noexcept;
  [[nodiscard]] bool obstacles_move() const noexcept;

  // ---- where it is ----
  [[nodiscard]] double t() const noexcept;            ///< simulated time of the next physics step [s]
  [[nodiscard]] std::size_t cycles() const noexcept;  ///< cycles run since construction / reset
  [[nodiscard]] State true_state() const noexcept;
  [[nodiscard]] double clearance() const noexcept;  ///< at t() [m] (+inf with no obstacle)
  /// Current translation of obstacle i from its geometry at offset 0.
  [[nodiscard]] Vec3 obstacle_offset(std::size_t i) const noexcept;
  /// The true obstacles at their current offsets and velocities (one per obstacles(), same order): what the
  /// assistant is given in every cycle when the scenario has no `sensor:` section.
  [[nodiscard]] std::span<const assist::Obstacle> observed_obstacles() const noexcept;
  /// With a `sensor:` section: the obstacles the assistant was given in the last cycle
  /// (region::SensorObstacles of the latest depth frame; static shapes at offset 0, valid until the next
  /// step_cycle()); else empty.
  [[nodiscard]] std::span<const assist::Obstacle> sensor_obstacles() const noexcept;
  /// The latest depth frame's report (nullptr without a `sensor:` section or before the first frame).
  [[nodiscard]] const region::SensorFrameReport* sensor_report() const noexcept;
  /// Depth frames taken since construction / reset (0 without a `sensor:` section).
  [[nodiscard]] long sensor_frames() const noexcept;
  /// What the assistant returned in the last cycle (default Result before the first).
  [[nodiscard]] const assist::Result& last_result() const noexcept;
  /// Diagnostics of the last cycle (every method; nullptr before the first cycle and after set_method()).
  [[nodiscard]] const assist::Diagnostics* diagnostics() const noexcept;
  /// Step-1 planes, reach ellipsoids k = N/4 … N and the plan of the last cycle (fill_snapshot_sets).
  void fill_snapshot(SnapshotSets& sets) const;
  /// One JSON object describing the last cycle for steps.jsonl (step_json of the diagnostics; "" before
  /// the first cycle).
  [[nodiscard]] std::string dump_last_step() const;

  // ---- records since construction / reset ----
  [[nodiscard]] const std::vector<io::LogRow>& log() const noexcept;
  [[nodiscard]] const std::vector<io::ObstacleRow>& obstacle_log() const noexcept;
  [[nodiscard]] const std::vector<Vec3>& physics_positions() const noexcept;
  [[nodiscard]] int vehicle_failures() const noexcept;  ///< physics steps rejected or diverged
  /// io::summarize() of the log so far; duration_s = simulated time flown.
  [[nodiscard]] io::Summary summary() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Copies the step-1 half-spaces (b tightened by its margin), the reach ellipsoids at k = N/4, N/2, 3N/4, N
/// and the plan of `diagnostics` into `sets` (appends; nothing for a cycle without rows, reach or plan).
void fill_snapshot_sets(const assist::Diagnostics& diagnostics, SnapshotSets& sets);

/// One line of steps.jsonl: a JSON object (no newline) of `diagnostics` at cycle time t [s] with keys t,
/// status, notes, horizon, Ts, active_obstacles, halfspaces (per step k = 1 … N: a, b, margin, obstacle;
/// the constraint is aᵀ p[k] <= b − margin), planned_p, reach and rpi (per k: center, shape), qp
/// (iterations, rows, objective). Numbers as nlohmann::json writes doubles (round trip exact).
[[nodiscard]] std::string step_json(const assist::Diagnostics& diagnostics, double t);

}  // namespace safeteleop::flight
