// Speed of the exact separating-plane solver (4.24) on pre-generated random instances
// (seeded): rotated boxes (8 vertices, 3-D), random 16-point polytopes (3-D) and 16-point
// polytopes in the 6-D state space. The point is always outside the hull (solved instances).
//
// Each benchmark iteration solves one instance (cycling through 1024 of them). Besides the mean
// (Google Benchmark's time column), per-call times are taken with the monotonic clock and
// reported as counters median_ns and p99_ns (they include ~20 ns of clock overhead).

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/QR>

#include "safeteleop/core/clock.hpp"
#include "safeteleop/qp/min_norm.hpp"

namespace {

namespace st = safeteleop;

template <int D>
struct Instance {
  st::Vec<D> point;
  Eigen::Matrix<double, D, Eigen::Dynamic> vertices;
};

template <int D>
st::Vec<D> random_vec(std::mt19937_64& rng, double scale) {
  std::normal_distribution<double> n(0.0, scale);
  st::Vec<D> v;
  for (int i = 0; i < D; ++i) v(i) = n(rng);
  return v;
}

template <int D>
std::vector<Instance<D>> make_instances(int vertex_count, bool box, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<Instance<D>> out;
  while (out.size() < 1024) {
    Instance<D> inst;
    inst.vertices.resize(D, vertex_count);
    if (box) {
      st::Mat<D> M;
      for (int j = 0; j < D; ++j) M.col(j) = random_vec<D>(rng, 1.0);
      const st::Mat<D> R = Eigen::HouseholderQR<st::Mat<D>>(M).householderQ();
      for (int k = 0; k < vertex_count; ++k) {
        st::Vec<D> s;
        for (int i = 0; i < D; ++i) s(i) = (k & (1 << i)) ? 0.5 : -0.5;
        inst.vertices.col(k) = R * s;
      }
    } else {
      for (int k = 0; k < vertex_count; ++k) inst.vertices.col(k) = random_vec<D>(rng, 0.5);
    }
    inst.point = random_vec<D>(rng, 1.0);
    inst.point += inst.point.normalized() * 1.0;  // mostly outside
    if (st::qp::svm_separating_plane<D>(inst.point, inst.vertices).status == st::qp::MinNormStatus::kSolved) {
      out.push_back(std::move(inst));
    }
  }
  return out;
}

template <int D>
void run(benchmark::State& state, const std::vector<Instance<D>>& instances) {
  std::vector<std::int64_t> times;
  times.reserve(1 << 22);
  std::size_t i = 0;
  double iterations = 0.0;
  for (auto _ : state) {
    const Instance<D>& inst = instances[i++ & 1023];
    const std::int64_t t0 = st::monotonic_ns();
    const auto plane = st::qp::svm_separating_plane<D>(inst.point, inst.vertices);
    const std::int64_t t1 = st::monotonic_ns();
    benchmark::DoNotOptimize(plane);
    iterations += plane.iterations;
    if (times.size() < times.capacity()) times.push_back(t1 - t0);
  }
  if (!times.empty()) {
    std::sort(times.begin(), times.end());
    state.counters["median_ns"] = static_cast<double>(times[times.size() / 2]);
    state.counters["p99_ns"] = static_cast<double>(times[(times.size() * 99) / 100]);
  }
  state.counters["active_set_changes"] = iterations / static_cast<double>(state.iterations());
}

void BM_SvmPlane_3D_8Vertices(benchmark::State& state) {
  static const auto instances = make_instances<3>(8, true, 1);
  run<3>(state, instances);
}
void BM_SvmPlane_3D_16Vertices(benchmark::State& state) {
  static const auto instances = make_instances<3>(16, false, 2);
  run<3>(state, instances);
}
void BM_SvmPlane_6D_16Vertices(benchmark::State& state) {
  static const auto instances = make_instances<6>(16, false, 3);
  run<6>(state, instances);
}

BENCHMARK(BM_SvmPlane_3D_8Vertices);
BENCHMARK(BM_SvmPlane_3D_16Vertices);
BENCHMARK(BM_SvmPlane_6D_16Vertices);

}  // namespace
