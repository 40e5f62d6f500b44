// DenseSolver's change contract (DenseChanges): solves that declare what changed read only that, and
// give the answer of a fresh solver on the same data (KKT-checked), also with warm starts after
// changes, on infeasible problems (certified rays) and on rows with leading/trailing zeros (the spans).
#include <gtest/gtest.h>

#include <random>

#include "alloc_counter.hpp"
#include "qp_test_support.hpp"
#include "safeteleop/qp/dense_solver.hpp"
#include "safeteleop/qp/kkt.hpp"

namespace safeteleop::qp {
namespace {

using testing::random_feasible_qp;
using testing::random_matrix;
using testing::uniform;
using testing::uniform_int;

void expect_kkt(const DenseProblem& p, const DenseSolver& s, int step) {
  const bool bounds = p.lb.size() > 0;
  const KktResiduals r = kkt_residuals(p, s.x(), s.y_eq(), s.y(), bounds ? VecX(s.y_bounds()) : VecX());
  EXPECT_LE(r.max(), 1e-9) << "step " << step << ": primal " << r.primal << " dual " << r.dual << " compl "
                           << r.complementarity << " stat " << r.stationarity;
  EXPECT_NEAR(s.info().objective, objective(p, s.x()), 1e-9 * (1 + std::abs(objective(p, s.x()))));
}

void expect_same_x(const DenseSolver& a, const DenseSolver& b, int step) {
  EXPECT_LE((a.x() - b.x()).cwiseAbs().maxCoeff(), 1e-8 * (1 + b.x().cwiseAbs().maxCoeff()))
      << "step " << step;
}

// Moves f and the (non-equality) bounds of p around those of base; base's feasible point stays feasible.
void move_vectors(std::mt19937_64& rng, const DenseProblem& base, DenseProblem& p) {
  const int n = static_cast<int>(p.H.rows());
  p.f = base.f + 2.0 * random_matrix(rng, n, 1);
  for (Eigen::Index i = 0; i < p.l.size(); ++i) {
    if (base.l[i] == base.u[i]) continue;
    if (base.u[i] < kInfinity) p.u[i] = base.u[i] + uniform(rng, 0.0, 0.3);
    if (base.l[i] > -kInfinity) p.l[i] = base.l[i] - uniform(rng, 0.0, 0.3);
  }
  for (Eigen::Index i = 0; i < p.lb.size(); ++i) {
    if (base.ub[i] < kInfinity) p.ub[i] = base.ub[i] + uniform(rng, 0.0, 0.3);
    if (base.lb[i] > -kInfinity) p.lb[i] = base.lb[i] - uniform(rng, 0.0, 0.3);
  }
}

TEST(DenseChanges, VectorsOnlySolvesEqualFreshSolvesColdAndWarm) {
  std::mt19937_64 rng(1801);
  for (int seq = 0; seq < 40; ++seq) {
    const int n = uniform_int(rng, 2, 30);
    const bool diagonal = seq % 2 == 0;
    const DenseProblem base = random_feasible_qp(rng, n, n / 5, 2 * n, true, diagonal);
    DenseSolver cold_vec(30, 6, 60), warm_vec(30, 6, 60), keep(30, 6, 60);
    DenseProblem p = base;
    ASSERT_EQ(cold_vec.solve(p), Status::solved);
    ASSERT_EQ(warm_vec.solve(p), Status::solved);
    ASSERT_EQ(keep.solve(p), Status::solved);
    for (int step = 0; step < 10; ++step) {
      move_vectors(rng, base, p);
      DenseSolver fresh(30, 6, 60);
      ASSERT_EQ(fresh.solve(p), Status::solved);
      ASSERT_EQ(cold_vec.solve(p, WarmStart::cold, DenseChanges::vectors), Status::solved)
          << seq << " " << step;
      ASSERT_EQ(warm_vec.solve(p, WarmStart::keep_working_set, DenseChanges::vectors), Status::solved);
      ASSERT_EQ(keep.solve(p, WarmStart::keep), Status::solved);
      expect_kkt(p, cold_vec, step);
      expect_kkt(p, warm_vec, step);
      expect_kkt(p, keep, step);
      expect_same_x(cold_vec, fresh, step);
      expect_same_x(warm_vec, fresh, step);
      expect_same_x(keep, fresh, step);
    }
  }
}

TEST(DenseChanges, ChangedRowsWithWarmStartEqualFreshSolves) {
  // Half of the rows change every step (as the half-spaces of an MPC); H kept (no_hessian) or not (all).
  std::mt19937_64 rng(1802);
  for (int seq = 0; seq < 30; ++seq) {
    const int n = uniform_int(rng, 3, 25);
    const int m = 2 * n;
    const bool diagonal = seq % 3 != 0;
    DenseProblem p = random_feasible_qp(rng, n, 0, m, true, diagonal);
    DenseSolver all(25, 0, 50), no_h(25, 0, 50);
    ASSERT_EQ(all.solve(p), Status::solved);
    ASSERT_EQ(no_h.solve(p), Status::solved);
    for (int step = 0; step < 8; ++step) {
      // A feasible point for the new rows: x0 = 0 inside [lb, ub]? Not in general; use the last answer.
      const VecX x0 = all.x();
      for (int i = 0; i < m; ++i) {
        if (uniform_int(rng, 0, 1) == 0) continue;
        p.A.row(i) = random_matrix(rng, 1, n);
        const double ax = p.A.row(i).dot(x0);
        p.l[i] = uniform_int(rng, 0, 2) == 0 ? -kInfinity : ax - uniform(rng, 0.0, 0.5);
        p.u[i] = ax + uniform(rng, 0.0, 0.5);
      }
      p.f = 3.0 * random_matrix(rng, n, 1);
      DenseSolver fresh(25, 0, 50);
      ASSERT_EQ(fresh.solve(p), Status::solved);
      ASSERT_EQ(all.solve(p, WarmStart::keep_working_set, DenseChanges::all), Status::solved) << seq;
      ASSERT_EQ(no_h.solve(p, WarmStart::keep_working_set, DenseChanges::no_hessian), Status::solved) << seq;
      expect_kkt(p, all, step);
      expect_kkt(p, no_h, step);
      expect_same_x(all, fresh, step);
      expect_same_x(no_h, fresh, step);
    }
  }
}

TEST(DenseChanges, ChangedHessianUnderAllIsRefactorised) {
  std::mt19937_64 rng(1803);
  DenseSolver solver(12, 2, 24);
  for (int trial = 0; trial < 200; ++trial) {
    const int n = uniform_int(rng, 2, 12);
    DenseProblem p = random_feasible_qp(rng, n, 1, 2 * n, true, trial % 2 == 0);
    ASSERT_EQ(solver.solve(p, WarmStart::keep_working_set), Status::solved);
    expect_kkt(p, solver, trial);
    p.H *= uniform(rng, 0.1, 10.0);  // same rows, sizes and structure; only H changes
    ASSERT_EQ(solver.solve(p, WarmStart::keep_working_set), Status::solved);
    expect_kkt(p, solver, trial);
  }
}

TEST(DenseChanges, InfeasibleVectorsGiveCertifiedRays) {
  std::mt19937_64 rng(1804);
  int infeasible = 0;
  for (int seq = 0; seq < 50; ++seq) {
    const int n = uniform_int(rng, 2, 20);
    const DenseProblem base = random_feasible_qp(rng, n, 0, 2 * n, true, seq % 2 == 0);
    DenseSolver solver(20, 0, 40);
    ASSERT_EQ(solver.solve(base), Status::solved);
    DenseProblem p = base;
    // Two copies of row 0 with disjoint intervals (a_0ᵀx ≤ v, a_0ᵀx ≥ v + 1): infeasible; without the
    // second, base's optimum x* (a_0ᵀx* = v) stays feasible.
    const double v = p.A.row(0).dot(solver.x());
    p.A.row(1) = p.A.row(0);
    p.l[0] = -kInfinity;
    p.u[0] = v;
    p.l[1] = v + 1.0;
    p.u[1] = kInfinity;
    ASSERT_EQ(solver.solve(p), Status::infeasible) << seq;  // the rows changed: all
    const FarkasCheck c0 = farkas_check(p, solver.farkas_y_eq(), solver.farkas_y(), solver.farkas_y_bounds());
    EXPECT_TRUE(c0.proves_infeasible()) << seq << " residual " << c0.residual << " support " << c0.support;
    // Vectors only: back to feasible, then infeasible through a bound on the same matrices.
    p.l[1] = -kInfinity;
    ASSERT_EQ(solver.solve(p, WarmStart::keep_working_set, DenseChanges::vectors), Status::solved) << seq;
    expect_kkt(p, solver, seq);
    p.l[1] = v + 1.0;
    const Status s = solver.solve(p, WarmStart::keep, DenseChanges::vectors);
    ASSERT_EQ(s, Status::infeasible) << seq;
    const FarkasCheck c1 = farkas_check(p, solver.farkas_y_eq(), solver.farkas_y(), solver.farkas_y_bounds());
    EXPECT_TRUE(c1.proves_infeasible()) << seq << " residual " << c1.residual << " support " << c1.support;
    ++infeasible;
  }
  EXPECT_EQ(infeasible, 50);
}

TEST(DenseChanges, RowsWithZeroHeadsAndTailsSatisfyKkt) {
  // Banded / condensed-MPC-like rows: each row is zero outside a random span (some rows entirely zero),
  // which the solver's per-row spans skip.
  std::mt19937_64 rng(1805);
  DenseSolver solver(40, 4, 80);
  for (int trial = 0; trial < 300; ++trial) {
    const int n = uniform_int(rng, 1, 40);
    const bool diagonal = trial % 3 != 0;
    DenseProblem p = random_feasible_qp(rng, n, std::min(4, n / 4), std::min(80, 2 * n), true, diagonal);
    // A feasible point for the cut rows: xf, inside the bounds (re-drawn around it).
    const VecX xf = random_matrix(rng, n, 1);
    for (int i = 0; i < n; ++i) {
      p.lb[i] = uniform_int(rng, 0, 4) == 0 ? -kInfinity : xf[i] - uniform(rng, 0.0, 0.8);
      p.ub[i] = uniform_int(rng, 0, 4) == 0 ? kInfinity : xf[i] + uniform(rng, 0.0, 0.8);
    }
    const auto cut = [&](MatX& A) {
      for (Eigen::Index i = 0; i < A.rows(); ++i) {
        const int a = uniform_int(rng, 0, n), b = uniform_int(rng, 0, n);
        for (int j = 0; j < n; ++j)
          if (j < std::min(a, b) || j >= std::max(a, b)) A(i, j) = 0.0;
      }
    };
    cut(p.A_eq);
    cut(p.A);
    p.b_eq = p.A_eq * xf;
    const VecX ax = p.A * xf;
    for (Eigen::Index i = 0; i < p.A.rows(); ++i) {
      if (p.l[i] == p.u[i]) {
        p.l[i] = p.u[i] = ax[i];
        continue;
      }
      if (p.u[i] < kInfinity) p.u[i] = ax[i] + uniform(rng, 0.0, 0.5);
      if (p.l[i] > -kInfinity) p.l[i] = ax[i] - uniform(rng, 0.0, 0.5);
    }
    const Status s = solver.solve(p, trial % 2 == 0 ? WarmStart::cold : WarmStart::keep_working_set);
    ASSERT_EQ(s, Status::solved) << trial;
    expect_kkt(p, solver, trial);
  }
}

TEST(DenseChanges, AFalsePromiseIsMemorySafeAndTheNextFullSolveRecovers) {
  // The contract is not checked: `vectors` with a changed A (same sizes) mixes the new entries with the
  // old norms, spans and factorisation. That answer means nothing, but the solve stays within the
  // arrays (sizes are checked on every call; the sanitizer build runs this) and returns a status; the
  // next solve that declares the change is exact.
  std::mt19937_64 rng(1806);
  const DenseProblem p1 = random_feasible_qp(rng, 10, 1, 20, true, false);
  DenseProblem p2 = random_feasible_qp(rng, 10, 1, 20, true, false);
  for (Eigen::Index i = 0; i < p2.A.rows(); ++i) p2.A(i, 9) = 0.0;  // spans of p2 shorter than p1's
  DenseSolver solver(10, 1, 20);
  ASSERT_EQ(solver.solve(p1), Status::solved);
  const Status s = solver.solve(p2, WarmStart::keep_working_set, DenseChanges::vectors);
  EXPECT_NE(s, Status::invalid_input);
  EXPECT_NE(s, Status::not_solved);
  ASSERT_EQ(solver.solve(p2, WarmStart::keep_working_set, DenseChanges::all), Status::solved);
  expect_kkt(p2, solver, 0);
  DenseSolver fresh(10, 1, 20);
  ASSERT_EQ(fresh.solve(p2), Status::solved);
  expect_same_x(solver, fresh, 0);
}

TEST(DenseChanges, InvalidDataIsRejectedWhereItIsRead) {
  std::mt19937_64 rng(1807);
  const DenseProblem p = random_feasible_qp(rng, 8, 1, 16, true, true);
  DenseSolver solver(8, 1, 16);
  ASSERT_EQ(solver.solve(p), Status::solved);
  const VecX x_before = solver.x();
  DenseProblem bad = p;
  bad.f[3] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(solver.solve(bad, WarmStart::cold, DenseChanges::vectors), Status::invalid_input);
  bad = p;
  bad.u[2] = bad.l[2] - 1.0;
  EXPECT_EQ(solver.solve(bad, WarmStart::cold, DenseChanges::vectors), Status::invalid_input);
  bad = p;
  bad.H(2, 2) = -1.0;
  EXPECT_EQ(solver.solve(bad, WarmStart::cold, DenseChanges::no_hessian), Status::solved);  // H not read
  EXPECT_EQ(solver.solve(bad), Status::invalid_input);
  // After that invalid_input nothing is taken from the previous analysis: no_hessian reads H again.
  EXPECT_EQ(solver.solve(bad, WarmStart::cold, DenseChanges::no_hessian), Status::invalid_input);
  bad = p;
  bad.A(5, 7) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(solver.solve(bad), Status::invalid_input);
  EXPECT_EQ((solver.x() - x_before).cwiseAbs().maxCoeff(), 0.0);  // invalid_input changes no output
  // After an invalid_input the analysis is incomplete: a `vectors` solve reads everything again.
  DenseSolver fresh(8, 1, 16);
  ASSERT_EQ(fresh.solve(p), Status::solved);
  ASSERT_EQ(solver.solve(p, WarmStart::keep, DenseChanges::vectors), Status::solved);
  expect_kkt(p, solver, 0);
  expect_same_x(solver, fresh, 0);
}

TEST(DenseChanges, EverySolvePathAllocatesNothing) {
  std::mt19937_64 rng(1808);
  const DenseProblem general = random_feasible_qp(rng, 15, 3, 30, true, false);
  DenseProblem moved = general;
  move_vectors(rng, general, moved);
  DenseProblem rows = general;
  rows.A.row(4) = random_matrix(rng, 1, 15);
  DenseSolver solver(15, 3, 30);
  ASSERT_EQ(solver.solve(general), Status::solved);
  safeteleop::testing::AllocationScope scope;
  const Status a = solver.solve(moved, WarmStart::cold, DenseChanges::vectors);
  const Status b = solver.solve(moved, WarmStart::keep_working_set, DenseChanges::vectors);
  const Status c = solver.solve(rows, WarmStart::keep_working_set, DenseChanges::no_hessian);
  const Status d = solver.solve(general, WarmStart::keep_working_set, DenseChanges::all);
  const Status e = solver.solve(moved, WarmStart::keep);
  EXPECT_EQ(scope.allocations(), 0u);
  for (const Status s : {a, b, c, d, e}) EXPECT_NE(s, Status::invalid_input);
  EXPECT_EQ(a, Status::solved);
  EXPECT_EQ(b, Status::solved);
  EXPECT_EQ(d, Status::solved);
  EXPECT_EQ(e, Status::solved);
}

}  // namespace
}  // namespace safeteleop::qp
