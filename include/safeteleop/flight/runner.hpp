#pragma once
// The closed loop of Fig. 3.1, simulated: an io::Scenario in, a log and a summary out.
//
// Time base: physics at h = 1 / scenario.physics.rate (>= 500 Hz, default 1 kHz); the assistant at
// Ts = 1 / assist.rate, cycle k at t_k = k Ts (the first physics step j with j h >= t_k − 1e-9 s).
// One cycle k:
//   1. y = sensor noise applied to the TRUE state x(t_k) (sim::SensorNoise, E(q_n, Q_n));
//   2. a_operator = operator model (constant | script (piecewise constant) | pursuit (Ch. 3)) at t_k,
//      closing its loop on y (sample time Ts);
//   3. the obstacles as the assistant sees them: current offset and velocity of each moving obstacle
//      and the uncertainty shapes of its `motion:` (Q_state (6.50), Q_accel (6.51));
//   4. a_assisted = assistant(t_k, y, a_operator, obstacles) (an assist::Assistant for every method; `none`
//      is its pass-through: a_operator clipped to the acceleration box), held (zero-order hold) over [t_k,
//      t_k+1);
//   5. physics steps: w = disturbance (none | random in E(q_w, Q_w), resampled every `period` s |
//      worst case = support point of E(q_w, Q_w) towards the nearest point of the nearest TRUE
//      obstacle | wind), vehicle.step(h, a_assisted, w), every moving obstacle advanced
//      (constant velocity + bounded random acceleration, sim::ObstacleMotion); after each step the
//      clearance = min_i sphere_signed_distance(P_i + d_i(t), p(t), R) (exact, geometry/distance.hpp).
// Seeds: the run seed (RunOptions::seed, else scenario.seed) is mixed (mix_seed, core/seed.hpp) with each
// source's own seed from the file (disturbance, sensor noise, operator, obstacle i), so a run is a
// deterministic function of (scenario, method, seed); with RunOptions::record_timing = false the
// log is byte-identical between runs.
// Failure modes: bad scenario/option values throw InvalidArgument naming the field (the CLI exits 2);
// whatever happens inside the run (collision, infeasible QP, vehicle divergence) is recorded, not thrown.

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "safeteleop/flight/flight.hpp"
#include "safeteleop/geometry/polytope.hpp"
#include "safeteleop/io/log.hpp"
#include "safeteleop/io/scenario.hpp"

namespace safeteleop::flight {

struct RunOptions {
  std::optional<assist::Method> method;  ///< overrides scenario.assist.method
  std::optional<std::uint64_t> seed;     ///< overrides scenario.seed
  std::optional<double> duration;        ///< overrides scenario.duration [s], > 0
  /// false: cycle_us = 0 and, unless the scenario sets assist.deadline_us, the assistant's wall-clock
  /// QP deadline is lifted (1e9 µs) so that the result does not depend on machine load
  /// (byte-identical logs). true: the assistant runs with its real-time deadline, as on the vehicle.
  bool record_timing = true;
  bool dump_steps = false;  ///< fill RunOutput::steps_jsonl (one line per cycle, every method)
  int snapshots = 4;        ///< instants drawn on the top view (>= 0)
  /// Called about once per simulated second with (t, duration); for progress lines.
  std::function<void(double, double)> progress;
  void validate() const;
};

struct RunOutput {
  io::Scenario scenario;  ///< the scenario as flown (overrides applied)
  std::uint64_t seed = 0;
  std::vector<geometry::Polytope> obstacles;  ///< true geometry at offset 0, scenario order
  std::vector<std::string> obstacle_names;
  bool obstacles_move = false;
  std::vector<io::LogRow> log;
  std::vector<io::ObstacleRow> obstacle_log;  ///< one row per cycle per moving obstacle
  std::vector<Vec3> physics_positions_W;      ///< true p at every 10th physics step (figures)
  std::vector<Snapshot> snapshots;
  std::vector<std::string> steps_jsonl;  ///< one JSON line per cycle when dump_steps
  int vehicle_failures = 0;              ///< physics steps the vehicle rejected or that diverged
  io::Summary summary;
};

/// What a flight has flown so far as a RunOutput (scenario, seed, obstacles, logs, physics positions with the
/// current one appended, failures, summary); no snapshots, no steps (run_scenario adds its own). For loops
/// that step a Flight themselves (`sim-vehicle`).
[[nodiscard]] RunOutput output_of(const Flight& flight);

/// Flies `scenario` (see the header comment). Throws InvalidArgument for bad options or a
/// method that cannot be built.
[[nodiscard]] RunOutput run_scenario(const io::Scenario& scenario, const RunOptions& options = {});

}  // namespace safeteleop::flight
