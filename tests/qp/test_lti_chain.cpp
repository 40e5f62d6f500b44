#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>

#include "alloc_counter.hpp"
#include "qp_test_support.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/qp/dense_solver.hpp"
#include "safeteleop/qp/kkt.hpp"
#include "safeteleop/qp/lti_chain_solver.hpp"

namespace safeteleop::qp {
namespace {

using testing::make_infeasible;
using testing::random_chain_qp;
using testing::uniform_int;

void expect_kkt(const KktResiduals& r, int trial) {
  EXPECT_LE(r.primal, 1e-9) << "trial " << trial;
  EXPECT_LE(r.dual, 1e-9) << "trial " << trial;
  EXPECT_LE(r.complementarity, 1e-9) << "trial " << trial;
  EXPECT_LE(r.stationarity, 1e-9) << "trial " << trial;
}

TEST(LtiChainSolver, ThousandMpcQpsSatisfyKktAndMatchDenseSolve) {
  std::mt19937_64 rng(7);
  constexpr int kMaxN = 50;
  LtiChainSolver chain(kMaxN, 3, 6, kMaxN * 13 + 3);
  DenseSolver dense(3 * kMaxN, 0, kMaxN * 13 + 3);
  for (int trial = 0; trial < 1000; ++trial) {
    const int N = uniform_int(rng, 2, trial % 10 == 0 ? kMaxN : 20);
    const int hs = uniform_int(rng, 0, 10);
    const bool terminal = uniform_int(rng, 0, 1) == 1;
    const bool falling = uniform_int(rng, 0, 1) == 1;
    const LtiChainProblem p = random_chain_qp(rng, N, hs, terminal, falling);
    ASSERT_EQ(chain.solve(p), Status::solved) << "trial " << trial;
    const DenseProblem d = to_dense(p);
    const VecX x = chain.x();
    expect_kkt(kkt_residuals(d, x, VecX(), chain.y(), chain.y_bounds()), trial);
    ASSERT_EQ(dense.solve(d), Status::solved) << "trial " << trial;
    EXPECT_LE((dense.x() - x).cwiseAbs().maxCoeff(), 1e-7 * (1.0 + x.cwiseAbs().maxCoeff()))
        << "trial " << trial;
    EXPECT_NEAR(dense.info().objective, chain.info().objective,
                1e-9 * (1.0 + std::abs(dense.info().objective)));
  }
}

TEST(LtiChainSolver, DynamicSizePathAgreesWithDense) {
  // ny = 2, nw = 1 (scalar double integrator) uses the dynamic-size oracle.
  std::mt19937_64 rng(11);
  LtiChainSolver chain(30, 1, 2, 60);
  DenseSolver dense(30, 0, 60);
  for (int trial = 0; trial < 200; ++trial) {
    LtiChainProblem p;
    const int N = uniform_int(rng, 1, 30);
    p.horizon = N;
    p.nw = 1;
    p.ny = 2;
    p.Phi = MatX::Identity(2, 2);
    p.Phi(0, 1) = 0.1;
    p.Gamma = MatX(2, 1);
    p.Gamma << 0.005, 0.1;
    p.y0 = VecX::Zero(2);
    p.y0 << testing::uniform(rng, -1, 1), testing::uniform(rng, -0.5, 0.5);
    p.h = VecX::Constant(N, 1.0) + VecX::LinSpaced(N, 0.0, 3.0);
    p.f = 4.0 * testing::random_matrix(rng, N, 1);
    p.wl = VecX::Constant(N, -2.0);
    p.wu = VecX::Constant(N, 2.0);
    p.rows = 2 * N;
    p.C = MatX::Zero(60, 2);
    p.l = VecX::Zero(60);
    p.u = VecX::Zero(60);
    p.stage = Eigen::VectorXi::Zero(60);
    for (int s = 1; s <= N; ++s) {
      p.C(2 * s - 2, 1) = 1.0;  // |v| ≤ 1
      p.l[2 * s - 2] = -1.0;
      p.u[2 * s - 2] = 1.0;
      p.C(2 * s - 1, 0) = 1.0;  // p ≤ p0 + 0.2 (reachable: braking keeps it)
      p.l[2 * s - 1] = -kInfinity;
      p.u[2 * s - 1] = std::abs(p.y0[0]) + 2.0;
      p.stage[2 * s - 2] = p.stage[2 * s - 1] = s;
    }
    const Status s = chain.solve(p);
    const DenseProblem d = to_dense(p);
    const Status sd = dense.solve(d);
    ASSERT_EQ(s, sd) << "trial " << trial;
    if (s != Status::solved) continue;
    expect_kkt(kkt_residuals(d, VecX(chain.x()), VecX(), chain.y(), chain.y_bounds()), trial);
    EXPECT_LE((dense.x() - chain.x()).cwiseAbs().maxCoeff(), 1e-8) << "trial " << trial;
  }
}

TEST(LtiChainSolver, WarmStartEqualsColdOnClosedLoopSequence) {
  // The warm-start contract's sequence: same rows, the operator command (f) and the half-space
  // offsets (never below the first cycle's, so every cycle stays feasible) change; warm (keep) and cold must
  // agree every cycle (same status, same optimum, or both infeasible with verified rays).
  std::mt19937_64 rng(3);
  const int N = 50;
  LtiChainProblem p = random_chain_qp(rng, N, 10, true, true);
  const VecX u0 = p.u;
  LtiChainSolver warm(N, 3, 6, p.rows), cold(N, 3, 6, p.rows);
  int warm_its = 0, cold_its = 0, solved = 0;
  for (int cycle = 0; cycle < 200; ++cycle) {
    const Status sc = cold.solve(p, WarmStart::cold);
    const Status sw = warm.solve(p, cycle == 0 ? WarmStart::cold : WarmStart::keep);
    ASSERT_EQ(sc, sw) << cycle;
    const DenseProblem d = to_dense(p);
    if (sc == Status::solved) {
      ++solved;
      EXPECT_LE((warm.x() - cold.x()).cwiseAbs().maxCoeff(), 1e-8) << cycle;
      expect_kkt(kkt_residuals(d, VecX(warm.x()), VecX(), warm.y(), warm.y_bounds()), cycle);
      warm_its += warm.info().iterations;
      cold_its += cold.info().iterations;
    } else {
      ASSERT_EQ(sc, Status::infeasible);
      EXPECT_TRUE(farkas_check(d, VecX(), warm.farkas_y(), warm.farkas_y_bounds()).proves_infeasible())
          << cycle;
    }
    for (int k = 0; k < 3 * N; ++k) p.f[k] += 0.3 * p.h[k] * testing::uniform(rng, -1, 1);
    for (int i = 0; i < p.rows; ++i)
      if (p.u[i] < kInfinity && p.l[i] <= -kInfinity)
        p.u[i] = std::max(u0[i], p.u[i] + testing::uniform(rng, -0.02, 0.02));
  }
  EXPECT_EQ(solved, 200);
  EXPECT_LT(warm_its, cold_its);
}

TEST(LtiChainSolver, KeepWorkingSetWithChangedRowsEqualsCold) {
  std::mt19937_64 rng(5);
  const int N = 30;
  LtiChainProblem p = random_chain_qp(rng, N, 6, true, false);
  LtiChainSolver warm(N, 3, 6, p.rows), cold(N, 3, 6, p.rows);
  for (int cycle = 0; cycle < 100; ++cycle) {
    LtiChainProblem q = random_chain_qp(rng, N, 6, true, false);  // new rows every cycle
    ASSERT_EQ(cold.solve(q), Status::solved);
    ASSERT_EQ(warm.solve(q, WarmStart::keep_working_set), Status::solved);
    EXPECT_LE((warm.x() - cold.x()).cwiseAbs().maxCoeff(), 1e-8) << cycle;
  }
}

// WarmStart::keep on a first solve, or after the horizon / row count changed, has no previous matrices
// to keep: the solver copies them and starts cold, giving the cold answer (it used to solve with the
// uninitialised / previous shape's constraint matrix).
TEST(LtiChainSolver, KeepOnAFirstSolveOrAfterAShapeChangeEqualsCold) {
  std::mt19937_64 rng(9);
  constexpr int kMaxN = 40;
  LtiChainSolver keep(kMaxN, 3, 6, kMaxN * 13 + 3), cold(kMaxN, 3, 6, kMaxN * 13 + 3);
  for (int trial = 0; trial < 50; ++trial) {
    const int N = uniform_int(rng, 5, kMaxN);
    const LtiChainProblem p = random_chain_qp(rng, N, uniform_int(rng, 1, 8), trial % 2 == 0, false);
    ASSERT_EQ(cold.solve(p), Status::solved) << trial;
    ASSERT_EQ(keep.solve(p, WarmStart::keep), Status::solved) << trial;
    EXPECT_LE((keep.x() - cold.x()).cwiseAbs().maxCoeff(), 1e-8 * (1.0 + cold.x().cwiseAbs().maxCoeff()))
        << "trial " << trial << " N " << N;
  }
}

// keep_working_set keeps the factorisation of working rows equal to the previous solve's: changing
// only h (the metric), only some rows, or Φ must still give the cold answer.
TEST(LtiChainSolver, KeepWorkingSetAfterMetricOrRowChangesEqualsCold) {
  std::mt19937_64 rng(17);
  const int N = 40;
  LtiChainProblem p = random_chain_qp(rng, N, 6, true, true);
  LtiChainSolver warm(N, 3, 6, p.rows), cold(N, 3, 6, p.rows);
  ASSERT_EQ(warm.solve(p), Status::solved);
  for (int cycle = 0; cycle < 120; ++cycle) {
    const int kind = cycle % 4;
    if (kind == 0) {  // metric: h scaled on a few stages
      for (int k = 0; k < 3 * N; k += 7) p.h[k] *= testing::uniform(rng, 0.5, 2.0);
    } else if (kind == 1) {  // a few rows replaced by rows of another random problem
      const LtiChainProblem q = random_chain_qp(rng, N, 6, true, true);
      for (int i = 0; i < p.rows; i += 5) {
        p.C.row(i) = q.C.row(i);
        p.u[i] = q.u[i];
        p.l[i] = q.l[i];
      }
    } else if (kind == 2) {  // dynamics: a different sample time
      const double ts = testing::uniform(rng, 0.025, 0.035);
      p.Phi.block(0, 3, 3, 3) = ts * Eigen::Matrix3d::Identity();
      p.Gamma.topRows(3) = 0.5 * ts * ts * Eigen::Matrix3d::Identity();
      p.Gamma.bottomRows(3) = ts * Eigen::Matrix3d::Identity();
    } else {  // only the linear term
      for (int k = 0; k < 3 * N; ++k) p.f[k] += 0.2 * p.h[k] * testing::uniform(rng, -1, 1);
    }
    const Status sc = cold.solve(p, WarmStart::cold);
    const Status sw = warm.solve(p, WarmStart::keep_working_set);
    ASSERT_EQ(sc, sw) << cycle;
    if (sc == Status::infeasible) {  // both rays verified (the warm one starts from the kept working set)
      const DenseProblem d = to_dense(p);
      EXPECT_TRUE(farkas_check(d, VecX(), cold.farkas_y(), cold.farkas_y_bounds()).proves_infeasible())
          << cycle;
      EXPECT_TRUE(farkas_check(d, VecX(), warm.farkas_y(), warm.farkas_y_bounds()).proves_infeasible())
          << cycle;
    }
    if (sc != Status::solved) continue;
    EXPECT_LE((warm.x() - cold.x()).cwiseAbs().maxCoeff(), 1e-8 * (1.0 + cold.x().cwiseAbs().maxCoeff()))
        << cycle << " kind " << kind;
    expect_kkt(kkt_residuals(to_dense(p), VecX(warm.x()), VecX(), warm.y(), warm.y_bounds()), cycle);
  }
}

TEST(LtiChainSolver, InfeasibleChainGivesVerifiedFarkasRay) {
  std::mt19937_64 rng(9);
  int infeasible = 0;
  double worst_residual = 0.0;
  LtiChainSolver solver(40, 3, 6, 40 * 5 + 4);
  for (int trial = 0; trial < 200; ++trial) {
    const int N = uniform_int(rng, 2, 40);
    LtiChainProblem p = random_chain_qp(rng, N, 2, true, false);
    make_infeasible(p);  // a position at stage N beyond what the input box can reach
    ASSERT_EQ(solver.solve(p), Status::infeasible) << trial;
    const FarkasCheck c = farkas_check(to_dense(p), VecX(), solver.farkas_y(), solver.farkas_y_bounds());
    // Default tolerance 1e-9. (One trial in 200, N = 40, ends on a nearly dependent row whose null
    // direction alone has residual 2.6e-9; the solver folds that residual into the bound multipliers,
    // see docs/qp.md, "Infeasibility".)
    EXPECT_TRUE(c.proves_infeasible()) << trial << " residual " << c.residual << " support " << c.support;
    worst_residual = std::max(worst_residual, c.residual);
    ++infeasible;
  }
  EXPECT_EQ(infeasible, 200);
  std::printf("worst Farkas residual over 200 infeasible chain QPs: %.3g\n", worst_residual);
}

TEST(LtiChainSolver, SolveAllocatesNothing) {
  std::mt19937_64 rng(1);
  const LtiChainProblem p = random_chain_qp(rng, 50, 10, true, true);
  LtiChainSolver solver(50, 3, 6, p.rows);
  ASSERT_EQ(solver.solve(p), Status::solved);  // first call outside: nothing lazily allocated
  safeteleop::testing::AllocationScope scope;
  const Status cold = solver.solve(p, WarmStart::cold);
  const Status warm = solver.solve(p, WarmStart::keep);
  const Status ws = solver.solve(p, WarmStart::keep_working_set);
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_EQ(cold, Status::solved);
  EXPECT_EQ(warm, Status::solved);
  EXPECT_EQ(ws, Status::solved);
}

TEST(LtiChainSolver, InvalidInputIsRejectedWithStatus) {
  std::mt19937_64 rng(2);
  LtiChainProblem p = random_chain_qp(rng, 10, 2, false, false);
  LtiChainSolver solver(10, 3, 6, p.rows);
  LtiChainProblem q = p;
  q.h[4] = 0.0;
  EXPECT_EQ(solver.solve(q), Status::invalid_input);
  q = p;
  q.stage[0] = 11;
  EXPECT_EQ(solver.solve(q), Status::invalid_input);
  q = p;
  q.l[0] = 5.0;
  q.u[0] = 4.0;
  EXPECT_EQ(solver.solve(q), Status::invalid_input);
  q = p;
  q.y0[2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(solver.solve(q), Status::invalid_input);
  q = random_chain_qp(rng, 11, 2, false, false);
  EXPECT_EQ(solver.solve(q), Status::invalid_input);  // horizon beyond capacity
  EXPECT_EQ(solver.solve(p), Status::solved);
  EXPECT_THROW((void)LtiChainSolver(0, 3, 6, 1), safeteleop::InvalidArgument);
  EXPECT_THROW((void)LtiChainSolver(10, 3, 6, -1), safeteleop::InvalidArgument);
}

}  // namespace
}  // namespace safeteleop::qp
