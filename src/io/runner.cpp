// The closed-loop scenario runner: see include/safeteleop/io/runner.hpp. The loop itself is
// io::Flight (session.cpp), stepped to the end of the duration.
#include "safeteleop/io/runner.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "safeteleop/core/error.hpp"
#include "safeteleop/io/session.hpp"

namespace safeteleop::io {

std::uint64_t mix_seed(std::uint64_t a, std::uint64_t b) noexcept {
  std::uint64_t z = a + 0x9E3779B97F4A7C15ull * (b + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

void RunOptions::validate() const {
  if (duration) require(std::isfinite(*duration) && *duration > 0.0, "duration", "must be > 0", *duration);
  require(snapshots >= 0, "snapshots", "must be >= 0", snapshots);
}

RunOutput run_scenario(const Scenario& scenario_in, const RunOptions& options) {
  options.validate();
  FlightOptions flight_options;
  flight_options.method = options.method;
  flight_options.seed = options.seed;
  flight_options.duration = options.duration;
  flight_options.record_timing = options.record_timing;
  flight_options.progress = options.progress;
  Flight flight(scenario_in, flight_options);

  RunOutput out;
  out.scenario = flight.scenario();
  out.seed = flight.seed();
  out.obstacles = flight.obstacles();
  out.obstacle_names = flight.obstacle_names();
  out.obstacles_move = flight.obstacles_move();

  const double duration = out.scenario.duration;
  const auto cycles = static_cast<std::size_t>(std::ceil(duration / flight.Ts() - 1e-9));
  std::vector<std::size_t> snapshot_cycles;
  for (int s = 0; s < options.snapshots; ++s) {
    snapshot_cycles.push_back(static_cast<std::size_t>(s + 1) * cycles /
                              static_cast<std::size_t>(options.snapshots + 1));
  }
  while (!flight.finished()) {
    const std::size_t k = flight.cycles();
    const LogRow& row = flight.step_cycle();
    if (options.dump_steps) {
      std::string line = flight.dump_last_step();
      if (!line.empty()) out.steps_jsonl.push_back(std::move(line));
    }
    if (std::find(snapshot_cycles.begin(), snapshot_cycles.end(), k) != snapshot_cycles.end()) {
      Snapshot snap{row.t, row.state.p_W, {}, {}};
      for (const assist::Obstacle& o : flight.observed_obstacles())
        snap.obstacle_offsets_W.push_back(o.offset_W);
      flight.fill_snapshot(snap.sets);
      out.snapshots.push_back(std::move(snap));
    }
  }
  out.log = flight.log();
  out.obstacle_log = flight.obstacle_log();
  out.physics_positions_W = flight.physics_positions();
  out.physics_positions_W.push_back(flight.true_state().p_W);
  out.vehicle_failures = flight.vehicle_failures();
  out.summary = flight.summary();
  return out;
}

}  // namespace safeteleop::io
