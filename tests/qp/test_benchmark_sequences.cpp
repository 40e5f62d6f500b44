// The solver on the closed-loop benchmark sequences (mpc/benchmark_problem.hpp): every cycle
// of the easy and hard cases, cold and warm (keep_working_set: the half-spaces change every cycle),
// with KKT certificates from the solver-independent kkt_residuals on the dense form (to_dense), and
// warm starts from a naively time-shifted working set.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <vector>

#include "safeteleop/mpc/benchmark_problem.hpp"
#include "safeteleop/qp/dense_solver.hpp"
#include "safeteleop/qp/kkt.hpp"
#include "safeteleop/qp/lti_chain_solver.hpp"

namespace safeteleop::qp {
namespace {

// The sequence of bench_qp_mpc. Also checks, solver-independently, the generator's claims: every
// 4th cycle's reference plan is a feasible point (primal residual on the dense form), and the
// vehicle is never inside an obstacle.
std::vector<LtiChainProblem> closed_loop(const mpc::BenchmarkProblemOptions& o) {
  mpc::BenchmarkSequence seq(o);
  LtiChainSolver solver(o.horizon, 3, 6, static_cast<int>(seq.chain().C.rows()));
  std::vector<LtiChainProblem> out;
  while (!seq.done()) {
    out.push_back(seq.chain());
    if (seq.cycle() % 4 == 0) {
      const DenseProblem d = to_dense(seq.chain());
      VecX ref(3 * o.horizon);
      for (int k = 0; k < o.horizon; ++k) ref.segment<3>(3 * k) = seq.reference_plan().col(k);
      const VecX zeros_rows = VecX::Zero(d.A.rows());
      const VecX zeros_n = VecX::Zero(ref.size());
      EXPECT_LE(kkt_residuals(d, ref, VecX(), zeros_rows, zeros_n).primal, 1e-9)
          << "reference plan infeasible, cycle " << seq.cycle();
    }
    for (const mpc::BoxObstacle& b : seq.obstacles()) {
      const Vec3& p = seq.state().p_W;
      EXPECT_FALSE((p.array() > b.lower.array()).all() && (p.array() < b.upper.array()).all())
          << "vehicle inside an obstacle, cycle " << seq.cycle();
    }
    if (solver.solve(seq.chain()) != Status::solved) {
      ADD_FAILURE() << "cycle " << seq.cycle() << " not solved";
      seq.advance();
      continue;
    }
    seq.advance_with_plan(solver.x());
  }
  return out;
}

void expect_kkt(const LtiChainProblem& p, const LtiChainSolver& s, int cycle, const char* what) {
  const KktResiduals r = kkt_residuals(to_dense(p), VecX(s.x()), VecX(), VecX(s.y()), VecX(s.y_bounds()));
  EXPECT_LE(r.primal, 1e-9) << what << " cycle " << cycle;
  EXPECT_LE(r.dual, 1e-9) << what << " cycle " << cycle;
  EXPECT_LE(r.complementarity, 1e-9) << what << " cycle " << cycle;
  EXPECT_LE(r.stationarity, 1e-9) << what << " cycle " << cycle;
}

// Every cycle of both 1000-cycle sequences: cold and warm solved, same optimum; KKT of both checked
// on every 4th cycle (the dense form costs far more than the solves). The hard case must have about
// 60 active constraints (median ≥ 45), the easy case few.
TEST(BenchmarkSequences, WarmEqualsColdOnEveryCycleWithKktOnEveryFourth) {
  for (const bool hard : {false, true}) {
    const mpc::BenchmarkProblemOptions o =
        hard ? mpc::BenchmarkProblemOptions::hard() : mpc::BenchmarkProblemOptions::easy();
    const std::vector<LtiChainProblem> seq = closed_loop(o);
    ASSERT_EQ(seq.size(), 1000u);
    const int rows = static_cast<int>(seq[0].C.rows());
    LtiChainSolver cold(o.horizon, 3, 6, rows), warm(o.horizon, 3, 6, rows);
    std::vector<int> active;
    int cold_its = 0, warm_its = 0;
    for (int c = 0; c < static_cast<int>(seq.size()); ++c) {
      const LtiChainProblem& p = seq[static_cast<std::size_t>(c)];
      ASSERT_EQ(cold.solve(p, WarmStart::cold), Status::solved) << c;
      ASSERT_EQ(warm.solve(p, c == 0 ? WarmStart::cold : WarmStart::keep_working_set), Status::solved) << c;
      const double scale = 1.0 + cold.x().cwiseAbs().maxCoeff();
      EXPECT_LE((warm.x() - cold.x()).cwiseAbs().maxCoeff(), 1e-8 * scale) << c;
      EXPECT_NEAR(warm.info().objective, cold.info().objective,
                  1e-9 * (1.0 + std::abs(cold.info().objective)));
      if (c % 4 == 0) {
        expect_kkt(p, cold, c, "cold");
        expect_kkt(p, warm, c, "warm");
      }
      active.push_back(cold.info().active_constraints);
      cold_its += cold.info().iterations;
      warm_its += warm.info().iterations;
    }
    std::sort(active.begin(), active.end());
    const int median = active[active.size() / 2];
    std::printf("%s: active constraints median %d, min %d, max %d; mean iterations cold %.2f, warm %.2f\n",
                hard ? "hard" : "easy", median, active.front(), active.back(), cold_its / 1000.0,
                warm_its / 1000.0);
    if (hard) {
      EXPECT_GE(median, 45);
      EXPECT_LE(median, 75);
    } else {
      EXPECT_LE(median, 10);
    }
    EXPECT_LT(warm_its, cold_its);
  }
}

// A naively time-shifted working set: rows of stage s moved to the indices of stage s + 1 (the last
// stage wraps to the first), so the kept indices W of the previous solve now name the constraints of
// the stage before. Taking that set as the answer would be wrong (checked: its KKT residual is large
// for most cycles); keep_working_set must still return the cold optimum, because a warm start only
// changes the starting point and the method runs to a KKT point.
TEST(BenchmarkSequences, NaivelyShiftedWorkingSetStillGivesTheColdAnswer) {
  const mpc::BenchmarkProblemOptions o = mpc::BenchmarkProblemOptions::hard();
  mpc::BenchmarkProblemOptions shortened = o;
  shortened.cycles = 200;
  const std::vector<LtiChainProblem> seq = closed_loop(shortened);
  const int N = o.horizon;
  const int rows = static_cast<int>(seq[0].C.rows());
  LtiChainSolver cold(N, 3, 6, rows), warm(N, 3, 6, rows);
  int wrong_if_trusted = 0, checked = 0;
  for (std::size_t c = 0; c + 1 < seq.size(); c += 5) {
    const LtiChainProblem& p = seq[c];
    // Shifted copy of the next cycle: permute its rows by one stage block (the per-stage blocks have
    // the same size, 3 + M rows, except the terminal rows at the end which stay in place).
    LtiChainProblem q = seq[c + 1];
    const LtiChainProblem& next = seq[c + 1];
    const int per_stage = 3 + o.halfspaces_per_step;
    const int staged = N * per_stage;
    ASSERT_LE(staged, next.rows);
    for (int i = 0; i < staged; ++i) {
      const int j = (i + per_stage) % staged;  // row i of `next` goes to index j
      q.C.row(j) = next.C.row(i);
      q.l[j] = next.l[i];
      q.u[j] = next.u[i];
      q.stage[j] = next.stage[i];
    }
    ASSERT_EQ(warm.solve(p, WarmStart::cold), Status::solved);
    ASSERT_EQ(warm.solve(q, WarmStart::keep_working_set), Status::solved) << c;
    ASSERT_EQ(cold.solve(q, WarmStart::cold), Status::solved) << c;
    const double scale = 1.0 + cold.x().cwiseAbs().maxCoeff();
    EXPECT_LE((warm.x() - cold.x()).cwiseAbs().maxCoeff(), 1e-8 * scale) << c;
    expect_kkt(q, warm, static_cast<int>(c), "shifted warm");
    // The equality-constrained optimum on the shifted set itself (what trusting it would give): solve
    // q with every row not in the shifted set removed and the set's rows made equalities.
    LtiChainSolver trust(N, 3, 6, rows);
    LtiChainSolver prev(N, 3, 6, rows);
    ASSERT_EQ(prev.solve(p), Status::solved);
    LtiChainProblem eq = q;
    eq.wl.setConstant(-kInfinity);
    eq.wu.setConstant(kInfinity);
    for (int i = 0; i < q.rows; ++i) {
      eq.l[i] = -kInfinity;
      eq.u[i] = kInfinity;
      const double yi = prev.y()[i];
      if (yi > 0.0) eq.l[i] = eq.u[i] = q.u[i];
      if (yi < 0.0) eq.l[i] = eq.u[i] = q.l[i];
    }
    for (int k = 0; k < 3 * N; ++k) {
      const double yb = prev.y_bounds()[k];
      if (yb > 0.0) eq.wl[k] = eq.wu[k] = q.wu[k];
      if (yb < 0.0) eq.wl[k] = eq.wu[k] = q.wl[k];
    }
    if (trust.solve(eq) == Status::solved) {
      const KktResiduals r =
          kkt_residuals(to_dense(q), VecX(trust.x()), VecX(), VecX(trust.y()), VecX(trust.y_bounds()));
      if (r.max() > 1e-6) ++wrong_if_trusted;
    } else {
      ++wrong_if_trusted;  // the shifted set is not even consistent
    }
    ++checked;
  }
  std::printf("shifted working set taken as the answer: wrong in %d of %d cycles\n", wrong_if_trusted,
              checked);
  EXPECT_GT(wrong_if_trusted, checked / 2);
}

}  // namespace
}  // namespace safeteleop::qp
