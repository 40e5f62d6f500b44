// Speed of the dense dual active-set solver.
// BM_DenseRandom (the set of earlier rounds, unchanged for before/after): random strictly convex QPs
// (seeded): args = {n, m},
// m_eq = n/10 equalities, variable bounds on, general (full) H or diagonal H. 64 pre-generated
// feasible instances per size, cycled; each benchmark iteration is one cold solve. Per-solve times
// (monotonic clock) are reported as counters median_us / p99_us with the mean iterations and the
// number of non-`solved` answers. Shared 2-core machine: figures are noisy under load.
// BM_QpMpcProblem, BM_DenseSequence, BM_DenseSet: the comparison set of issue 18
// (support/dense_suite.hpp; docs/qp.md "Dense path"): per-solve wall p50_us / p99_us, CPU
// cpu_p50_us / cpu_p99_us, iterations_mean, kkt_max (worst KKT residual of the solved answers of the
// first pass), infeasible_certified (rays passing farkas_check), other_status. The same problems are
// solved by DAQP in bench/peers/qp_dense_daqp.cpp (CMake option SAFETELEOP_BENCH_DAQP).

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "safeteleop/core/clock.hpp"
#include "safeteleop/qp/dense_solver.hpp"
#include "safeteleop/qp/kkt.hpp"
#include "support/dense_suite.hpp"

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

// ---- issue 18: the comparison set (support/dense_suite.hpp), per-solve samples ----

using st::bench::RandomKind;
using st::bench::SolveSamples;

/// Times one solve and records its samples; the KKT / Farkas check runs outside the timed region.
template <typename Solve>
void sample(SolveSamples& out, const qp::DenseProblem& p, const qp::DenseSolver& solver, Solve&& solve,
            bool check) {
  const double c0 = st::bench::thread_cpu_us();
  const std::int64_t t0 = st::monotonic_ns();
  const qp::Status s = solve();
  const std::int64_t t1 = st::monotonic_ns();
  const double c1 = st::bench::thread_cpu_us();
  benchmark::DoNotOptimize(s);
  if (out.wall_us.size() < out.wall_us.capacity()) {
    out.wall_us.push_back(static_cast<double>(t1 - t0) * 1e-3);
    out.cpu_us.push_back(c1 - c0);
  }
  ++out.solves;
  out.iterations_sum += solver.info().iterations;
  if (s == qp::Status::solved) {
    ++out.solved;
    if (check) {
      const bool bounds = p.lb.size() > 0;
      const qp::KktResiduals r = qp::kkt_residuals(p, solver.x(), solver.y_eq(), solver.y(),
                                                   bounds ? st::VecX(solver.y_bounds()) : st::VecX());
      out.kkt_max = std::max(out.kkt_max, r.max());
    }
  } else if (s == qp::Status::infeasible) {
    if (check) {
      const qp::FarkasCheck c =
          qp::farkas_check(p, solver.farkas_y_eq(), solver.farkas_y(), solver.farkas_y_bounds());
      if (c.proves_infeasible()) ++out.infeasible_certified;
      out.farkas_residual_max = std::max(out.farkas_residual_max, c.residual);
    }
  } else {
    ++out.other;
  }
}

const std::vector<qp::DenseProblem>& sequence(bool hard) {
  static std::vector<qp::DenseProblem> seqs[2];
  auto& s = seqs[hard ? 1 : 0];
  if (s.empty()) s = st::bench::sequence_dense(hard);
  return s;
}

/// The problem (`qp mpc --horizon 50 --halfspaces 4`), K cold solves as `qp solve` does them.
/// Arg 0: DenseChanges::all (every solve reads and validates the matrices); 1: DenseChanges::vectors
/// after the first (the matrices are the same; only the working set is cold).
void BM_QpMpcProblem(benchmark::State& state) {
  const qp::DenseProblem p = st::bench::qp_mpc_custom_problem();
  const auto changes = state.range(0) == 0 ? qp::DenseChanges::all : qp::DenseChanges::vectors;
  qp::DenseSolver solver(static_cast<int>(p.H.rows()), 0, static_cast<int>(p.A.rows()));
  (void)solver.solve(p);
  SolveSamples out;
  for (auto _ : state)
    sample(
        out, p, solver, [&] { return solver.solve(p, qp::WarmStart::cold, changes); }, out.solves == 0);
  out.report(state);
}

/// The benchmark sequences' dense forms, 1000 cycles; one benchmark iteration = one pass. Args: hard,
/// warm (keep_working_set), changes (0 all, 1 no_hessian: H is the same every cycle).
void BM_DenseSequence(benchmark::State& state) {
  const auto& seq = sequence(state.range(0) != 0);
  const auto warm = state.range(1) != 0 ? qp::WarmStart::keep_working_set : qp::WarmStart::cold;
  const auto changes = state.range(2) != 0 ? qp::DenseChanges::no_hessian : qp::DenseChanges::all;
  qp::DenseSolver solver(static_cast<int>(seq[0].H.rows()), 0, static_cast<int>(seq[0].A.rows()));
  SolveSamples out;
  bool first_pass = true;
  for (auto _ : state) {
    for (std::size_t i = 0; i < seq.size(); ++i)
      sample(
          out, seq[i], solver,
          [&] { return solver.solve(seq[i], warm, i == 0 ? qp::DenseChanges::all : changes); }, first_pass);
    first_pass = false;
  }
  out.report(state);
}

/// Random set: 16 problems per (n, m, kind) (2 in a smoke run); one benchmark iteration = one pass over the
/// 16, each solved cold with DenseChanges::all (every problem is new); KKT / Farkas checks on the first pass.
void BM_DenseSet(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const int m = static_cast<int>(state.range(1));
  const auto kind = static_cast<RandomKind>(state.range(2));
  const auto problems = st::bench::random_dense_set(n, m, kind, st::bench::workload(16, 2));
  qp::DenseSolver solver(n, n / 10, m);
  SolveSamples out;
  bool first_pass = true;
  for (auto _ : state) {
    for (const qp::DenseProblem& p : problems)
      sample(
          out, p, solver, [&] { return solver.solve(p); }, first_pass);
    first_pass = false;
  }
  out.report(state);
}

void dense_set_args(benchmark::internal::Benchmark* b) {
  b->ArgNames({"n", "m", "kind"});
  for (const auto& nm : std::vector<std::pair<int, int>>{
           {10, 20}, {10, 40}, {30, 60}, {30, 120}, {100, 200}, {100, 400}, {300, 300}, {300, 1200}})
    for (int kind = 0; kind < 4; ++kind) b->Args({nm.first, nm.second, kind});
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
BENCHMARK(BM_QpMpcProblem)->ArgName("vectors")->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_DenseSequence)
    ->ArgNames({"hard", "warm", "no_hessian"})
    ->Args({0, 0, 0})
    ->Args({0, 1, 0})
    ->Args({0, 0, 1})
    ->Args({0, 1, 1})
    ->Args({1, 0, 0})
    ->Args({1, 1, 0})
    ->Args({1, 0, 1})
    ->Args({1, 1, 1})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DenseSet)->Apply(dense_set_args)->Unit(benchmark::kMillisecond);
