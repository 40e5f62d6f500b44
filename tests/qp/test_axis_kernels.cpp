// Settings::chain_axis_kernels: LtiChainSolver runs its chain passes per axis when Φ = [I, aI; 0, I] and
// Γ = [bI; cI] (exact comparison). The answer must not depend on it: certificate suites with the kernels
// on and off (KKT on the dense form of to_dense, which simulates the true Φ, Γ; Farkas rays), brute force
// on tiny chains, and dynamics that are almost but not exactly a double integrator (must not be taken
// for one).

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "qp_test_support.hpp"
#include "safeteleop/qp/kkt.hpp"
#include "safeteleop/qp/lti_chain_solver.hpp"

namespace safeteleop::qp {
namespace {

using testing::bounds_as_rows;
using testing::brute_force;
using testing::make_infeasible;
using testing::random_chain_qp;
using testing::uniform;
using testing::uniform_int;

Settings with_axes(bool on, bool batch = true) {
  Settings s;
  s.chain_axis_kernels = on;
  s.batch_violated_bounds = batch;
  return s;
}

double kkt_max(const DenseProblem& d, const LtiChainSolver& s) {
  return kkt_residuals(d, VecX(s.x()), VecX(), VecX(s.y()), VecX(s.y_bounds())).max();
}

bool certified(const DenseProblem& d, const LtiChainSolver& s) {
  return farkas_check(d, VecX(), VecX(s.farkas_y()), VecX(s.farkas_y_bounds())).proves_infeasible();
}

TEST(AxisKernels, OnAndOffGiveTheSameCertifiedAnswers) {
  std::mt19937_64 rng(404);
  constexpr int kMaxN = 50;
  for (const bool batch : {true, false}) {
    LtiChainSolver on(kMaxN, 3, 6, kMaxN * 13 + 4, with_axes(true, batch));
    LtiChainSolver off(kMaxN, 3, 6, kMaxN * 13 + 4, with_axes(false, batch));
    int infeasible = 0;
    for (int trial = 0; trial < 500; ++trial) {
      const int N = uniform_int(rng, 1, trial % 4 == 0 ? kMaxN : 20);
      LtiChainProblem p = random_chain_qp(rng, N, uniform_int(rng, 0, 10), trial % 2 == 0, trial % 3 == 0,
                                          uniform(rng, 0.02, 0.05));
      if (trial % 3 == 1) p.f *= uniform(rng, 1.0, 10.0);  // onto the input box
      const bool make_inf = trial % 5 == 4;
      if (make_inf) make_infeasible(p);
      const DenseProblem d = to_dense(p);
      const Status s_on = on.solve(p), s_off = off.solve(p);
      EXPECT_TRUE(on.info().axis_kernels) << trial;
      EXPECT_FALSE(off.info().axis_kernels) << trial;
      if (make_inf) {
        ASSERT_EQ(s_on, Status::infeasible) << trial << " batch " << batch;
        ASSERT_EQ(s_off, Status::infeasible) << trial << " batch " << batch;
        EXPECT_TRUE(certified(d, on)) << trial << " batch " << batch;
        EXPECT_TRUE(certified(d, off)) << trial << " batch " << batch;
        ++infeasible;
        continue;
      }
      ASSERT_EQ(s_on, Status::solved) << trial << " batch " << batch;
      ASSERT_EQ(s_off, Status::solved) << trial << " batch " << batch;
      EXPECT_LE(kkt_max(d, on), 1e-9) << trial << " batch " << batch;
      EXPECT_LE(kkt_max(d, off), 1e-9) << trial << " batch " << batch;
      EXPECT_LE((on.x() - off.x()).cwiseAbs().maxCoeff(), 1e-8 * (1.0 + off.x().cwiseAbs().maxCoeff()))
          << trial << " batch " << batch;
    }
    EXPECT_EQ(infeasible, 100);
  }
}

TEST(AxisKernels, WarmStartsWithTheKernelsOnEqualColdWithThemOff) {
  std::mt19937_64 rng(505);
  const int N = 40;
  LtiChainProblem p = random_chain_qp(rng, N, 6, true, true);
  LtiChainSolver warm(N, 3, 6, p.rows, with_axes(true)), cold(N, 3, 6, p.rows, with_axes(false));
  for (int cycle = 0; cycle < 200; ++cycle) {
    for (int k = 0; k < 3 * N; ++k) p.f[k] += 0.3 * p.h[k] * uniform(rng, -1, 1);
    if (cycle % 3 == 0) {  // a few rows replaced: some cycles become infeasible
      const LtiChainProblem q = random_chain_qp(rng, N, 6, true, true);
      for (int i = cycle % 7; i < p.rows; i += 7) {
        p.C.row(i) = q.C.row(i);
        p.l[i] = q.l[i];
        p.u[i] = q.u[i];
      }
    }
    const DenseProblem d = to_dense(p);
    const Status sw = warm.solve(p, cycle % 2 == 0 ? WarmStart::keep_working_set : WarmStart::keep);
    const Status sc = cold.solve(p, WarmStart::cold);
    if (cycle % 2 == 1 && cycle % 3 == 0) continue;  // `keep` after changed rows: precondition broken
    ASSERT_EQ(sw, sc) << cycle;
    if (sc == Status::infeasible) {
      EXPECT_TRUE(certified(d, warm)) << cycle;
      EXPECT_TRUE(certified(d, cold)) << cycle;
      continue;
    }
    ASSERT_EQ(sc, Status::solved) << cycle;
    EXPECT_LE(kkt_max(d, warm), 1e-9) << cycle;
    EXPECT_LE((warm.x() - cold.x()).cwiseAbs().maxCoeff(), 1e-8 * (1.0 + cold.x().cwiseAbs().maxCoeff()))
        << cycle;
  }
}

TEST(AxisKernels, AlmostDoubleIntegratorDynamicsUseTheDenseProducts) {
  std::mt19937_64 rng(606);
  LtiChainSolver on(30, 3, 6, 30 * 13 + 4, with_axes(true)), off(30, 3, 6, 30 * 13 + 4, with_axes(false));
  for (int trial = 0; trial < 120; ++trial) {
    LtiChainProblem p =
        random_chain_qp(rng, uniform_int(rng, 2, 30), uniform_int(rng, 0, 6), trial % 2 == 0, trial % 3 == 0);
    switch (trial % 6) {  // one entry off the double-integrator pattern
      case 0:
        p.Phi(0, 4) = 1e-3;
        break;  // cross-axis coupling
      case 1:
        p.Phi(3, 3) = 0.99;
        break;  // damping
      case 2:
        p.Phi(1, 4) *= 1.001;
        break;  // axes with different sample times
      case 3:
        p.Gamma(1, 0) = 1e-4;
        break;  // cross-axis input
      case 4:
        p.Gamma(4, 1) *= 0.999;
        break;  // one axis with a different gain
      default:
        p.Phi(5, 2) = 1e-3;
        break;  // position feeds back into velocity
    }
    const DenseProblem d = to_dense(p);
    const Status s_on = on.solve(p), s_off = off.solve(p);
    EXPECT_FALSE(on.info().axis_kernels) << trial;
    ASSERT_EQ(s_on, s_off) << trial;
    if (s_on != Status::solved) continue;
    EXPECT_LE(kkt_max(d, on), 1e-9) << trial;
    // Both ran the dense products: bit-identical.
    EXPECT_EQ((on.x() - off.x()).cwiseAbs().maxCoeff(), 0.0) << trial;
  }
}

TEST(AxisKernels, AgreeWithBruteForceOnTinyChains) {
  std::mt19937_64 rng(707);
  LtiChainSolver on(1, 3, 6, 8, with_axes(true)), off(1, 3, 6, 8, with_axes(false));
  int feasible = 0;
  for (int trial = 0; trial < 400; ++trial) {
    LtiChainProblem p = random_chain_qp(rng, 1, trial % 2, false, false, uniform(rng, 0.05, 0.5));
    p.f *= uniform(rng, 0.5, 20.0);
    if (trial % 4 == 3) {  // a narrow velocity window, sometimes out of the input box's reach
      p.l[0] = p.y0[3] + uniform(rng, -0.5, 0.5);
      p.u[0] = p.l[0] + uniform(rng, 0.0, 0.05);
    }
    DenseProblem d = to_dense(p);
    const DenseProblem rows = bounds_as_rows(d);  // brute force enumerates rows: the input box too
    VecX x_bf;
    const double best = brute_force(rows, &x_bf);
    for (LtiChainSolver* s : {&on, &off}) {
      const Status st = s->solve(p);
      EXPECT_EQ(s->info().axis_kernels, s == &on) << trial;
      if (!std::isfinite(best)) {
        ASSERT_EQ(st, Status::infeasible) << trial;
        EXPECT_TRUE(certified(d, *s)) << trial;
        continue;
      }
      ASSERT_EQ(st, Status::solved) << trial;
      EXPECT_NEAR(s->info().objective, best, 1e-8 * (1.0 + std::abs(best))) << trial;
      EXPECT_LE((s->x() - x_bf).cwiseAbs().maxCoeff(), 1e-6) << trial;
      EXPECT_LE(kkt_max(d, *s), 1e-9) << trial;
    }
    if (std::isfinite(best)) ++feasible;
  }
  EXPECT_GT(feasible, 200);
  EXPECT_LT(feasible, 400);  // some infeasible ones too
}

}  // namespace
}  // namespace safeteleop::qp
