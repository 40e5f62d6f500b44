// DenseSolver against DAQP (github.com/darnstrom/daqp, built outside this repository) on the same
// problems in the same run: the comparison set of support/dense_suite.hpp. Built only with
// -DSAFETELEOP_BENCH_DAQP=ON and an installed DAQP (find_package(daqp), e.g.
// -Ddaqp_DIR=<prefix>/cmake); nothing of DAQP is part of this project.
//
// Per problem, the two solvers run back to back (ours, then DAQP), each timed around its own calls:
// ours `solve(problem, warm, changes)`, DAQP `daqp_update_ldp(mask) + daqp_solve` on a workspace set
// up once outside the timed region (DAQP's own update/solve split). Cold: DAQP's working set is
// cleared (daqp_deactivate_constraints + reset, outside the timed region) and no senses are passed.
// Warm: the previous solve's senses (its active set) are passed with DAQP_UPDATE_sense, so DAQP
// re-activates and refactorises them for the new M (updating M alone resets DAQP's factorisation).
// Matching contracts: DenseChanges::all ↔ mask Rinv|M|v|d (H, A, f, bounds new), no_hessian ↔ M|v|d,
// vectors ↔ v|d, each with DAQP_UPDATE_unconstrained. Counters: ours_* and daqp_* (p50_us, p99_us, cpu_*,
// iterations_mean, kkt_max with our kkt_residuals on both answers, solved, other_status) and x_diff_max (max
// |x_ours − x_daqp| / (1 + ‖x‖∞) over problems both solved).

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdint>
#include <vector>

extern "C" {
#include "daqp/api.h"
#include "daqp/utils.h"
}

#include "safeteleop/core/clock.hpp"
#include "safeteleop/qp/dense_solver.hpp"
#include "safeteleop/qp/kkt.hpp"
#include "support/dense_suite.hpp"

namespace {

namespace st = safeteleop;
namespace qp = safeteleop::qp;
using st::bench::RandomKind;
using st::bench::SolveSamples;

// A DenseProblem in DAQP's layout: rows = [bounds (ms = n if any); A; A_eq], A row-major.
struct DaqpData {
  std::vector<double> H, f, A, bu, bl;
  int n = 0, m = 0, ms = 0, me = 0, mg = 0;
  explicit DaqpData(const qp::DenseProblem& p) {
    n = static_cast<int>(p.H.rows());
    mg = static_cast<int>(p.A.rows());
    me = static_cast<int>(p.A_eq.rows());
    ms = p.lb.size() > 0 ? n : 0;
    m = ms + mg + me;
    H.assign(p.H.data(), p.H.data() + static_cast<std::size_t>(n) * n);
    f.assign(p.f.data(), p.f.data() + n);
    A.resize(static_cast<std::size_t>(mg + me) * n);
    for (int i = 0; i < mg; ++i)
      for (int j = 0; j < n; ++j) A[static_cast<std::size_t>(i) * n + j] = p.A(i, j);
    for (int i = 0; i < me; ++i)
      for (int j = 0; j < n; ++j) A[static_cast<std::size_t>(mg + i) * n + j] = p.A_eq(i, j);
    bu.resize(m);
    bl.resize(m);
    for (int i = 0; i < ms; ++i) {
      bu[i] = p.ub[i];
      bl[i] = p.lb[i];
    }
    for (int i = 0; i < mg; ++i) {
      bu[ms + i] = std::min(p.u[i], qp::kInfinity);
      bl[ms + i] = std::max(p.l[i], -qp::kInfinity);
    }
    for (int i = 0; i < me; ++i) bu[ms + mg + i] = bl[ms + mg + i] = p.b_eq[i];
  }
};

class Daqp {
 public:
  Daqp() {
    daqp_default_settings(&settings_);
    settings_.primal_tol = 1e-10;  // ours: primal_tolerance 1e-10
  }
  ~Daqp() { release(); }
  Daqp(const Daqp&) = delete;
  Daqp& operator=(const Daqp&) = delete;

  /// (Re)creates the workspace when the shape changes (outside any timed region).
  void prepare(DaqpData& d) {
    if (ready_ && d.n == n_ && d.m == m_ && d.ms == ms_) return;
    release();
    point(d);
    work_ = DAQPWorkspace{};
    work_.settings = &settings_;
    if (setup_daqp(&qp_, &work_, nullptr) < 0) return;
    ready_ = true;
    n_ = d.n;
    m_ = d.m;
    ms_ = d.ms;
    x_.assign(n_, 0.0);
    lam_.assign(m_, 0.0);
    sense_.assign(m_, 0);
  }
  void clear_working_set() {
    daqp_deactivate_constraints(&work_);
    reset_daqp_workspace(&work_);
  }
  /// The timed part: update + solve. Returns DAQP's exit flag. `warm`: the previous solve's active set
  /// is handed back as the constraint senses (DAQP refactorises it for the new M); cold: no senses.
  int update_and_solve(DaqpData& d, int mask, bool warm) {
    point(d);
    qp_.sense = warm ? sense_.data() : nullptr;
    const int e = daqp_update_ldp(mask | DAQP_UPDATE_sense, &work_, &qp_);
    if (e < 0) return e;
    res_.x = x_.data();
    res_.lam = lam_.data();
    daqp_solve(&res_, &work_);
    return res_.exitflag;
  }
  /// Keeps the active set of the last solve for the next warm start (not timed).
  void save_senses() {
    for (int i = 0; i < m_; ++i) sense_[i] = work_.sense[i];
  }
  int iterations() const { return res_.iter; }
  const std::vector<double>& x() const { return x_; }
  const std::vector<double>& lam() const { return lam_; }
  bool ready() const { return ready_; }

 private:
  void point(DaqpData& d) {
    qp_ = DAQPProblem{};
    qp_.n = d.n;
    qp_.m = d.m;
    qp_.ms = d.ms;
    qp_.H = d.H.data();
    qp_.f = d.f.data();
    qp_.A = d.A.data();
    qp_.bupper = d.bu.data();
    qp_.blower = d.bl.data();
    qp_.sense = nullptr;
    qp_.nh = 0;
    qp_.break_points = nullptr;
    qp_.problem_type = 0;
  }
  void release() {
    if (!ready_) return;
    work_.settings = nullptr;  // ours
    free_daqp_ldp(&work_);
    free_daqp_workspace(&work_);
    ready_ = false;
  }
  DAQPSettings settings_{};
  DAQPProblem qp_{};
  DAQPWorkspace work_{};
  DAQPResult res_{};
  std::vector<double> x_, lam_;
  std::vector<int> sense_;
  int n_ = 0, m_ = 0, ms_ = 0;
  bool ready_ = false;
};

struct Pair {
  SolveSamples ours, daqp;
  double x_diff_max = 0.0;
  void report(benchmark::State& state) const {
    ours.report(state, "ours_");
    daqp.report(state, "daqp_");
    state.counters["x_diff_max"] = x_diff_max;
    state.counters["ratio_p50"] = SolveSamples::pct(daqp.wall_us, 0.5) / SolveSamples::pct(ours.wall_us, 0.5);
  }
};

void record(SolveSamples& s, double wall, double cpu, int iterations) {
  if (s.wall_us.size() < s.wall_us.capacity()) {
    s.wall_us.push_back(wall);
    s.cpu_us.push_back(cpu);
  }
  ++s.solves;
  s.iterations_sum += iterations;
}

/// One problem, both solvers; `check`: KKT of both answers and the x difference (not timed).
void run_pair(Pair& out, const qp::DenseProblem& p, DaqpData& d, qp::DenseSolver& ours, Daqp& daqp,
              qp::WarmStart warm, qp::DenseChanges changes, int mask, bool check) {
  double c0 = st::bench::thread_cpu_us();
  std::int64_t t0 = st::monotonic_ns();
  const qp::Status s = ours.solve(p, warm, changes);
  std::int64_t t1 = st::monotonic_ns();
  double c1 = st::bench::thread_cpu_us();
  record(out.ours, static_cast<double>(t1 - t0) * 1e-3, c1 - c0, ours.info().iterations);

  daqp.prepare(d);
  const bool daqp_warm = warm != qp::WarmStart::cold;
  if (!daqp_warm) daqp.clear_working_set();
  c0 = st::bench::thread_cpu_us();
  t0 = st::monotonic_ns();
  const int e = daqp.update_and_solve(d, mask, daqp_warm);
  t1 = st::monotonic_ns();
  c1 = st::bench::thread_cpu_us();
  record(out.daqp, static_cast<double>(t1 - t0) * 1e-3, c1 - c0, daqp.iterations());
  daqp.save_senses();

  const bool bounds = p.lb.size() > 0;
  if (s == qp::Status::solved) {
    ++out.ours.solved;
    if (check) {
      const qp::KktResiduals r = qp::kkt_residuals(p, ours.x(), ours.y_eq(), ours.y(),
                                                   bounds ? st::VecX(ours.y_bounds()) : st::VecX());
      out.ours.kkt_max = std::max(out.ours.kkt_max, r.max());
    }
  } else if (s == qp::Status::infeasible) {
    if (check &&
        qp::farkas_check(p, ours.farkas_y_eq(), ours.farkas_y(), ours.farkas_y_bounds()).proves_infeasible())
      ++out.ours.infeasible_certified;
  } else {
    ++out.ours.other;
  }
  if (e == DAQP_EXIT_OPTIMAL || e == DAQP_EXIT_SOFT_OPTIMAL) {
    ++out.daqp.solved;
    if (check) {
      const Eigen::Map<const st::VecX> x(daqp.x().data(), d.n);
      const Eigen::Map<const st::VecX> lam(daqp.lam().data(), d.m);
      const st::VecX yb = bounds ? st::VecX(lam.head(d.ms)) : st::VecX();
      const qp::KktResiduals r = qp::kkt_residuals(p, x, st::VecX(lam.segment(d.ms + d.mg, d.me)),
                                                   st::VecX(lam.segment(d.ms, d.mg)), yb);
      out.daqp.kkt_max = std::max(out.daqp.kkt_max, r.max());
      if (s == qp::Status::solved)
        out.x_diff_max = std::max(
            out.x_diff_max, (ours.x() - x).cwiseAbs().maxCoeff() / (1.0 + ours.x().cwiseAbs().maxCoeff()));
    }
  } else if (e == DAQP_EXIT_INFEASIBLE) {
    ++out.daqp.infeasible_certified;  // DAQP's own verdict (no ray to check)
  } else {
    ++out.daqp.other;
  }
}

// DAQP_UPDATE_unconstrained (as daqp_quadprog sets it): DAQP first checks whether −H⁻¹f is feasible and
// then skips forming M.
constexpr int kUnc = DAQP_UPDATE_unconstrained;
constexpr int kFull = DAQP_UPDATE_Rinv | DAQP_UPDATE_M | DAQP_UPDATE_v | DAQP_UPDATE_d | kUnc;
constexpr int kNoHessian = DAQP_UPDATE_M | DAQP_UPDATE_v | DAQP_UPDATE_d | kUnc;
constexpr int kVectors = DAQP_UPDATE_v | DAQP_UPDATE_d | kUnc;

/// The problem, repeated cold. Arg: 0 all / full update, 1 vectors / v|d.
void BM_Peer_QpMpcProblem(benchmark::State& state) {
  const qp::DenseProblem p = st::bench::qp_mpc_custom_problem();
  DaqpData d(p);
  const bool vec = state.range(0) != 0;
  qp::DenseSolver ours(static_cast<int>(p.H.rows()), 0, static_cast<int>(p.A.rows()));
  Daqp daqp;
  Pair out;
  bool first = true;
  for (auto _ : state) {
    run_pair(out, p, d, ours, daqp, qp::WarmStart::cold,
             vec && !first ? qp::DenseChanges::vectors : qp::DenseChanges::all,
             vec && !first ? kVectors : kFull, first);
    first = false;
  }
  out.report(state);
}

/// The benchmark sequences' dense forms. Args: hard, warm, no_hessian.
void BM_Peer_Sequence(benchmark::State& state) {
  static std::vector<qp::DenseProblem> seqs[2];
  const bool hard = state.range(0) != 0;
  if (seqs[hard].empty()) seqs[hard] = st::bench::sequence_dense(hard);
  const auto& seq = seqs[hard];
  std::vector<DaqpData> data;
  data.reserve(seq.size());
  for (const auto& p : seq) data.emplace_back(p);
  const auto warm = state.range(1) != 0 ? qp::WarmStart::keep_working_set : qp::WarmStart::cold;
  const bool no_h = state.range(2) != 0;
  qp::DenseSolver ours(static_cast<int>(seq[0].H.rows()), 0, static_cast<int>(seq[0].A.rows()));
  Daqp daqp;
  Pair out;
  bool first_pass = true;
  for (auto _ : state) {
    for (std::size_t i = 0; i < seq.size(); ++i) {
      const bool first = first_pass && i == 0;
      run_pair(out, seq[i], data[i], ours, daqp, warm,
               no_h && !first ? qp::DenseChanges::no_hessian : qp::DenseChanges::all,
               no_h && !first ? kNoHessian : kFull, first_pass);
    }
    first_pass = false;
  }
  out.report(state);
}

/// Random set: 16 problems per (n, m, kind); one iteration = one pass, cold, everything new each solve.
void BM_Peer_Set(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const int m = static_cast<int>(state.range(1));
  const auto kind = static_cast<RandomKind>(state.range(2));
  const auto problems = st::bench::random_dense_set(n, m, kind, 16);
  std::vector<DaqpData> data;
  for (const auto& p : problems) data.emplace_back(p);
  qp::DenseSolver ours(n, n / 10, m);
  Daqp daqp;
  Pair out;
  bool first_pass = true;
  for (auto _ : state) {
    for (std::size_t k = 0; k < problems.size(); ++k)
      run_pair(out, problems[k], data[k], ours, daqp, qp::WarmStart::cold, qp::DenseChanges::all, kFull,
               first_pass);
    first_pass = false;
  }
  out.report(state);
}

void set_args(benchmark::internal::Benchmark* b) {
  b->ArgNames({"n", "m", "kind"});
  for (const auto& nm : std::vector<std::pair<int, int>>{
           {10, 20}, {10, 40}, {30, 60}, {30, 120}, {100, 200}, {100, 400}, {300, 300}, {300, 1200}})
    for (int kind = 0; kind < 4; ++kind) b->Args({nm.first, nm.second, kind});
}

}  // namespace

BENCHMARK(BM_Peer_QpMpcProblem)->ArgName("vectors")->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Peer_Sequence)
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
BENCHMARK(BM_Peer_Set)->Apply(set_args)->Unit(benchmark::kMillisecond);
