// Ellipsoid calculus and the Löwner-John ellipsoid. Each benchmark records the time of every call
// (or of a batch of kBatch calls for the sub-100 ns operations) and reports its median and p99
// as counters (p50_ns, p99_ns per call), next to Google Benchmark's mean.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <random>
#include <vector>

#include "safeteleop/core/clock.hpp"
#include "safeteleop/geometry/ellipsoid.hpp"
#include "safeteleop/geometry/lowner_john.hpp"

namespace {

using namespace safeteleop;
using namespace safeteleop::geometry;

template <int N>
Vec<N> gaussian(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Vec<N> v;
  for (int i = 0; i < N; ++i) v(i) = n(rng);
  return v;
}

template <int N>
std::vector<Vec<N>> box_vertices(const Vec<N>& half) {
  std::vector<Vec<N>> out;
  for (int mask = 0; mask < (1 << N); ++mask) {
    Vec<N> v;
    for (int i = 0; i < N; ++i) v(i) = (mask >> i) & 1 ? half(i) : -half(i);
    out.push_back(v);
  }
  return out;
}

class PercentileRecorder {
 public:
  explicit PercentileRecorder(double calls_per_sample) : calls_(calls_per_sample) {
    samples_.reserve(1 << 20);
  }
  void add(std::int64_t ns) {
    if (samples_.size() < samples_.capacity()) samples_.push_back(static_cast<double>(ns) / calls_);
  }
  void report(benchmark::State& state) {
    if (samples_.empty()) return;
    std::sort(samples_.begin(), samples_.end());
    auto at = [&](double p) {
      return samples_[static_cast<std::size_t>(p * static_cast<double>(samples_.size() - 1))];
    };
    state.counters["p50_ns"] = at(0.50);
    state.counters["p99_ns"] = at(0.99);
  }

 private:
  double calls_;
  std::vector<double> samples_;
};

template <int N>
void run_lowner_john(benchmark::State& state, const std::vector<std::vector<Vec<N>>>& clouds, double tol) {
  std::size_t capacity = 0;
  for (const auto& c : clouds) capacity = std::max(capacity, c.size());
  LownerJohnSolver<N> solver(static_cast<int>(capacity), {.tolerance = tol});
  LownerJohnResult<N> result;
  PercentileRecorder rec(1.0);
  std::size_t next = 0;
  long iterations = 0;
  long solves = 0;
  for (auto _ : state) {
    const auto& cloud = clouds[next];
    next = (next + 1) % clouds.size();
    const std::int64_t t0 = monotonic_ns();
    solver.solve(cloud, result);
    const std::int64_t t1 = monotonic_ns();
    benchmark::DoNotOptimize(result.ellipsoid.shape().data());
    rec.add(t1 - t0);
    iterations += result.iterations;
    ++solves;
  }
  rec.report(state);
  state.counters["iterations"] = static_cast<double>(iterations) / static_cast<double>(std::max(1L, solves));
}

void BM_LownerJohn3D_8RandomPoints(benchmark::State& state) {
  std::mt19937_64 rng(1);
  std::vector<std::vector<Vec3>> clouds(256);
  for (auto& c : clouds) {
    for (int i = 0; i < 8; ++i) c.push_back(gaussian<3>(rng));
  }
  run_lowner_john<3>(state, clouds, 1e-6);
}
BENCHMARK(BM_LownerJohn3D_8RandomPoints);

void BM_LownerJohn3D_8PerturbedBoxVertices(benchmark::State& state) {
  // Inflated-obstacle-like: vertices of random boxes, rotated and perturbed.
  std::mt19937_64 rng(2);
  std::vector<std::vector<Vec3>> clouds(256);
  for (auto& c : clouds) {
    const Vec3 half = Vec3(0.2, 0.2, 0.2) + gaussian<3>(rng).cwiseAbs();
    const Mat3 R = Eigen::AngleAxisd(gaussian<1>(rng)(0), gaussian<3>(rng).normalized()).toRotationMatrix();
    for (const auto& v : box_vertices<3>(half)) c.push_back(R * v + 0.05 * gaussian<3>(rng));
  }
  run_lowner_john<3>(state, clouds, 1e-6);
}
BENCHMARK(BM_LownerJohn3D_8PerturbedBoxVertices);

void BM_LownerJohn3D_InputBox(benchmark::State& state) {
  run_lowner_john<3>(state, {box_vertices<3>(Vec3(2.0, 0.3, 2.0))}, 1e-6);
}
BENCHMARK(BM_LownerJohn3D_InputBox);

void BM_LownerJohn6D_Box64Vertices(benchmark::State& state) {
  Vec6 half;
  half << 2.0, 0.5, 2.0, 1.5, 0.5, 1.5;
  run_lowner_john<6>(state, {box_vertices<6>(half)}, 1e-6);
}
BENCHMARK(BM_LownerJohn6D_Box64Vertices);

void BM_LownerJohn6D_Box64PerturbedVertices(benchmark::State& state) {
  std::mt19937_64 rng(3);
  Vec6 half;
  half << 2.0, 0.5, 2.0, 1.5, 0.5, 1.5;
  std::vector<std::vector<Vec6>> clouds(64);
  for (auto& c : clouds) {
    for (const auto& v : box_vertices<6>(half)) c.push_back(v + 0.05 * gaussian<6>(rng));
  }
  run_lowner_john<6>(state, clouds, 1e-6);
}
BENCHMARK(BM_LownerJohn6D_Box64PerturbedVertices);

void BM_LownerJohn6D_64RandomPoints(benchmark::State& state) {
  std::mt19937_64 rng(4);
  std::vector<std::vector<Vec6>> clouds(64);
  for (auto& c : clouds) {
    for (int i = 0; i < 64; ++i) c.push_back(gaussian<6>(rng));
  }
  run_lowner_john<6>(state, clouds, 1e-6);
}
BENCHMARK(BM_LownerJohn6D_64RandomPoints);

template <int N, typename Op>
void run_batched(benchmark::State& state, Op&& op) {
  constexpr int kBatch = 64;
  PercentileRecorder rec(kBatch);
  for (auto _ : state) {
    const std::int64_t t0 = monotonic_ns();
    for (int i = 0; i < kBatch; ++i) op(i);
    rec.add(monotonic_ns() - t0);
  }
  state.SetItemsProcessed(state.iterations() * kBatch);
  rec.report(state);
}

template <int N>
void BM_Contains(benchmark::State& state) {
  std::mt19937_64 rng(5);
  Mat<N, N> A;
  for (int j = 0; j < N; ++j) A.col(j) = gaussian<N>(rng);
  const Ellipsoid<N> E(gaussian<N>(rng), A * A.transpose());
  std::vector<Vec<N>> xs(64);
  for (auto& x : xs) x = E.center() + gaussian<N>(rng);
  int inside = 0;
  run_batched<N>(state, [&](int i) { inside += E.contains(xs[static_cast<std::size_t>(i)]); });
  benchmark::DoNotOptimize(inside);
}
BENCHMARK(BM_Contains<3>);
BENCHMARK(BM_Contains<6>);

template <int N>
void BM_ContainsFlat(benchmark::State& state) {  // eigen-decomposition path
  std::mt19937_64 rng(6);
  Mat<N, N> A;
  for (int j = 0; j < N; ++j) A.col(j) = j + 1 < N ? gaussian<N>(rng) : Vec<N>::Zero();
  const Ellipsoid<N> E(gaussian<N>(rng), A * A.transpose());
  std::vector<Vec<N>> xs(64);
  for (auto& x : xs) x = E.center() + gaussian<N>(rng);
  int inside = 0;
  run_batched<N>(state, [&](int i) { inside += E.contains(xs[static_cast<std::size_t>(i)]); });
  benchmark::DoNotOptimize(inside);
}
BENCHMARK(BM_ContainsFlat<3>);
BENCHMARK(BM_ContainsFlat<6>);

template <int N>
void BM_Support(benchmark::State& state) {
  std::mt19937_64 rng(7);
  Mat<N, N> A;
  for (int j = 0; j < N; ++j) A.col(j) = gaussian<N>(rng);
  const Ellipsoid<N> E(gaussian<N>(rng), A * A.transpose());
  std::vector<Vec<N>> ls(64);
  for (auto& l : ls) l = gaussian<N>(rng);
  double sum = 0.0;
  run_batched<N>(state, [&](int i) { sum += E.support(ls[static_cast<std::size_t>(i)]); });
  benchmark::DoNotOptimize(sum);
}
BENCHMARK(BM_Support<3>);
BENCHMARK(BM_Support<6>);

void BM_ProjectInverseForm6To3(benchmark::State& state) {
  std::mt19937_64 rng(8);
  Mat6 A;
  for (int j = 0; j < 6; ++j) A.col(j) = gaussian<6>(rng);
  const Mat6 P = A * A.transpose() + Mat6::Identity();
  const Vec6 q = gaussian<6>(rng);
  Ellipsoid3 out;
  run_batched<6>(state, [&](int) {
    benchmark::DoNotOptimize(project_inverse_form<6, 3>(q, P, {0, 1, 2}, out));
  });
}
BENCHMARK(BM_ProjectInverseForm6To3);

}  // namespace
