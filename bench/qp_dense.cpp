// Speed of the dense dual active-set solver on random strictly convex QPs (seeded): args = {n, m},
// m_eq = n/10 equalities, variable bounds on, general (full) H or diagonal H. 64 pre-generated
// feasible instances per size, cycled; each benchmark iteration is one cold solve. Per-solve times
// (monotonic clock) are reported as counters median_us / p99_us with the mean iterations and the
// number of non-`solved` answers. Shared 2-core machine: figures are noisy under load.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "safeteleop/core/clock.hpp"
#include "safeteleop/qp/dense_solver.hpp"

namespace {

namespace st = safeteleop;
namespace qp = safeteleop::qp;

double uniform(std::mt19937_64& rng, double a, double b) {
  return std::uniform_real_distribution<double>(a, b)(rng);
}

qp::DenseProblem random_qp(std::mt19937_64& rng, int n, int m_eq, int m, bool diagonal) {
  qp::DenseProblem p;
  const auto rand_mat = [&](int r, int c) {
    st::MatX M(r, c);
    for (int j = 0; j < c; ++j)
      for (int i = 0; i < r; ++i) M(i, j) = uniform(rng, -1.0, 1.0);
    return M;
  };
  if (diagonal) {
    p.H = st::MatX::Zero(n, n);
    for (int i = 0; i < n; ++i) p.H(i, i) = std::pow(10.0, uniform(rng, -1.0, 2.0));
  } else {
    const st::MatX G = rand_mat(n, n);
    p.H = G * G.transpose() + 0.1 * st::MatX::Identity(n, n);
  }
  p.f = 3.0 * rand_mat(n, 1);
  const st::VecX x0 = rand_mat(n, 1);
  p.A_eq = rand_mat(m_eq, n);
  p.b_eq = p.A_eq * x0;
  p.A = rand_mat(m, n);
  const st::VecX ax = p.A * x0;
  p.l = ax.array() - 0.5;
  p.u = ax.array() + 0.5;
  p.lb = x0.array() - 0.8;
  p.ub = x0.array() + 0.8;
  return p;
}

void BM_DenseRandom(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const int m = static_cast<int>(state.range(1));
  const bool diagonal = state.range(2) != 0;
  const int m_eq = n / 10;
  std::mt19937_64 rng(1234 + static_cast<std::uint64_t>(n * 1000 + m));
  std::vector<qp::DenseProblem> problems;
  for (int i = 0; i < 64; ++i) problems.push_back(random_qp(rng, n, m_eq, m, diagonal));
  qp::DenseSolver solver(n, m_eq, m);
  std::vector<double> times;
  double iterations = 0.0;
  int failures = 0;
  std::size_t i = 0;
  for (auto _ : state) {
    const qp::DenseProblem& p = problems[i++ % problems.size()];
    const std::int64_t t0 = st::monotonic_ns();
    const qp::Status s = solver.solve(p);
    const std::int64_t t1 = st::monotonic_ns();
    benchmark::DoNotOptimize(s);
    times.push_back(static_cast<double>(t1 - t0) * 1e-3);
    iterations += solver.info().iterations;
    if (s != qp::Status::solved) ++failures;
  }
  std::sort(times.begin(), times.end());
  state.counters["median_us"] = times[times.size() / 2];
  state.counters["p99_us"] = times[std::min(times.size() - 1, times.size() * 99 / 100)];
  state.counters["iterations_mean"] = iterations / static_cast<double>(times.size());
  state.counters["failures"] = failures;
}

}  // namespace

BENCHMARK(BM_DenseRandom)
    ->ArgNames({"n", "m", "diagH"})
    ->Args({10, 20, 0})
    ->Args({10, 20, 1})
    ->Args({30, 60, 0})
    ->Args({30, 60, 1})
    ->Args({100, 200, 0})
    ->Args({100, 200, 1})
    ->Unit(benchmark::kMicrosecond);
