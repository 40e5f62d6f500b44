// Speed of the QP solvers on the closed-loop MPC benchmark of issue 3 (mpc/benchmark_problem.hpp):
// 1000 cycles of the condensed double-integrator QP (N = 50, 150 variables), easy (4 half-spaces per
// step) and hard (10 per step, v[N] = 0, weights 1000 → 1).
//
// The sequence is generated once per configuration in closed loop (the reference LtiChainSolver's
// u[0] is applied each cycle) and stored, so every variant below replays exactly the same 1000 QPs.
// One benchmark iteration = one pass over the whole sequence; each solve is timed on its own and
// the counters report, over all solves of all iterations:
//   p50_ns, p99_ns, max_ns      per-solve wall-clock time (support/iteration_percentiles.hpp)
//   cpu_p50_us, cpu_p99_us      per-solve CPU time of this thread (CLOCK_THREAD_CPUTIME_ID): time
//                               the thread was descheduled (the machine is shared) is not counted,
//                               cache pollution by other processes is
//   iterations_mean / _max      active-set changes per solve
//   active_mean                 final working-set size
//   violation_max               max violation of the (unit-norm) stage rows and of the input box,
//                               checked by an independent chain simulation (not the solver's values)
//   failures                    solves whose status was not `solved`
// Variants: LtiChain cold, LtiChain warm (keep_working_set: the half-spaces change every cycle), the
// dense path cold / warm on the same problems (dense/chain ratio = compare the two rows), `keep`
// (working set AND factorisation) on a sequence where only f changes (cycle 0's constraints with the
// operator commands of all cycles), and growth with N (20, 50, 100) and half-spaces per step
// (2, 4, 10, 20), `_OneRow` (Settings::batch_violated_bounds = false: one row per iteration, the
// method before the bound batch) and `_NoAxes` (Settings::chain_axis_kernels = false: dense 6×6
// products in the chain passes) for a before/after on the same binary. Figures are taken on a shared
// 2-core machine: expect noise under load.

#include <benchmark/benchmark.h>
#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include "safeteleop/mpc/benchmark_problem.hpp"
#include "safeteleop/qp/dense_solver.hpp"
#include "safeteleop/qp/kkt.hpp"
#include "safeteleop/qp/lti_chain_solver.hpp"
#include "support/iteration_percentiles.hpp"
#include "support/smoke.hpp"

namespace {

namespace st = safeteleop;
namespace qp = safeteleop::qp;

struct Sequence {
  std::vector<qp::LtiChainProblem> problems;
  int horizon = 0;
  int rows_capacity = 0;
};

/// Max violation of the stage rows (unit-norm rows) and of wl ≤ x ≤ wu at x, by simulation.
double violation(const qp::LtiChainProblem& p, const Eigen::Ref<const st::VecX>& x) {
  std::vector<st::VecX> y(static_cast<std::size_t>(p.horizon) + 1);
  y[0] = p.y0;
  for (int k = 0; k < p.horizon; ++k)
    y[static_cast<std::size_t>(k) + 1] =
        p.Phi * y[static_cast<std::size_t>(k)] + p.Gamma * x.segment(k * p.nw, p.nw);
  double worst = 0.0;
  for (int i = 0; i < p.rows; ++i) {
    const double v = p.C.row(i).dot(y[static_cast<std::size_t>(p.stage[i])]);
    if (p.u[i] < qp::kInfinity) worst = std::max(worst, v - p.u[i]);
    if (p.l[i] > -qp::kInfinity) worst = std::max(worst, p.l[i] - v);
  }
  for (Eigen::Index j = 0; j < x.size(); ++j) worst = std::max({worst, x[j] - p.wu[j], p.wl[j] - x[j]});
  return worst;
}

Sequence make_sequence(const st::mpc::BenchmarkProblemOptions& options) {
  st::mpc::BenchmarkSequence seq(options);
  Sequence out;
  out.horizon = options.horizon;
  out.rows_capacity = static_cast<int>(seq.chain().C.rows());
  qp::LtiChainSolver solver(options.horizon, 3, 6, out.rows_capacity);
  out.problems.reserve(static_cast<std::size_t>(options.cycles));
  while (!seq.done()) {
    out.problems.push_back(seq.chain());
    const qp::Status s = solver.solve(seq.chain());
    if (s == qp::Status::solved) {
      seq.advance_with_plan(solver.x());  // hard case: next planes along this plan
    } else {
      seq.advance();
    }
  }
  return out;
}

const Sequence& cached(int horizon, int halfspaces, bool hard) {
  struct Entry {
    int horizon, halfspaces;
    bool hard;
    std::unique_ptr<Sequence> seq;
  };
  static std::vector<Entry> cache;
  for (const Entry& e : cache)
    if (e.horizon == horizon && e.halfspaces == halfspaces && e.hard == hard) return *e.seq;
  st::mpc::BenchmarkProblemOptions o =
      hard ? st::mpc::BenchmarkProblemOptions::hard() : st::mpc::BenchmarkProblemOptions::easy();
  o.horizon = horizon;
  o.halfspaces_per_step = halfspaces;
  o.cycles = st::bench::workload(o.cycles, 25);  // smoke run (support/smoke.hpp): 25 cycles
  cache.push_back({horizon, halfspaces, hard, std::make_unique<Sequence>(make_sequence(o))});
  return *cache.back().seq;
}

/// "Only f changes": cycle 0's constraints with the linear term of every cycle (its operator command).
const Sequence& only_f_changes(bool hard) {
  static std::unique_ptr<Sequence> seqs[2];
  auto& s = seqs[hard ? 1 : 0];
  if (!s) {
    const Sequence& base = cached(50, hard ? 10 : 4, hard);
    s = std::make_unique<Sequence>(base);
    for (std::size_t i = 1; i < s->problems.size(); ++i) {
      const st::VecX f = base.problems[i].f;
      s->problems[i] = base.problems[0];
      s->problems[i].f = f;
    }
  }
  return *s;
}

double thread_cpu_us() noexcept {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return 1e6 * static_cast<double>(t.tv_sec) + 1e-3 * static_cast<double>(t.tv_nsec);
}

struct Stats {
  st::bench::IterationPercentiles wall;
  std::vector<double> cpu_us;
  double iterations_sum = 0.0, iterations_max = 0.0, active_sum = 0.0, violation_max = 0.0;
  int failures = 0;
  Stats() { cpu_us.reserve(std::size_t{1} << 20); }
  void record(double cpu, const qp::Info& info, double viol) {
    if (cpu_us.size() < cpu_us.capacity()) cpu_us.push_back(cpu);
    iterations_sum += info.iterations;
    iterations_max = std::max(iterations_max, static_cast<double>(info.iterations));
    active_sum += info.active_constraints;
    if (info.status == qp::Status::solved) {
      violation_max = std::max(violation_max, viol);
    } else {
      ++failures;
    }
  }
  void report(benchmark::State& state) {
    wall.report(state);
    std::sort(cpu_us.begin(), cpu_us.end());
    const auto at = [&](double q) {
      return cpu_us[static_cast<std::size_t>(q * static_cast<double>(cpu_us.size() - 1))];
    };
    const double count = static_cast<double>(cpu_us.size());
    state.counters["cpu_p50_us"] = at(0.5);
    state.counters["cpu_p99_us"] = at(0.99);
    state.counters["iterations_mean"] = iterations_sum / count;
    state.counters["iterations_max"] = iterations_max;
    state.counters["active_mean"] = active_sum / count;
    state.counters["violation_max"] = violation_max;
    state.counters["failures"] = failures;
  }
};

enum class Path { chain, dense };

qp::Settings one_row() {
  qp::Settings s;
  s.batch_violated_bounds = false;
  return s;
}
qp::Settings no_axis_kernels() {
  qp::Settings s;
  s.chain_axis_kernels = false;
  return s;
}

void run(benchmark::State& state, const Sequence& seq, Path path, qp::WarmStart warm,
         const qp::Settings& settings = {}) {
  Stats stats;
  const int n = 3 * seq.horizon;
  std::vector<qp::DenseProblem> dense;
  if (path == Path::dense) {
    dense.reserve(seq.problems.size());
    for (const auto& p : seq.problems) dense.push_back(qp::to_dense(p));
  }
  qp::LtiChainSolver chain(seq.horizon, 3, 6, seq.rows_capacity, settings);
  qp::DenseSolver dense_solver(n, 0, seq.rows_capacity, settings);
  for (auto _ : state) {
    for (std::size_t i = 0; i < seq.problems.size(); ++i) {
      const qp::WarmStart w = i == 0 ? qp::WarmStart::cold : warm;
      qp::Status status = qp::Status::not_solved;
      const double c0 = thread_cpu_us();
      stats.wall.time([&] {
        if (path == Path::chain) {
          status = chain.solve(seq.problems[i], w);
        } else {
          status = dense_solver.solve(dense[i], w);
        }
      });
      const double c1 = thread_cpu_us();
      benchmark::DoNotOptimize(status);
      const qp::Info& info = path == Path::chain ? chain.info() : dense_solver.info();
      const double viol = violation(seq.problems[i], path == Path::chain ? chain.x() : dense_solver.x());
      stats.record(c1 - c0, info, viol);
    }
  }
  stats.report(state);
}

void BM_Easy_Chain_Cold(benchmark::State& s) {
  run(s, cached(50, 4, false), Path::chain, qp::WarmStart::cold);
}
void BM_Easy_Chain_Warm(benchmark::State& s) {
  run(s, cached(50, 4, false), Path::chain, qp::WarmStart::keep_working_set);
}
void BM_Easy_Dense_Cold(benchmark::State& s) {
  run(s, cached(50, 4, false), Path::dense, qp::WarmStart::cold);
}
void BM_Easy_Dense_Warm(benchmark::State& s) {
  run(s, cached(50, 4, false), Path::dense, qp::WarmStart::keep_working_set);
}
void BM_Hard_Chain_Cold(benchmark::State& s) {
  run(s, cached(50, 10, true), Path::chain, qp::WarmStart::cold);
}
void BM_Hard_Chain_Warm(benchmark::State& s) {
  run(s, cached(50, 10, true), Path::chain, qp::WarmStart::keep_working_set);
}
void BM_Hard_Dense_Cold(benchmark::State& s) {
  run(s, cached(50, 10, true), Path::dense, qp::WarmStart::cold);
}
void BM_Hard_Dense_Warm(benchmark::State& s) {
  run(s, cached(50, 10, true), Path::dense, qp::WarmStart::keep_working_set);
}
// One row added per iteration (batch_violated_bounds = false, the previous method), for the comparison
// on the same binary.
void BM_Easy_Chain_Cold_OneRow(benchmark::State& s) {
  run(s, cached(50, 4, false), Path::chain, qp::WarmStart::cold, one_row());
}
void BM_Easy_Chain_Warm_OneRow(benchmark::State& s) {
  run(s, cached(50, 4, false), Path::chain, qp::WarmStart::keep_working_set, one_row());
}
void BM_Easy_Dense_Cold_OneRow(benchmark::State& s) {
  run(s, cached(50, 4, false), Path::dense, qp::WarmStart::cold, one_row());
}
void BM_Easy_Dense_Warm_OneRow(benchmark::State& s) {
  run(s, cached(50, 4, false), Path::dense, qp::WarmStart::keep_working_set, one_row());
}
void BM_Hard_Chain_Cold_OneRow(benchmark::State& s) {
  run(s, cached(50, 10, true), Path::chain, qp::WarmStart::cold, one_row());
}
void BM_Hard_Chain_Warm_OneRow(benchmark::State& s) {
  run(s, cached(50, 10, true), Path::chain, qp::WarmStart::keep_working_set, one_row());
}
void BM_Hard_Dense_Cold_OneRow(benchmark::State& s) {
  run(s, cached(50, 10, true), Path::dense, qp::WarmStart::cold, one_row());
}
void BM_Hard_Dense_Warm_OneRow(benchmark::State& s) {
  run(s, cached(50, 10, true), Path::dense, qp::WarmStart::keep_working_set, one_row());
}
// Settings::chain_axis_kernels = false: the dense 6×6 / 6×3 products in every chain pass (the chain
// path before the per-axis kernels), for the comparison on the same binary.
void BM_Easy_Chain_Cold_NoAxes(benchmark::State& s) {
  run(s, cached(50, 4, false), Path::chain, qp::WarmStart::cold, no_axis_kernels());
}
void BM_Easy_Chain_Warm_NoAxes(benchmark::State& s) {
  run(s, cached(50, 4, false), Path::chain, qp::WarmStart::keep_working_set, no_axis_kernels());
}
void BM_Hard_Chain_Cold_NoAxes(benchmark::State& s) {
  run(s, cached(50, 10, true), Path::chain, qp::WarmStart::cold, no_axis_kernels());
}
void BM_Hard_Chain_Warm_NoAxes(benchmark::State& s) {
  run(s, cached(50, 10, true), Path::chain, qp::WarmStart::keep_working_set, no_axis_kernels());
}
void BM_Easy_OnlyF_Chain_Keep(benchmark::State& s) {
  run(s, only_f_changes(false), Path::chain, qp::WarmStart::keep);
}
void BM_Easy_OnlyF_Chain_Cold(benchmark::State& s) {
  run(s, only_f_changes(false), Path::chain, qp::WarmStart::cold);
}
void BM_Hard_OnlyF_Chain_Keep(benchmark::State& s) {
  run(s, only_f_changes(true), Path::chain, qp::WarmStart::keep);
}
void BM_Hard_OnlyF_Chain_Cold(benchmark::State& s) {
  run(s, only_f_changes(true), Path::chain, qp::WarmStart::cold);
}
void BM_Hard_OnlyF_Dense_Keep(benchmark::State& s) {
  run(s, only_f_changes(true), Path::dense, qp::WarmStart::keep);
}

// For instruction counts (independent of machine load):
//   valgrind --tool=callgrind --toggle-collect='*solve_pass*' bench_qp_mpc
//     --benchmark_filter=BM_Pass_Hard_Warm
// counts one pass = the 1000 solves only (the sequence is generated before, outside solve_pass).
[[gnu::noinline]] int solve_pass(qp::LtiChainSolver& solver, const Sequence& seq, qp::WarmStart warm) {
  int iterations = 0;
  for (std::size_t i = 0; i < seq.problems.size(); ++i) {
    (void)solver.solve(seq.problems[i], i == 0 ? qp::WarmStart::cold : warm);
    iterations += solver.info().iterations;
  }
  return iterations;
}
void pass(benchmark::State& state, const Sequence& seq, qp::WarmStart warm) {
  qp::LtiChainSolver chain(seq.horizon, 3, 6, seq.rows_capacity);
  for (auto _ : state) benchmark::DoNotOptimize(solve_pass(chain, seq, warm));
}
void BM_Pass_Easy_Cold(benchmark::State& s) { pass(s, cached(50, 4, false), qp::WarmStart::cold); }
void BM_Pass_Easy_Warm(benchmark::State& s) {
  pass(s, cached(50, 4, false), qp::WarmStart::keep_working_set);
}
void BM_Pass_Hard_Cold(benchmark::State& s) { pass(s, cached(50, 10, true), qp::WarmStart::cold); }
void BM_Pass_Hard_Warm(benchmark::State& s) {
  pass(s, cached(50, 10, true), qp::WarmStart::keep_working_set);
}

// Growth: args = {N, half-spaces per step}; easy case (R = I, no terminal constraint).
void BM_Growth_Easy_Chain_Cold(benchmark::State& s) {
  run(s, cached(static_cast<int>(s.range(0)), static_cast<int>(s.range(1)), false), Path::chain,
      qp::WarmStart::cold);
}
void BM_Growth_Easy_Chain_Warm(benchmark::State& s) {
  run(s, cached(static_cast<int>(s.range(0)), static_cast<int>(s.range(1)), false), Path::chain,
      qp::WarmStart::keep_working_set);
}
// Growth of the hard case (v[N] = 0 needs N·Ts ≥ 1.03 s, so N ≥ 31).
void BM_Growth_Hard_Chain_Cold(benchmark::State& s) {
  run(s, cached(static_cast<int>(s.range(0)), static_cast<int>(s.range(1)), true), Path::chain,
      qp::WarmStart::cold);
}

void growth_args(benchmark::internal::Benchmark* b) {
  for (int N : {20, 50, 100}) b->Args({N, 4});
  for (int M : {2, 10, 20}) b->Args({50, M});
}
void growth_args_hard(benchmark::internal::Benchmark* b) {
  for (int N : {50, 100}) b->Args({N, 10});
  for (int M : {2, 4, 20}) b->Args({50, M});
}

}  // namespace

BENCHMARK(BM_Easy_Chain_Cold)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Easy_Chain_Warm)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Easy_Dense_Cold)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Easy_Dense_Warm)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Hard_Chain_Cold)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Hard_Chain_Warm)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Hard_Dense_Cold)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Hard_Dense_Warm)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Easy_Chain_Cold_OneRow)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Easy_Chain_Warm_OneRow)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Easy_Dense_Cold_OneRow)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Easy_Dense_Warm_OneRow)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Hard_Chain_Cold_OneRow)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Hard_Chain_Warm_OneRow)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Hard_Dense_Cold_OneRow)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Hard_Dense_Warm_OneRow)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Easy_Chain_Cold_NoAxes)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Easy_Chain_Warm_NoAxes)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Hard_Chain_Cold_NoAxes)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Hard_Chain_Warm_NoAxes)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Easy_OnlyF_Chain_Cold)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Easy_OnlyF_Chain_Keep)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Hard_OnlyF_Chain_Cold)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Hard_OnlyF_Chain_Keep)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Hard_OnlyF_Dense_Keep)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Pass_Easy_Cold)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Pass_Easy_Warm)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Pass_Hard_Cold)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Pass_Hard_Warm)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Growth_Easy_Chain_Cold)->Apply(growth_args)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Growth_Easy_Chain_Warm)->Apply(growth_args)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Growth_Hard_Chain_Cold)->Apply(growth_args_hard)->Unit(benchmark::kMillisecond);
