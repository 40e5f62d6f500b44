// Polytope benchmarks: point-to-box distance (target <= 1 us), hull of 8 and 100 points, inflation of a
// 6-face polytope by an ellipsoid (real-time offsets, and setup with vertex enumeration).
//
// Besides Google Benchmark's mean time per iteration, the real-time cases time each call with the
// steady clock into a preallocated buffer and report the per-call median and p99 as counters
// (p50_ns, p99_ns; they include ~20-30 ns of clock overhead).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <random>
#include <vector>

#include "safeteleop/geometry/distance.hpp"
#include "safeteleop/geometry/hull.hpp"
#include "safeteleop/geometry/inflation.hpp"

namespace {

using namespace safeteleop;
using namespace safeteleop::geometry;

class Percentiles {
 public:
  Percentiles() { samples_.reserve(1 << 22); }
  void add(std::int64_t ns) {
    if (samples_.size() < samples_.capacity()) samples_.push_back(ns);
  }
  void report(benchmark::State& state) {
    if (samples_.empty()) return;
    std::sort(samples_.begin(), samples_.end());
    const auto at = [&](double q) {
      return static_cast<double>(
          samples_[static_cast<std::size_t>(q * static_cast<double>(samples_.size() - 1))]);
    };
    state.counters["p50_ns"] = at(0.50);
    state.counters["p99_ns"] = at(0.99);
  }

 private:
  std::vector<std::int64_t> samples_;
};

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::vector<Vec3> queries(int n, double half, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-half, half);
  std::vector<Vec3> q(static_cast<std::size_t>(n));
  for (auto& p : q) p = Vec3(u(rng), u(rng), u(rng));
  return q;
}

void BM_DistanceBox8(benchmark::State& state) {
  const Polytope B = Polytope::box(Vec3(-0.5, -0.5, 0.0), Vec3(0.5, 0.5, 1.0));
  // Outside query points only (the inside case is a 6-row test).
  std::vector<Vec3> q;
  for (const Vec3& p : queries(4096, 3.0, 1))
    if (!B.contains(p, 0.0)) q.push_back(p);
  Percentiles pct;
  std::size_t k = 0;
  for (auto _ : state) {
    const Vec3& p = q[k++ % q.size()];
    const std::int64_t t0 = now_ns();
    const PointDistance d = distance(B, p);
    const std::int64_t t1 = now_ns();
    benchmark::DoNotOptimize(d);
    pct.add(t1 - t0);
  }
  pct.report(state);
}
BENCHMARK(BM_DistanceBox8);

void BM_DistanceBox8Untimed(benchmark::State& state) {  // no per-call clock: pure throughput
  const Polytope B = Polytope::box(Vec3(-0.5, -0.5, 0.0), Vec3(0.5, 0.5, 1.0));
  const std::vector<Vec3> q = queries(4096, 3.0, 2);
  std::size_t k = 0;
  for (auto _ : state) benchmark::DoNotOptimize(distance(B, q[k++ % q.size()]));
}
BENCHMARK(BM_DistanceBox8Untimed);

void BM_SignedDistanceBox8(benchmark::State& state) {
  const Polytope B = Polytope::box(Vec3(-0.5, -0.5, 0.0), Vec3(0.5, 0.5, 1.0));
  const std::vector<Vec3> q = queries(4096, 1.5, 3);
  std::size_t k = 0;
  for (auto _ : state) benchmark::DoNotOptimize(signed_distance(B, q[k++ % q.size()]));
}
BENCHMARK(BM_SignedDistanceBox8);

void BM_Hull(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  std::vector<Vec3> pts = queries(n, 1.0, 4);
  if (n == 8) {  // a box's corners
    for (int k = 0; k < 8; ++k) pts[k] = Vec3((k & 1) ? 1 : -1, (k & 2) ? 1 : -1, (k & 4) ? 1 : -1);
  }
  for (auto _ : state) benchmark::DoNotOptimize(Polytope::from_vertices(pts));
}
BENCHMARK(BM_Hull)->Arg(8)->Arg(100)->Unit(benchmark::kMicrosecond);

void BM_InflateOffsetsEllipsoid6Faces(benchmark::State& state) {
  const Polytope B = Polytope::box(Vec3(-0.5, -0.5, 0.0), Vec3(0.5, 0.5, 1.0));
  const Ellipsoid3 E(Vec3(0.1, 0.0, 0.0), Vec3(0.04, 0.01, 0.02).asDiagonal().toDenseMatrix());
  VecX b(6);
  Percentiles pct;
  for (auto _ : state) {
    const std::int64_t t0 = now_ns();
    const InflationStatus s = inflate_offsets(B.A(), B.b(), E, b);
    const std::int64_t t1 = now_ns();
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(b.data());
    pct.add(t1 - t0);
  }
  pct.report(state);
}
BENCHMARK(BM_InflateOffsetsEllipsoid6Faces);

void BM_InflateOffsetsAndVertices6Faces(benchmark::State& state) {  // online offsets + vertex enumeration
  const Polytope B = Polytope::box(Vec3(-0.5, -0.5, 0.0), Vec3(0.5, 0.5, 1.0));
  const Ellipsoid3 E(Vec3(0.1, 0.0, 0.0), Vec3(0.04, 0.01, 0.02).asDiagonal().toDenseMatrix());
  VecX b(6);
  VertexMatrix V(3, 20);
  Percentiles pct;
  for (auto _ : state) {
    const std::int64_t t0 = now_ns();
    (void)inflate_offsets(B.A(), B.b(), E, b);
    const VertexEnumerationResult r = enumerate_vertices(B.A(), b, 1e-9, V);
    const std::int64_t t1 = now_ns();
    benchmark::DoNotOptimize(r);
    pct.add(t1 - t0);
  }
  pct.report(state);
}
BENCHMARK(BM_InflateOffsetsAndVertices6Faces);

void BM_InflateSetupEllipsoid6Faces(benchmark::State& state) {  // allocating: Polytope with both forms
  const Polytope B = Polytope::box(Vec3(-0.5, -0.5, 0.0), Vec3(0.5, 0.5, 1.0));
  const Ellipsoid3 E(Vec3(0.1, 0.0, 0.0), Vec3(0.04, 0.01, 0.02).asDiagonal().toDenseMatrix());
  for (auto _ : state) benchmark::DoNotOptimize(inflate(B, E));
}
BENCHMARK(BM_InflateSetupEllipsoid6Faces)->Unit(benchmark::kMicrosecond);

}  // namespace
