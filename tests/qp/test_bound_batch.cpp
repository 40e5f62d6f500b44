// Settings::batch_violated_bounds: when the most violated row is a variable bound, the other violated
// bounds join the working set in the same iteration. The answer must not depend on it: every test
// solves with the batch on and off and checks both (brute force, KKT, Farkas certificates), and that
// the batch path was taken (the iteration counts differ somewhere in the set).

#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "qp_test_support.hpp"
#include "safeteleop/qp/dense_solver.hpp"
#include "safeteleop/qp/kkt.hpp"
#include "safeteleop/qp/lti_chain_solver.hpp"

namespace safeteleop::qp {
namespace {

using testing::bounds_as_rows;
using testing::brute_force;
using testing::make_infeasible;
using testing::random_chain_qp;
using testing::random_feasible_qp;
using testing::uniform;
using testing::uniform_int;

Settings with_batch(bool on) {
  Settings s;
  s.batch_violated_bounds = on;
  return s;
}

double kkt_max(const DenseProblem& p, const DenseSolver& s) {
  return kkt_residuals(p, VecX(s.x()), VecX(s.y_eq()), VecX(s.y()), p.lb.size() ? VecX(s.y_bounds()) : VecX())
      .max();
}

/// A linear term that pushes the unconstrained minimiser far outside the bounds, so that many bounds
/// are violated together (the case the batch is for).
void push_onto_bounds(std::mt19937_64& rng, DenseProblem& p) { p.f *= uniform(rng, 3.0, 30.0); }

TEST(BoundBatch, AgreesWithBruteForceWithVariableBounds) {
  std::mt19937_64 rng(101);
  DenseSolver on(4, 1, 3, with_batch(true)), off(4, 1, 3, with_batch(false));
  long iterations_on = 0, iterations_off = 0;
  for (int trial = 0; trial < 1500; ++trial) {
    const int n = uniform_int(rng, 1, 4);
    const int me = uniform_int(rng, 0, std::min(1, n - 1));
    const int m = uniform_int(rng, 0, n == 4 ? 2 : 3);
    DenseProblem p = random_feasible_qp(rng, n, me, m, true, trial % 2 == 0);
    if (trial % 3 != 0) push_onto_bounds(rng, p);
    if (trial % 7 == 0 && p.lb[0] > -kInfinity && p.ub[0] < kInfinity)
      p.lb[0] = p.ub[0] = 0.5 * (p.lb[0] + p.ub[0]);  // zero-width bound: free multiplier
    VecX x_bf;
    const DenseProblem rows = bounds_as_rows(p);
    const double best = brute_force(rows, &x_bf);
    for (DenseSolver* s : {&on, &off}) {
      if (!std::isfinite(best)) {  // the zero-width bound made it infeasible
        ASSERT_EQ(s->solve(p), Status::infeasible)
            << trial << (s == &on ? " batch" : " one row") << " kkt " << kkt_max(p, *s) << " x "
            << s->x().transpose() << " lb " << p.lb.transpose() << " ub " << p.ub.transpose();
        EXPECT_TRUE(farkas_check(p, VecX(s->farkas_y_eq()), VecX(s->farkas_y()), VecX(s->farkas_y_bounds()))
                        .proves_infeasible())
            << trial;
        continue;
      }
      ASSERT_EQ(s->solve(p), Status::solved) << trial;
      EXPECT_NEAR(s->info().objective, best, 1e-8 * (1.0 + std::abs(best))) << trial;
      EXPECT_LE((s->x() - x_bf).cwiseAbs().maxCoeff(), 1e-6) << trial;
      EXPECT_LE(kkt_max(p, *s), 1e-9) << trial;
    }
    iterations_on += on.info().iterations;
    iterations_off += off.info().iterations;
  }
  EXPECT_NE(iterations_on, iterations_off);  // the batch path ran
}

TEST(BoundBatch, SameAnswerOnRandomQpsWithDegenerateAndInfeasibleVariants) {
  std::mt19937_64 rng(202);
  constexpr int kN = 30, kMe = 10, kM = 90;
  DenseSolver on(kN, kMe, kM, with_batch(true)), off(kN, kMe, kM, with_batch(false));
  long iterations_on = 0, iterations_off = 0;
  for (int trial = 0; trial < 1500; ++trial) {
    const int n = uniform_int(rng, 2, kN);
    DenseProblem p = random_feasible_qp(rng, n, uniform_int(rng, 0, n / 3), uniform_int(rng, 0, 2 * n), true,
                                        trial % 2 == 0);
    push_onto_bounds(rng, p);
    const int kind = trial % 4;
    if (kind == 1) {
      // Degenerate: every bound repeated as a general row (linearly dependent on the bound's row).
      const Eigen::Index m = p.A.rows();
      p.A.conservativeResize(m + n, n);
      p.l.conservativeResize(m + n);
      p.u.conservativeResize(m + n);
      p.A.bottomRows(n).setIdentity();
      p.l.tail(n) = p.lb;
      p.u.tail(n) = p.ub;
    } else if (kind == 2) {
      // Infeasible: a general row that no point inside the bounds satisfies, sum_i x_i ≥ 1 + sum_i ub_i.
      const Eigen::Index m = p.A.rows();
      p.A.conservativeResize(m + 1, n);
      p.l.conservativeResize(m + 1);
      p.u.conservativeResize(m + 1);
      p.A.row(m).setOnes();
      for (int i = 0; i < n; ++i)
        if (p.ub[i] >= kInfinity) p.ub[i] = 1.0 + std::max(p.lb[i], 0.0);
      p.l[m] = 1.0 + p.ub.sum();
      p.u[m] = kInfinity;
    }
    for (DenseSolver* s : {&on, &off}) {
      const Status st = s->solve(p);
      if (kind == 2) {
        ASSERT_EQ(st, Status::infeasible) << trial;
        const FarkasCheck c =
            farkas_check(p, VecX(s->farkas_y_eq()), VecX(s->farkas_y()), VecX(s->farkas_y_bounds()));
        EXPECT_TRUE(c.proves_infeasible()) << trial << " residual " << c.residual << " support " << c.support;
      } else {
        ASSERT_EQ(st, Status::solved) << trial;
        EXPECT_LE(kkt_max(p, *s), 1e-9) << trial;
      }
    }
    if (kind != 2) {
      EXPECT_LE((on.x() - off.x()).cwiseAbs().maxCoeff(), 1e-8 * (1.0 + off.x().cwiseAbs().maxCoeff()))
          << trial;
    }
    iterations_on += on.info().iterations;
    iterations_off += off.info().iterations;
  }
  EXPECT_NE(iterations_on, iterations_off);
}

TEST(BoundBatch, ChainQpsPushedOntoTheInputBoxSameAnswer) {
  std::mt19937_64 rng(303);
  constexpr int kMaxN = 50;
  LtiChainSolver on(kMaxN, 3, 6, kMaxN * 13 + 4, with_batch(true));
  LtiChainSolver off(kMaxN, 3, 6, kMaxN * 13 + 4, with_batch(false));
  long iterations_on = 0, iterations_off = 0;
  for (int trial = 0; trial < 600; ++trial) {
    const int N = uniform_int(rng, 2, kMaxN);
    LtiChainProblem p = random_chain_qp(rng, N, uniform_int(rng, 0, 10), trial % 2 == 0, trial % 3 == 0);
    p.f *= uniform(rng, 1.0, 10.0);  // the operator asks for up to 30 m/s² against a 2 m/s² box
    const bool infeasible = trial % 5 == 4;
    if (infeasible) make_infeasible(p);
    const DenseProblem d = to_dense(p);
    for (LtiChainSolver* s : {&on, &off}) {
      const Status st = s->solve(p);
      if (infeasible) {
        ASSERT_EQ(st, Status::infeasible) << trial << (s == &on ? " batch" : " one row");
        const FarkasCheck c = farkas_check(d, VecX(), s->farkas_y(), s->farkas_y_bounds());
        EXPECT_TRUE(c.proves_infeasible()) << trial << (s == &on ? " batch" : " one row") << " residual "
                                           << c.residual << " support " << c.support;
      } else {
        ASSERT_EQ(st, Status::solved) << trial;
        EXPECT_LE(kkt_residuals(d, VecX(s->x()), VecX(), s->y(), s->y_bounds()).max(), 1e-9) << trial;
      }
    }
    if (!infeasible) {
      EXPECT_LE((on.x() - off.x()).cwiseAbs().maxCoeff(), 1e-8 * (1.0 + off.x().cwiseAbs().maxCoeff()))
          << trial;
    }
    iterations_on += on.info().iterations;
    iterations_off += off.info().iterations;
  }
  EXPECT_NE(iterations_on, iterations_off);
  // Trial 184 (N = 45) used to end `infeasible` in the one-row path with a ray of support +0.25: the
  // dual had grown to 1e17 and more (x = x_u − H⁻¹Aᵀλ had absolute errors ~10), the entering row's
  // "violation" was round-off and its null direction no certificate. The solver now certifies every
  // ray itself and tries the normalised multipliers each time |λ| grows tenfold beyond the floor.
}

}  // namespace
}  // namespace safeteleop::qp
