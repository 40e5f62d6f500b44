// The closed-loop scenario runner: see include/safeteleop/flight/runner.hpp. The loop itself is
// flight::Flight (flight.cpp), stepped to the end of the duration.
#include "safeteleop/flight/runner.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "safeteleop/core/error.hpp"
#include "safeteleop/flight/flight.hpp"

namespace safeteleop::flight {

void RunOptions::validate() const {
  if (duration) require(std::isfinite(*duration) && *duration > 0.0, "duration", "must be > 0", *duration);
  require(snapshots >= 0, "snapshots", "must be >= 0", snapshots);
}

RunOutput run_scenario(const io::Scenario& scenario_in, const RunOptions& options) {
  options.validate();
  FlightOptions flight_options;
  flight_options.method = options.method;
  flight_options.seed = options.seed;
  flight_options.duration = options.duration;
  flight_options.record_timing = options.record_timing;
  flight_options.progress = options.progress;
  Flight flight(scenario_in, flight_options);

  RunOutput out;  // snapshots and steps; the rest is output_of(flight) at the end
  const double duration = flight.scenario().duration;
  const auto cycles = static_cast<std::size_t>(std::ceil(duration / flight.Ts() - 1e-9));
  std::vector<std::size_t> snapshot_cycles;
  for (int s = 0; s < options.snapshots; ++s) {
    snapshot_cycles.push_back(static_cast<std::size_t>(s + 1) * cycles /
                              static_cast<std::size_t>(options.snapshots + 1));
  }
  while (!flight.finished()) {
    const std::size_t k = flight.cycles();
    const io::LogRow& row = flight.step_cycle();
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
  RunOutput result = output_of(flight);
  result.snapshots = std::move(out.snapshots);
  result.steps_jsonl = std::move(out.steps_jsonl);
  return result;
}

RunOutput output_of(const Flight& flight) {
  RunOutput out;
  out.scenario = flight.scenario();
  out.seed = flight.seed();
  out.obstacles = flight.obstacles();
  out.obstacle_names = flight.obstacle_names();
  out.obstacles_move = flight.obstacles_move();
  out.log = flight.log();
  out.obstacle_log = flight.obstacle_log();
  out.physics_positions_W = flight.physics_positions();
  out.physics_positions_W.push_back(flight.true_state().p_W);
  out.vehicle_failures = flight.vehicle_failures();
  out.summary = flight.summary();
  return out;
}

}  // namespace safeteleop::flight
