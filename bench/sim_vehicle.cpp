// One minute of flight at 1 kHz physics for each vehicle model, command held over 1/30 s assistant
// samples (zero-order hold), a random disturbance sampled at the assistant rate.
//   bench_sim_vehicle --benchmark_repetitions=10 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "safeteleop/sim/disturbance.hpp"
#include "safeteleop/sim/vehicle.hpp"

namespace {

void fly_one_minute(benchmark::State& state, safeteleop::sim::VehicleModel model) {
  namespace sim = safeteleop::sim;
  using safeteleop::Vec3;
  sim::DisturbanceOptions o;
  o.model = sim::DisturbanceModel::kRandom;
  o.set = safeteleop::geometry::Ellipsoid3(Vec3::Zero(), Vec3(0.05, 0.05, 0.05).asDiagonal());
  o.seed = 1;
  const double assistant_dt = 1.0 / 30.0;
  const int cycles = 60 * 30;
  for (auto _ : state) {
    auto vehicle = sim::make_vehicle(model, safeteleop::State{Vec3(0, 0, 1), Vec3::Zero()});
    sim::Disturbance w(o);
    for (int k = 0; k < cycles; ++k) {
      const double t = k * assistant_dt;
      const Vec3 a(1.0 * std::sin(0.5 * t), 0.3 * std::cos(0.3 * t), 0.5 * std::sin(0.7 * t));
      (void)vehicle->step(assistant_dt, a, w.sample(t, vehicle->state()));
    }
    benchmark::DoNotOptimize(vehicle->state().p_W);
  }
  state.counters["physics_steps"] = 60000;
}

double p99(const std::vector<double>& v) {
  std::vector<double> s = v;
  std::sort(s.begin(), s.end());
  return s[static_cast<std::size_t>(std::ceil(0.99 * static_cast<double>(s.size()))) - 1];
}

}  // namespace

BENCHMARK_CAPTURE(fly_one_minute, double_integrator, safeteleop::sim::VehicleModel::kDoubleIntegrator)
    ->Unit(benchmark::kMillisecond)
    ->ComputeStatistics("p99", p99);
BENCHMARK_CAPTURE(fly_one_minute, omnicopter, safeteleop::sim::VehicleModel::kOmnicopter)
    ->Unit(benchmark::kMillisecond)
    ->ComputeStatistics("p99", p99);
BENCHMARK_CAPTURE(fly_one_minute, quadrotor, safeteleop::sim::VehicleModel::kQuadrotor)
    ->Unit(benchmark::kMillisecond)
    ->ComputeStatistics("p99", p99);
