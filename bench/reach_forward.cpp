// Forward reach online update (N = 45), setup of the precomputed shapes, mRPI setup (k_eps = 3000).
//   bench_reach_forward --benchmark_repetitions=30 --benchmark_report_aggregates_only=true
// (median/p99 over repetitions). BM_ForwardOnlineUpdateN45PerCall also times every call and reports
// per-call p50_ns / p99_ns / max_ns counters (support/iteration_percentiles.hpp).

#include <benchmark/benchmark.h>

#include <algorithm>
#include <vector>

#include "safeteleop/reach/forward.hpp"
#include "safeteleop/reach/mrpi.hpp"
#include "support/iteration_percentiles.hpp"

namespace {

using namespace safeteleop;
using namespace safeteleop::reach;

double p99(const std::vector<double>& v) {
  std::vector<double> s = v;
  std::sort(s.begin(), s.end());
  return s[static_cast<std::size_t>(0.99 * static_cast<double>(s.size() - 1))];
}

Mat3 input_shape() { return (3.0 * Vec3(4.0, 0.25, 4.0)).asDiagonal(); }

ForwardReachOptions options(ForwardForm form) {
  ForwardReachOptions o;
  o.N = 45;
  o.Ts = 1.5 / 45;
  o.form = form;
  return o;
}

void BM_ForwardOnlineUpdateN45(benchmark::State& state) {
  const ForwardReach reach(options(ForwardForm::kDiscrete), input_shape());
  auto sets = reach.make_sets();
  Vec6 x0;
  x0 << 0.1, 0.2, 1.0, 0.5, 0.0, -0.1;
  Vec3 q_u(0.3, 0.0, 0.1);
  for (auto _ : state) {
    x0(0) += 1e-9;
    benchmark::DoNotOptimize(reach.update(x0, q_u, sets));
    benchmark::DoNotOptimize(sets.center(45));
  }
}
BENCHMARK(BM_ForwardOnlineUpdateN45)->ComputeStatistics("p99", p99);

void BM_ForwardOnlineUpdateN45PerCall(benchmark::State& state) {
  const ForwardReach reach(options(ForwardForm::kDiscrete), input_shape());
  auto sets = reach.make_sets();
  Vec6 x0;
  x0 << 0.1, 0.2, 1.0, 0.5, 0.0, -0.1;
  const Vec3 q_u(0.3, 0.0, 0.1);
  safeteleop::bench::IterationPercentiles timer;
  for (auto _ : state) {
    x0(0) += 1e-9;
    timer.time([&] {
      benchmark::DoNotOptimize(reach.update(x0, q_u, sets));
      benchmark::DoNotOptimize(sets.center(45));
    });
  }
  timer.report(state);
}
BENCHMARK(BM_ForwardOnlineUpdateN45PerCall);

void BM_ForwardOnlineUpdateN45Sequence(benchmark::State& state) {
  const ForwardReach reach(options(ForwardForm::kDiscrete), input_shape());
  auto sets = reach.make_sets();
  const std::vector<Vec3> q_u(45, Vec3(0.3, 0.0, 0.1));
  Vec6 x0 = Vec6::Zero();
  for (auto _ : state) {
    x0(0) += 1e-9;
    benchmark::DoNotOptimize(reach.update(x0, std::span<const Vec3>(q_u), sets));
    benchmark::DoNotOptimize(sets.center(45));
  }
}
BENCHMARK(BM_ForwardOnlineUpdateN45Sequence)->ComputeStatistics("p99", p99);

void BM_ForwardSetupDiscreteN45(benchmark::State& state) {
  for (auto _ : state) {
    ForwardReach reach(options(ForwardForm::kDiscrete), input_shape());
    benchmark::DoNotOptimize(reach.shape(45));
  }
}
BENCHMARK(BM_ForwardSetupDiscreteN45)->Unit(benchmark::kMicrosecond)->ComputeStatistics("p99", p99);

void BM_ForwardSetupContinuousN45(benchmark::State& state) {
  for (auto _ : state) {
    ForwardReach reach(options(ForwardForm::kContinuous), input_shape());
    benchmark::DoNotOptimize(reach.shape(45));
  }
}
BENCHMARK(BM_ForwardSetupContinuousN45)->Unit(benchmark::kMillisecond)->ComputeStatistics("p99", p99);

void BM_MrpiSetup(benchmark::State& state) {
  FeedbackGain K;
  K << 2.02 * Mat3::Identity(), 2.81 * Mat3::Identity();
  const geometry::Ellipsoid3 w(Vec3::Zero(), Vec3(0.75, 0.75, 1.47).asDiagonal());
  for (auto _ : state) {
    auto r = mrpi_outer_ellipsoid(K, w);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_MrpiSetup)->Unit(benchmark::kMillisecond)->ComputeStatistics("p99", p99);

}  // namespace
