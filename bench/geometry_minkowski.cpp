// Outer ellipsoid of Minkowski sums (6.23)-(6.27), (B.22). Report median/p99 with
//   bench_geometry_minkowski --benchmark_repetitions=30 --benchmark_report_aggregates_only=true
// (median/p99 over repetitions; the p99 aggregate is added below). The *PerCall benchmarks also time
// every call and report per-call p50_ns / p99_ns / max_ns counters (support/iteration_percentiles.hpp).

#include <benchmark/benchmark.h>

#include <algorithm>
#include <random>
#include <vector>

#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/geometry/minkowski.hpp"
#include "support/iteration_percentiles.hpp"

namespace {

using namespace safeteleop;
using namespace safeteleop::geometry;

template <int N>
Mat<N, N> random_pd(std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  Mat<N, N> A;
  for (int i = 0; i < N; ++i)
    for (int j = 0; j < N; ++j) A(i, j) = g(rng);
  return A * A.transpose() + 0.05 * Mat<N, N>::Identity();
}

double p99(const std::vector<double>& v) {
  std::vector<double> s = v;
  std::sort(s.begin(), s.end());
  return s[static_cast<std::size_t>(0.99 * static_cast<double>(s.size() - 1))];
}

void BM_TwoSum6D(benchmark::State& state) {
  std::mt19937_64 rng(1);
  const Ellipsoid6 e1(Vec6::Zero(), random_pd<6>(rng)), e2(Vec6::Ones(), random_pd<6>(rng));
  for (auto _ : state) {
    auto r = minkowski_sum<6>(e1, e2);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_TwoSum6D)->ComputeStatistics("p99", p99);

void BM_TwoSum6DPerCall(benchmark::State& state) {
  std::mt19937_64 rng(1);
  const Ellipsoid6 e1(Vec6::Zero(), random_pd<6>(rng)), e2(Vec6::Ones(), random_pd<6>(rng));
  safeteleop::bench::IterationPercentiles timer;
  for (auto _ : state) {
    timer.time([&] {
      auto r = minkowski_sum<6>(e1, e2);
      benchmark::DoNotOptimize(r);
    });
  }
  timer.report(state);
}
BENCHMARK(BM_TwoSum6DPerCall);

void BM_TwoSum6DFlatSummand(benchmark::State& state) {  // A Q A' (+) B_d Q_u B_d' as in (6.12)-(6.14)
  std::mt19937_64 rng(2);
  const Mat63 B = DoubleIntegrator::B_d(0.0375);
  const Ellipsoid6 e1(Vec6::Zero(), random_pd<6>(rng));
  const Ellipsoid6 e2(Vec6::Zero(), B * Vec3(12.0, 0.75, 12.0).asDiagonal() * B.transpose());
  for (auto _ : state) {
    auto r = minkowski_sum<6>(e1, e2);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_TwoSum6DFlatSummand)->ComputeStatistics("p99", p99);

void BM_TwoSum6DFlatSummandPerCall(benchmark::State& state) {
  std::mt19937_64 rng(2);
  const Mat63 B = DoubleIntegrator::B_d(0.0375);
  const Ellipsoid6 e1(Vec6::Zero(), random_pd<6>(rng));
  const Ellipsoid6 e2(Vec6::Zero(), B * Vec3(12.0, 0.75, 12.0).asDiagonal() * B.transpose());
  safeteleop::bench::IterationPercentiles timer;
  for (auto _ : state) {
    timer.time([&] {
      auto r = minkowski_sum<6>(e1, e2);
      benchmark::DoNotOptimize(r);
    });
  }
  timer.report(state);
}
BENCHMARK(BM_TwoSum6DFlatSummandPerCall);

void BM_TwoSum6DTrace(benchmark::State& state) {
  std::mt19937_64 rng(1);
  const Ellipsoid6 e1(Vec6::Zero(), random_pd<6>(rng)), e2(Vec6::Ones(), random_pd<6>(rng));
  MinkowskiOptions o;
  o.criterion = MinkowskiCriterion::kTrace;
  for (auto _ : state) {
    auto r = minkowski_sum<6>(e1, e2, o);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_TwoSum6DTrace)->ComputeStatistics("p99", p99);

void BM_TwoSum3D(benchmark::State& state) {
  std::mt19937_64 rng(3);
  const Ellipsoid3 e1(Vec3::Zero(), random_pd<3>(rng)), e2(Vec3::Ones(), random_pd<3>(rng));
  for (auto _ : state) {
    auto r = minkowski_sum<3>(e1, e2);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_TwoSum3D)->ComputeStatistics("p99", p99);

void BM_ManySum6D(benchmark::State& state) {
  std::mt19937_64 rng(4);
  std::vector<Ellipsoid6> es;
  for (int i = 0; i < state.range(0); ++i) es.emplace_back(Vec6::Zero(), random_pd<6>(rng));
  for (auto _ : state) {
    auto r = minkowski_sum<6>(std::span<const Ellipsoid6>(es));
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_ManySum6D)->Arg(8)->ComputeStatistics("p99", p99);

}  // namespace
