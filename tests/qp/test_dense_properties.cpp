#include <gtest/gtest.h>

#include <limits>
#include <random>

#include <Eigen/Dense>

#include "alloc_counter.hpp"
#include "qp_test_support.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/qp/dense_solver.hpp"
#include "safeteleop/qp/kkt.hpp"

namespace safeteleop::qp {
namespace {

using testing::brute_force;
using testing::random_feasible_qp;
using testing::random_matrix;
using testing::uniform;
using testing::uniform_int;

void expect_kkt(const DenseProblem& p, const DenseSolver& s, int trial) {
  const KktResiduals r =
      kkt_residuals(p, VecX(s.x()), VecX(s.y_eq()), VecX(s.y()), p.lb.size() ? VecX(s.y_bounds()) : VecX());
  EXPECT_LE(r.max(), 1e-9) << "trial " << trial << " primal " << r.primal << " dual " << r.dual << " comp "
                           << r.complementarity << " stat " << r.stationarity;
}

TEST(DenseSolver, AgreesWithBruteForceOverAllActiveSets) {
  std::mt19937_64 rng(42);
  DenseSolver solver(4, 2, 6);
  for (int trial = 0; trial < 2000; ++trial) {
    const int n = uniform_int(rng, 1, 4);
    const int me = uniform_int(rng, 0, std::min(2, n - 1));
    const int m = uniform_int(rng, 1, 6);
    const DenseProblem p = random_feasible_qp(rng, n, me, m, false, trial % 2 == 0);
    ASSERT_EQ(solver.solve(p), Status::solved) << trial;
    VecX x_bf;
    const double best = brute_force(p, &x_bf);
    ASSERT_TRUE(std::isfinite(best)) << trial;
    EXPECT_NEAR(solver.info().objective, best, 1e-8 * (1.0 + std::abs(best))) << trial;
    EXPECT_LE((solver.x() - x_bf).cwiseAbs().maxCoeff(), 1e-6) << trial;
    expect_kkt(p, solver, trial);
  }
}

TEST(DenseSolver, InfeasibleProblemsReturnVerifiedFarkasRay) {
  std::mt19937_64 rng(17);
  DenseSolver solver(12, 4, 30);
  for (int trial = 0; trial < 1000; ++trial) {
    const int n = uniform_int(rng, 1, 12);
    const int me = uniform_int(rng, 0, std::min(3, n - 1));
    const int m = uniform_int(rng, 2, 28);
    DenseProblem p = random_feasible_qp(rng, n, me, m, trial % 3 == 0, trial % 2 == 0);
    // Append a row contradicting a non-negative combination of some upper sides:
    // Σ y_i a_i x ≤ Σ y_i u_i  and  (Σ y_i a_i) x ≥ Σ y_i u_i + 1.
    VecX a = VecX::Zero(n);
    double rhs = 1.0;
    int used = 0;
    for (int i = 0; i < m; ++i) {
      if (p.u[i] >= kInfinity || uniform_int(rng, 0, 1) == 0) continue;
      const double y = uniform(rng, 0.1, 2.0);
      a += y * p.A.row(i).transpose();
      rhs += y * p.u[i];
      ++used;
    }
    if (used == 0) {  // two contradicting halves of one fresh row
      a = random_matrix(rng, n, 1);
      p.A.conservativeResize(m + 1, n);
      p.l.conservativeResize(m + 1);
      p.u.conservativeResize(m + 1);
      p.A.row(m) = a.transpose();
      p.l[m] = -kInfinity;
      p.u[m] = 0.0;
      rhs = 1.0;
    }
    const int r = static_cast<int>(p.A.rows());
    p.A.conservativeResize(r + 1, n);
    p.l.conservativeResize(r + 1);
    p.u.conservativeResize(r + 1);
    p.A.row(r) = a.transpose();
    p.l[r] = rhs;
    p.u[r] = kInfinity;
    ASSERT_EQ(solver.solve(p), Status::infeasible) << trial;
    const FarkasCheck c = farkas_check(p, VecX(solver.farkas_y_eq()), VecX(solver.farkas_y()),
                                       p.lb.size() ? VecX(solver.farkas_y_bounds()) : VecX());
    EXPECT_TRUE(c.proves_infeasible()) << trial << " residual " << c.residual << " support " << c.support;
  }
}

TEST(DenseSolver, DegenerateRowsAreSolvedOrRejectedClearly) {
  std::mt19937_64 rng(23);
  DenseSolver solver(10, 10, 40);
  for (int trial = 0; trial < 500; ++trial) {
    const int n = uniform_int(rng, 2, 10);
    DenseProblem p = random_feasible_qp(rng, n, 2, 8, trial % 2 == 0, trial % 3 == 0);
    const int m = static_cast<int>(p.A.rows());
    // Duplicate every general row (both copies may be active), add a redundant equality
    // (sum of the two) and an l = u row that repeats the first equality.
    p.A.conservativeResize(2 * m + 1, n);
    p.l.conservativeResize(2 * m + 1);
    p.u.conservativeResize(2 * m + 1);
    for (int i = 0; i < m; ++i) {
      p.A.row(m + i) = p.A.row(i);
      p.l[m + i] = p.l[i];
      p.u[m + i] = p.u[i];
    }
    p.A.row(2 * m) = p.A_eq.row(0);
    p.l[2 * m] = p.u[2 * m] = p.b_eq[0];
    p.A_eq.conservativeResize(3, n);
    p.b_eq.conservativeResize(3);
    p.A_eq.row(2) = p.A_eq.row(0) + p.A_eq.row(1);
    p.b_eq[2] = p.b_eq[0] + p.b_eq[1];
    ASSERT_EQ(solver.solve(p), Status::solved) << trial;
    expect_kkt(p, solver, trial);
    // Inconsistent redundant equality: infeasible with a verified ray.
    p.b_eq[2] += 0.5;
    ASSERT_EQ(solver.solve(p), Status::infeasible) << trial;
    EXPECT_TRUE(farkas_check(p, VecX(solver.farkas_y_eq()), VecX(solver.farkas_y()),
                             p.lb.size() ? VecX(solver.farkas_y_bounds()) : VecX())
                    .proves_infeasible())
        << trial;
  }
  // Zero row with satisfied / violated bounds.
  DenseProblem z;
  z.H = MatX::Identity(2, 2);
  z.f = VecX::Ones(2);
  z.A = MatX::Zero(1, 2);
  z.l = VecX::Constant(1, -1.0);
  z.u = VecX::Constant(1, 1.0);
  EXPECT_EQ(solver.solve(z), Status::solved);
  EXPECT_NEAR(solver.x()[0], -1.0, 1e-12);
  z.l[0] = 0.5;
  EXPECT_EQ(solver.solve(z), Status::infeasible);
  EXPECT_TRUE(farkas_check(z, VecX(), VecX(solver.farkas_y()), VecX()).proves_infeasible());
}

TEST(DenseSolver, WarmStartEqualsColdOnPerturbedSequences) {
  std::mt19937_64 rng(31);
  for (int seq = 0; seq < 50; ++seq) {
    const int n = uniform_int(rng, 3, 20);
    DenseProblem p = random_feasible_qp(rng, n, uniform_int(rng, 0, n / 3), 2 * n, true, seq % 2 == 0);
    const DenseProblem base = p;
    DenseSolver warm(n, n, 2 * n), cold(n, n, 2 * n), ws(n, n, 2 * n);
    for (int step = 0; step < 40; ++step) {
      const Status sc = cold.solve(p);
      const Status sw = warm.solve(p, step == 0 ? WarmStart::cold : WarmStart::keep);
      const Status sk = ws.solve(p, WarmStart::keep_working_set);
      ASSERT_EQ(sc, Status::solved);
      ASSERT_EQ(sw, Status::solved) << seq << " " << step;
      ASSERT_EQ(sk, Status::solved) << seq << " " << step;
      EXPECT_LE((warm.x() - cold.x()).cwiseAbs().maxCoeff(), 1e-8 * (1 + cold.x().cwiseAbs().maxCoeff()));
      EXPECT_LE((ws.x() - cold.x()).cwiseAbs().maxCoeff(), 1e-8 * (1 + cold.x().cwiseAbs().maxCoeff()));
      expect_kkt(p, warm, step);
      // Only f and the bounds move (never inside the feasible point's margin, so it stays feasible).
      p.f += 0.5 * random_matrix(rng, n, 1);
      for (Eigen::Index i = 0; i < p.l.size(); ++i) {
        if (base.l[i] == base.u[i]) continue;
        if (p.u[i] < kInfinity) p.u[i] = std::max(base.u[i], p.u[i] + uniform(rng, -0.2, 0.2));
        if (p.l[i] > -kInfinity) p.l[i] = std::min(base.l[i], p.l[i] + uniform(rng, -0.2, 0.2));
      }
    }
  }
}

TEST(DenseSolver, SolveAllocatesNothing) {
  std::mt19937_64 rng(8);
  const DenseProblem general = random_feasible_qp(rng, 15, 3, 30, true, false);
  const DenseProblem diagonal = random_feasible_qp(rng, 12, 2, 20, true, true);
  DenseSolver solver(15, 3, 30);
  ASSERT_EQ(solver.solve(general), Status::solved);
  safeteleop::testing::AllocationScope scope;
  const Status a = solver.solve(general);
  const Status b = solver.solve(general, WarmStart::keep);
  const Status c = solver.solve(diagonal);
  const Status d = solver.solve(diagonal, WarmStart::keep_working_set);
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_EQ(a, Status::solved);
  EXPECT_EQ(b, Status::solved);
  EXPECT_EQ(c, Status::solved);
  EXPECT_EQ(d, Status::solved);
}

TEST(DenseSolver, IterationAndTimeLimitsExitSafely) {
  std::mt19937_64 rng(4);
  const DenseProblem p = random_feasible_qp(rng, 20, 0, 40, true, false);
  Settings s;
  s.max_iterations = 1;
  DenseSolver solver(20, 0, 40, s);
  const Status st = solver.solve(p);
  EXPECT_EQ(st, Status::max_iterations);
  EXPECT_TRUE(solver.x().allFinite());
  EXPECT_EQ(solver.info().iterations, 1);
  s.max_iterations = 100000;
  s.time_limit_us = 1e-3;  // 1 ns: expires before the first iteration
  solver.set_settings(s);
  EXPECT_EQ(solver.solve(p), Status::time_limit);
  EXPECT_TRUE(solver.x().allFinite());
  s.time_limit_us = 0.0;
  solver.set_settings(s);
  EXPECT_EQ(solver.solve(p), Status::solved);
}

TEST(DenseSolver, InvalidInputIsRejected) {
  std::mt19937_64 rng(6);
  const DenseProblem p = random_feasible_qp(rng, 5, 1, 6, true, false);
  DenseSolver solver(5, 1, 6);
  DenseProblem q = p;
  q.H(0, 0) = -1.0;
  q.H(1, 1) = -1.0;
  EXPECT_EQ(solver.solve(q), Status::invalid_input);  // not positive definite
  q = p;
  q.f[1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(solver.solve(q), Status::invalid_input);
  q = p;
  q.l[0] = q.u[0] + 1.0;
  EXPECT_EQ(solver.solve(q), Status::invalid_input);
  q = random_feasible_qp(rng, 6, 1, 6, true, false);
  EXPECT_EQ(solver.solve(q), Status::invalid_input);  // beyond capacity
  EXPECT_EQ(solver.solve(p), Status::solved);
  EXPECT_THROW((void)DenseSolver(0, 0, 0), safeteleop::InvalidArgument);
  Settings bad;
  bad.primal_tolerance = -1.0;
  EXPECT_THROW(bad.validate(), safeteleop::InvalidArgument);
  for (const double factor : {0.5, 1e12, std::numeric_limits<double>::quiet_NaN()}) {
    Settings retry;
    retry.unverified_retry_singular_factor = factor;  // < 1, or singular_tolerance · factor >= 1, or NaN
    try {
      retry.validate();
      ADD_FAILURE() << "no throw for factor " << factor;
    } catch (const safeteleop::InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find("unverified_retry_singular_factor"), std::string::npos)
          << e.what();
    }
  }
  EXPECT_STREQ(to_string(Status::infeasible), "infeasible");
}

}  // namespace
}  // namespace safeteleop::qp
