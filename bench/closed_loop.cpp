// One minute of closed-loop flight: physics 1 kHz, assistant 30 Hz, method `reach`, 10 obstacles
// (issue 5 target: <= 1 s of wall time). Each benchmark iteration is one whole run_scenario() call
// (setup included); run with --benchmark_repetitions=K --benchmark_report_aggregates_only=true for the
// median, and read p99 from the per-cycle counter "cycle_p99_us".
#include <string>

#include <benchmark/benchmark.h>

#include "safeteleop/flight/runner.hpp"
#include "safeteleop/io/scenario.hpp"

namespace {

std::string ten_obstacles_yaml(const std::string& method) {
  std::string y = R"(
name: bench-ten-obstacles
duration: 60.0
seed: 1
vehicle: { model: double_integrator, radius: 0.3, initial: { position: [0, 0, 0.5], velocity: [0, 0, 0] } }
limits:
  acceleration: { lower: [-2, -0.5, -2], upper: [2, 0.5, 2] }
  velocity: { lower: [-1.5, -0.5, -1.5], upper: [1.5, 0.5, 1.5] }
assist: { method: )" +
                  method + R"(, rate: 30, horizon: 1.5, safety_distance: 0.1 }
physics: { rate: 1000 }
obstacles:
)";
  // Five pairs of boxes along x, alternating beside the path (the operator weaves between them).
  for (int i = 0; i < 5; ++i) {
    const double x = 1.5 + 2.0 * i;
    y += "  - { name: l" + std::to_string(i) + ", box: { min: [" + std::to_string(x) + ", 0.7, 0], max: [" +
         std::to_string(x + 0.5) + ", 1.2, 1] } }\n";
    y += "  - { name: r" + std::to_string(i) + ", box: { min: [" + std::to_string(x + 0.8) +
         ", -1.2, 0], max: [" + std::to_string(x + 1.3) + ", -0.7, 1] } }\n";
  }
  y += R"(disturbance: { model: random, shape: [0.05, 0.05, 0.05], seed: 2 }
operator:
  model: pursuit
  path: [[0, 0, 0.5], [11, 0, 0.5], [11, 0.3, 0.5], [0, 0.3, 0.5], [0, 0, 0.5], [11, 0, 0.5]]
  speed: 0.8
)";
  return y;
}

void BM_ClosedLoopOneMinute(benchmark::State& state, const std::string& method) {
  const safeteleop::io::Scenario scenario =
      safeteleop::io::parse_scenario(ten_obstacles_yaml(method), "bench");
  safeteleop::flight::RunOptions options;
  options.snapshots = 0;
  double p99 = 0.0, median = 0.0;
  int collided = 0;
  for (auto _ : state) {
    const safeteleop::flight::RunOutput run = safeteleop::flight::run_scenario(scenario, options);
    benchmark::DoNotOptimize(run.summary.min_clearance_m);
    p99 = run.summary.cycle_us.p99;
    median = run.summary.cycle_us.median;
    collided += run.summary.collided ? 1 : 0;
  }
  state.counters["cycle_median_us"] = median;
  state.counters["cycle_p99_us"] = p99;
  state.counters["collided_runs"] = collided;
  state.counters["sim_seconds"] = 60.0;
}

BENCHMARK_CAPTURE(BM_ClosedLoopOneMinute, reach, std::string("reach"))
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
BENCHMARK_CAPTURE(BM_ClosedLoopOneMinute, none, std::string("none"))
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

}  // namespace
