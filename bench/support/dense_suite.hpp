#pragma once
// The dense QP comparison set of issue 18 (header-only bench helper, allocating, not timed):
//   - the benchmark MPC sequences' dense forms (mpc/benchmark_problem.hpp, closed loop with the
//     LTI-chain solver as in bench_qp_mpc, then qp::to_dense): easy and hard, N = 50, 1000 cycles;
//   - the `safeteleop qp mpc --horizon 50 --halfspaces 4` problem (custom case, cycle 0);
//   - seeded random dense QPs of MPC users' sizes, n 10-300, m up to 4n, of four kinds: feasible with
//     a general H, feasible with a diagonal H, degenerate (duplicate rows, redundant equalities, zero
//     rows, weakly active rows at the solution) and infeasible (two copies of a row with disjoint
//     intervals, placed among the others).
// Used by bench_qp_dense and by the optional DAQP peer harness (bench/peers/, SAFETELEOP_BENCH_DAQP).

#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "safeteleop/mpc/benchmark_problem.hpp"
#include "safeteleop/qp/kkt.hpp"
#include "safeteleop/qp/lti_chain_solver.hpp"
#include "safeteleop/qp/problem.hpp"
#include "support/smoke.hpp"

namespace safeteleop::bench {

enum class RandomKind : int { general = 0, diagonal = 1, degenerate = 2, infeasible = 3 };

inline const char* to_string(RandomKind k) {
  switch (k) {
    case RandomKind::general:
      return "general";
    case RandomKind::diagonal:
      return "diagonal";
    case RandomKind::degenerate:
      return "degenerate";
    case RandomKind::infeasible:
      return "infeasible";
  }
  return "?";
}

inline double uniform(std::mt19937_64& rng, double a, double b) {
  return std::uniform_real_distribution<double>(a, b)(rng);
}

inline MatX random_matrix(std::mt19937_64& rng, int r, int c) {
  MatX M(r, c);
  for (int j = 0; j < c; ++j)
    for (int i = 0; i < r; ++i) M(i, j) = uniform(rng, -1.0, 1.0);
  return M;
}

/// One random QP of the set: m_eq = n/10 equalities, m general rows (l ≤ Ax ≤ u around A x0), bounds.
inline qp::DenseProblem random_dense_qp(std::mt19937_64& rng, int n, int m, RandomKind kind) {
  qp::DenseProblem p;
  const int m_eq = n / 10;
  if (kind == RandomKind::diagonal) {
    p.H = MatX::Zero(n, n);
    for (int i = 0; i < n; ++i) p.H(i, i) = std::pow(10.0, uniform(rng, -1.0, 2.0));
  } else {
    const MatX G = random_matrix(rng, n, n);
    p.H = G * G.transpose() / n + 0.1 * MatX::Identity(n, n);
  }
  p.f = 3.0 * random_matrix(rng, n, 1);
  const VecX x0 = random_matrix(rng, n, 1);
  p.A_eq = random_matrix(rng, m_eq, n);
  p.A = random_matrix(rng, m, n);
  if (kind == RandomKind::degenerate) {
    // A quarter of the rows are copies (or scaled copies) of others, some rows are zero, and the last
    // equality (if any) is the sum of the others (redundant, consistent).
    for (int i = 0; i < m / 4; ++i) {
      const int src = std::uniform_int_distribution<int>(0, m - 1)(rng);
      const int dst = std::uniform_int_distribution<int>(0, m - 1)(rng);
      p.A.row(dst) = (i % 2 == 0 ? 1.0 : -2.0) * p.A.row(src);
    }
    for (int i = 0; i < std::max(1, m / 20); ++i)
      p.A.row(std::uniform_int_distribution<int>(0, m - 1)(rng)).setZero();
    if (m_eq >= 2) p.A_eq.row(m_eq - 1) = p.A_eq.topRows(m_eq - 1).colwise().sum();
  }
  p.b_eq = p.A_eq * x0;
  const VecX ax = p.A * x0;
  p.l.resize(m);
  p.u.resize(m);
  for (int i = 0; i < m; ++i) {
    if (kind == RandomKind::degenerate && i % 2 == 0) {  // touches x0: weakly active candidates
      p.l[i] = -qp::kInfinity;
      p.u[i] = ax[i];
      continue;
    }
    p.l[i] = i % 3 == 0 ? -qp::kInfinity : ax[i] - 0.5;
    p.u[i] = i % 3 == 2 ? qp::kInfinity : ax[i] + 0.5;
  }
  p.lb = x0.array() - 0.8;
  p.ub = x0.array() + 0.8;
  if (kind == RandomKind::infeasible && m >= 2) {
    // Two rows a and −a with a x ≤ v and −a x ≤ −v − 1: no x satisfies both (zero-width feasible set
    // of the others is untouched; the certificate uses these two rows).
    const int i = std::uniform_int_distribution<int>(0, m - 2)(rng);
    const double v = p.A.row(i).dot(x0) + uniform(rng, -0.5, 0.5);
    p.A.row(i + 1) = -p.A.row(i);
    p.l[i] = -qp::kInfinity;
    p.u[i] = v;
    p.l[i + 1] = -qp::kInfinity;
    p.u[i + 1] = -v - 1.0;
  }
  return p;
}

inline std::vector<qp::DenseProblem> random_dense_set(int n, int m, RandomKind kind, int count) {
  std::mt19937_64 rng(1800 + static_cast<std::uint64_t>(n) * 100000 + static_cast<std::uint64_t>(m) * 10 +
                      static_cast<std::uint64_t>(kind));
  std::vector<qp::DenseProblem> out;
  out.reserve(static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i) out.push_back(random_dense_qp(rng, n, m, kind));
  return out;
}

/// Dense forms of the 1000 cycles of a benchmark sequence (bench_qp_mpc's closed loop; 25 in a smoke run).
inline std::vector<qp::DenseProblem> sequence_dense(bool hard, int horizon = 50) {
  mpc::BenchmarkProblemOptions o =
      hard ? mpc::BenchmarkProblemOptions::hard() : mpc::BenchmarkProblemOptions::easy();
  o.horizon = horizon;
  o.cycles = workload(o.cycles, 25);
  mpc::BenchmarkSequence seq(o);
  qp::LtiChainSolver solver(horizon, 3, 6, static_cast<int>(seq.chain().C.rows()));
  std::vector<qp::DenseProblem> out;
  out.reserve(static_cast<std::size_t>(o.cycles));
  while (!seq.done()) {
    out.push_back(qp::to_dense(seq.chain()));
    if (solver.solve(seq.chain()) == qp::Status::solved) {
      seq.advance_with_plan(solver.x());
    } else {
      seq.advance();
    }
  }
  return out;
}

/// `safeteleop qp mpc --horizon 50 --halfspaces 4` (custom case, cycle 0): the problem.
inline qp::DenseProblem qp_mpc_custom_problem(int horizon = 50, int halfspaces = 4) {
  mpc::BenchmarkProblemOptions o;
  o.horizon = horizon;
  o.halfspaces_per_step = halfspaces;
  o.cycles = 1;
  mpc::BenchmarkSequence seq(o);
  qp::DenseProblem dense;
  seq.qp().to_dense(dense);
  return dense;
}

inline double thread_cpu_us() noexcept {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return 1e6 * static_cast<double>(t.tv_sec) + 1e-3 * static_cast<double>(t.tv_nsec);
}

/// Per-solve samples of one benchmark: wall and CPU time, iterations, worst KKT residual (solved
/// answers) and Farkas check (infeasible ones).
struct SolveSamples {
  std::vector<double> wall_us, cpu_us;
  double iterations_sum = 0.0, kkt_max = 0.0, farkas_residual_max = 0.0;
  int solves = 0, solved = 0, infeasible_certified = 0, other = 0;
  SolveSamples() {
    wall_us.reserve(1 << 20);
    cpu_us.reserve(1 << 20);
  }
  static double pct(std::vector<double> v, double q) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
  }
  template <typename State>
  void report(State& state, const std::string& prefix = "") const {
    state.counters[prefix + "p50_us"] = pct(wall_us, 0.5);
    state.counters[prefix + "p99_us"] = pct(wall_us, 0.99);
    state.counters[prefix + "cpu_p50_us"] = pct(cpu_us, 0.5);
    state.counters[prefix + "cpu_p99_us"] = pct(cpu_us, 0.99);
    state.counters[prefix + "iterations_mean"] = solves > 0 ? iterations_sum / solves : 0.0;
    state.counters[prefix + "kkt_max"] = kkt_max;
    state.counters[prefix + "solved"] = solved;
    state.counters[prefix + "infeasible_certified"] = infeasible_certified;
    state.counters[prefix + "other_status"] = other;
  }
};

}  // namespace safeteleop::bench
