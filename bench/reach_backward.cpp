// Backward reach sets / BROD (Ch. 4.2): online selection for 1 and 100 obstacles at N = 45 steps with
// 1120 (thesis) and fewer directions, the exact gauge check, and setup time.
//
// Per-call latencies are recorded with a monotonic clock inside the loop and reported as counters
// p50_ns / p99_ns (states cycle through a fixed seeded set, so the early-exit paths are mixed as in
// flight). Run e.g.
//   bench_reach_backward --benchmark_repetitions=5 --benchmark_report_aggregates_only=true

#include <benchmark/benchmark.h>

#include <algorithm>
#include <random>
#include <vector>

#include "safeteleop/core/clock.hpp"
#include "safeteleop/reach/brod.hpp"

namespace {

using safeteleop::Mat3;
using safeteleop::Vec3;
using safeteleop::Vec6;
using safeteleop::geometry::Ellipsoid3;
using namespace safeteleop::reach;

Ellipsoid3 box_ellipsoid(const Vec3& center, const Vec3& half) {
  return Ellipsoid3(center, 3.0 * half.cwiseAbs2().asDiagonal().toDenseMatrix());
}

const Ellipsoid3 kInput = box_ellipsoid(Vec3::Zero(), Vec3(2.0, 0.3, 2.0));     // (4.27)
const Ellipsoid3 kVelocity = box_ellipsoid(Vec3::Zero(), Vec3(1.5, 0.3, 1.5));  // (4.28)

BrodOptions options(int directions) {
  BrodOptions o;
  o.reach.horizon = 1.5;
  o.reach.steps = 45;
  o.reach.direction_count = directions;
  return o;
}

// `count` obstacles of 4 distinct box shapes scattered over [0, 20] x [-10, 10] m (one obstacle: at
// (2, 0.8, 0.5)); states: positions around them, velocities inside the velocity box.
std::vector<Ellipsoid3> obstacles(int count) {
  const Vec3 halves[4] = {Vec3(0.4, 0.4, 0.7), Vec3(0.3, 0.3, 0.7), Vec3(0.5, 0.25, 0.7),
                          Vec3(1.0, 0.2, 0.7)};
  std::vector<Ellipsoid3> out;
  if (count == 1) {
    out.push_back(box_ellipsoid(Vec3(2.0, 0.8, 0.5), halves[0]));
    return out;
  }
  std::mt19937_64 rng(31);
  std::uniform_real_distribution<double> x(0.0, 20.0), y(-10.0, 10.0);
  for (int i = 0; i < count; ++i) out.push_back(box_ellipsoid(Vec3(x(rng), y(rng), 0.5), halves[i % 4]));
  return out;
}

std::vector<Vec6> states(int obstacle_count) {
  std::mt19937_64 rng(32);
  const double lo_x = obstacle_count == 1 ? -1.0 : 0.0, hi_x = obstacle_count == 1 ? 5.0 : 20.0;
  const double half_y = obstacle_count == 1 ? 2.5 : 10.0;
  std::uniform_real_distribution<double> px(lo_x, hi_x), py(-half_y, half_y), pz(-0.5, 1.5);
  std::uniform_real_distribution<double> vx(-1.5, 1.5), vy(-0.3, 0.3), vz(-1.5, 1.5);
  std::vector<Vec6> out(1024);
  for (Vec6& s : out) s << px(rng), py(rng), pz(rng), vx(rng), vy(rng), vz(rng);
  return out;
}

void report_percentiles(benchmark::State& state, std::vector<std::int64_t>& ns, std::size_t n) {
  if (n == 0) return;
  std::sort(ns.begin(), ns.begin() + static_cast<std::ptrdiff_t>(n));
  state.counters["p50_ns"] = static_cast<double>(ns[n / 2]);
  state.counters["p99_ns"] = static_cast<double>(ns[std::min(n - 1, n * 99 / 100)]);
}

// args: obstacle count, directions
void BM_BrodSelect(benchmark::State& state) {
  const int count = static_cast<int>(state.range(0));
  const int directions = static_cast<int>(state.range(1));
  const auto obs = obstacles(count);
  const BrodSelector brod(obs, kVelocity, kInput, options(directions));
  const auto xs = states(count);
  std::vector<int> first(brod.obstacle_count());
  std::vector<std::int64_t> ns(1 << 20);
  std::size_t n = 0, i = 0;
  long dangerous = 0;
  for (auto _ : state) {
    const std::int64_t t0 = safeteleop::monotonic_ns();
    const BrodResult r = brod.select(xs[i++ % xs.size()], first);
    const std::int64_t t1 = safeteleop::monotonic_ns();
    benchmark::DoNotOptimize(r);
    dangerous += r.dangerous_count;
    if (n < ns.size()) ns[n++] = t1 - t0;
  }
  report_percentiles(state, ns, n);
  state.counters["dangerous_per_call"] =
      static_cast<double>(dangerous) / static_cast<double>(state.iterations());
  state.counters["shapes"] = static_cast<double>(brod.shape_count());
}
BENCHMARK(BM_BrodSelect)
    ->ArgNames({"obstacles", "directions"})
    ->Args({1, 1120})
    ->Args({1, 560})
    ->Args({1, 140})
    ->Args({100, 1120})
    ->Args({100, 560})
    ->Args({100, 140})
    ->Unit(benchmark::kMicrosecond);

// Exact gauge check of one obstacle over the 45 steps (stops at the first reachable step).
void BM_ExactFirstReachingStep(benchmark::State& state) {
  const auto obs = obstacles(1);
  const BrodOptions o = options(1);
  const ExactBackwardCheck exact(undesirable_set(obs[0], kVelocity, o.epsilon), kInput, o.reach);
  const auto xs = states(1);
  std::vector<std::int64_t> ns(1 << 18);
  std::size_t n = 0, i = 0;
  for (auto _ : state) {
    const std::int64_t t0 = safeteleop::monotonic_ns();
    const int k = exact.first_reaching_step(xs[i++ % xs.size()]);
    const std::int64_t t1 = safeteleop::monotonic_ns();
    benchmark::DoNotOptimize(k);
    if (n < ns.size()) ns[n++] = t1 - t0;
  }
  report_percentiles(state, ns, n);
}
BENCHMARK(BM_ExactFirstReachingStep)->Unit(benchmark::kMicrosecond);

// Setup: one BackwardReach (one obstacle shape), 45 steps x directions.
void BM_BackwardReachSetup(benchmark::State& state) {
  const int directions = static_cast<int>(state.range(0));
  const auto obs = obstacles(1);
  const BrodOptions o = options(directions);
  const auto target = undesirable_set(obs[0], kVelocity, o.epsilon);
  for (auto _ : state) {
    const BackwardReach reach(target, kInput, o.reach);
    benchmark::DoNotOptimize(reach.direction_count());
  }
}
BENCHMARK(BM_BackwardReachSetup)->ArgName("directions")->Arg(1120)->Arg(140)->Unit(benchmark::kMillisecond);

}  // namespace
