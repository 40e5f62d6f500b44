// DenseSolver's one read of the matrices (DenseChanges::all / no_hessian): row norms from the same pass
// that finds each column's nonzero row range (and their fallback when the squares overflow), products
// by chunks of columns or by one product over the whole block (chosen from the ranges' coverage), the
// kept copy of a general H compared bitwise, and non-finite entries wherever they sit in a banded
// matrix. Every answer is KKT-checked or compared with an independently scaled / fresh solve.
#include <gtest/gtest.h>

#include <limits>
#include <random>

#include "qp_test_support.hpp"
#include "safeteleop/qp/dense_solver.hpp"
#include "safeteleop/qp/kkt.hpp"

namespace safeteleop::qp {
namespace {

using testing::random_feasible_qp;
using testing::random_matrix;
using testing::uniform;
using testing::uniform_int;

double kkt_max(const DenseProblem& p, const VecX& x, const VecX& y_eq, const VecX& y, const VecX& yb) {
  return kkt_residuals(p, x, y_eq, y, p.lb.size() > 0 ? yb : VecX()).max();
}

double kkt_max(const DenseProblem& p, const DenseSolver& s) {
  return kkt_max(p, s.x(), s.y_eq(), s.y(), s.y_bounds());
}

double x_diff(const DenseSolver& a, const DenseSolver& b) {
  return (a.x() - b.x()).cwiseAbs().maxCoeff() / (1.0 + b.x().cwiseAbs().maxCoeff());
}

// Condensed-MPC-like rows: row i of A depends on the first c_i = 1 + i·n/m variables only, so column j
// is nonzero from about row j·m/n down: the column ranges cover about half of A (products by chunks).
// The bounds of every row and variable are re-drawn around a point xf inside the variable bounds.
DenseProblem banded_problem(std::mt19937_64& rng, int n, int m_eq, int m, bool diagonal) {
  DenseProblem p = random_feasible_qp(rng, n, m_eq, m, true, diagonal);
  const VecX xf = random_matrix(rng, n, 1);
  for (int i = 0; i < n; ++i) {
    p.lb[i] = xf[i] - uniform(rng, 0.1, 0.8);
    p.ub[i] = xf[i] + uniform(rng, 0.1, 0.8);
  }
  for (int i = 0; i < m; ++i)
    for (int j = 1 + i * n / m; j < n; ++j) p.A(i, j) = 0.0;
  p.b_eq = p.A_eq * xf;
  const VecX ax = p.A * xf;
  for (int i = 0; i < m; ++i) {
    p.l[i] = uniform_int(rng, 0, 3) == 0 ? -kInfinity : ax[i] - uniform(rng, 0.0, 0.3);
    p.u[i] = uniform_int(rng, 0, 3) == 0 ? kInfinity : ax[i] + uniform(rng, 0.0, 0.3);
  }
  return p;
}

// p with a dense row on top that can never be active (−∞ < a x < ∞): every column's range then starts at
// row 0, the ranges cover all of A and the products are one gemv over the block.
DenseProblem with_free_dense_row(std::mt19937_64& rng, const DenseProblem& p) {
  const int n = static_cast<int>(p.H.rows());
  const int m = static_cast<int>(p.A.rows());
  DenseProblem q = p;
  q.A.resize(m + 1, n);
  q.A.row(0) = random_matrix(rng, 1, n);
  q.A.bottomRows(m) = p.A;
  q.l.resize(m + 1);
  q.u.resize(m + 1);
  q.l[0] = -kInfinity;
  q.u[0] = kInfinity;
  q.l.tail(m) = p.l;
  q.u.tail(m) = p.u;
  return q;
}

TEST(DenseAnalysis, ProductsByChunksAndByOneGemvGiveTheSameAnswers) {
  std::mt19937_64 rng(1811);
  DenseSolver banded(60, 4, 121), whole(60, 4, 121);
  for (int trial = 0; trial < 120; ++trial) {
    const int n = uniform_int(rng, 9, 60);
    const DenseProblem p = banded_problem(rng, n, std::min(4, n / 10), 2 * n, trial % 2 == 0);
    const DenseProblem q = with_free_dense_row(rng, p);
    ASSERT_EQ(banded.solve(p), Status::solved) << trial;
    ASSERT_EQ(whole.solve(q), Status::solved) << trial;
    EXPECT_LE(kkt_max(p, banded), 1e-9) << trial;
    EXPECT_LE(kkt_max(q, whole), 1e-9) << trial;
    EXPECT_EQ(whole.y()[0], 0.0) << trial;  // the free row is never in the working set
    EXPECT_LE(x_diff(banded, whole), 1e-9) << trial;
    // The same layouts kept under `vectors` (new f): still the same answer.
    DenseProblem p2 = p, q2 = q;
    p2.f = q2.f = 3.0 * random_matrix(rng, n, 1);
    ASSERT_EQ(banded.solve(p2, WarmStart::keep_working_set, DenseChanges::vectors), Status::solved) << trial;
    ASSERT_EQ(whole.solve(q2, WarmStart::keep_working_set, DenseChanges::vectors), Status::solved) << trial;
    EXPECT_LE(kkt_max(p2, banded), 1e-9) << trial;
    EXPECT_LE(kkt_max(q2, whole), 1e-9) << trial;
    EXPECT_LE(x_diff(banded, whole), 1e-9) << trial;
  }
}

TEST(DenseAnalysis, FiniteEntriesWhoseSquaresOverflowAreAccepted) {
  // A finite entry of 1e160 makes its row's sum of squares overflow: the load must tell that from a
  // non-finite entry (not invalid_input) and still give the row a finite norm. The problem: p plus a
  // variable x_n fixed at 0 (lb = ub = 0, f_n = 0, no coupling in H) whose column is 1e160 on rows that
  // are inactive at p's answer with slack ≥ 0.1 (so the answer is p's, with x_n = 0), KKT-checked.
  std::mt19937_64 rng(1812);
  for (int trial = 0; trial < 60; ++trial) {
    const int n = uniform_int(rng, 2, 25);
    const int m = 2 * n;
    const DenseProblem p = random_feasible_qp(rng, n, n / 5, m, true, trial % 2 == 0);
    DenseSolver ref(n, n / 5, m);
    ASSERT_EQ(ref.solve(p), Status::solved) << trial;
    const VecX ax = p.A * ref.x();
    DenseProblem q;
    q.H = MatX::Zero(n + 1, n + 1);
    q.H.topLeftCorner(n, n) = p.H;
    q.H(n, n) = 1.0;
    q.f.resize(n + 1);
    q.f << p.f, 0.0;  // x_n = 0 also at −H⁻¹f and at every iterate (H block-diagonal, its bound inactive)
    q.A_eq = MatX::Zero(p.A_eq.rows(), n + 1);
    q.A_eq.leftCols(n) = p.A_eq;
    q.b_eq = p.b_eq;
    q.A = MatX::Zero(m, n + 1);
    q.A.leftCols(n) = p.A;
    q.l = p.l;
    q.u = p.u;
    int huge = 0;
    for (int i = 0; i < m; ++i)
      if (ax[i] - p.l[i] >= 0.1 && p.u[i] - ax[i] >= 0.1 && uniform_int(rng, 0, 1) == 0) {
        q.A(i, n) = 1e160;
        ++huge;
      }
    q.lb.resize(n + 1);
    q.ub.resize(n + 1);
    q.lb << p.lb, 0.0;
    q.ub << p.ub, 0.0;
    DenseSolver solver(n + 1, n / 5, m);
    ASSERT_EQ(solver.solve(q), Status::solved) << trial << " (" << huge << " rows with 1e160)";
    EXPECT_EQ(solver.x()[n], 0.0) << trial;
    EXPECT_LE((solver.x().head(n) - ref.x()).cwiseAbs().maxCoeff(),
              1e-9 * (1.0 + ref.x().cwiseAbs().maxCoeff()))
        << trial;
    EXPECT_LE(kkt_max(q, solver), 1e-9) << trial;
  }
}

TEST(DenseAnalysis, NonFiniteEntriesAreRejectedWhereverTheySit) {
  // In a banded A: inside a column's nonzero range, in the zero run above it, in the zero run below it
  // (a row appended under the band), in A_eq; in H: an off-diagonal entry of a diagonal H, its diagonal,
  // any entry of a general H. Each of NaN, +∞, −∞; every case invalid_input, and the clean problem solves.
  std::mt19937_64 rng(1813);
  const double bad_values[] = {std::numeric_limits<double>::quiet_NaN(),
                               std::numeric_limits<double>::infinity(),
                               -std::numeric_limits<double>::infinity()};
  for (int trial = 0; trial < 40; ++trial) {
    const int n = uniform_int(rng, 10, 40);
    const bool diagonal = trial % 2 == 0;
    const DenseProblem p = banded_problem(rng, n, 2, 2 * n, diagonal);
    DenseSolver solver(40, 2, 80);
    ASSERT_EQ(solver.solve(p), Status::solved) << trial;
    for (const double v : bad_values) {
      const int j = uniform_int(rng, 1, n - 1);
      const int first = j * 2;  // rows i < first have A(i, j) = 0 (1 + i·n/m ≤ j)
      DenseProblem q = p;
      q.A(uniform_int(rng, first + 1, 2 * n - 1), j) = v;  // inside the range
      EXPECT_EQ(solver.solve(q), Status::invalid_input) << trial;
      q = p;
      q.A(uniform_int(rng, 0, first - 1), j) = v;  // in the zero head
      EXPECT_EQ(solver.solve(q), Status::invalid_input) << trial;
      q = p;
      q.A.bottomRows(10).setZero();  // in the zero tail (the last 10 rows zero)
      q.A(2 * n - 1 - uniform_int(rng, 0, 9), j) = v;
      EXPECT_EQ(solver.solve(q), Status::invalid_input) << trial;
      q = p;
      q.A_eq(1, j) = v;
      EXPECT_EQ(solver.solve(q), Status::invalid_input) << trial;
      q = p;
      q.H(j, j - 1) = v;
      EXPECT_EQ(solver.solve(q), Status::invalid_input) << trial;
      q = p;
      q.H(j, j) = v;
      EXPECT_EQ(solver.solve(q), Status::invalid_input) << trial;
      // Rejected also after the same (general) H was kept: the bitwise comparison fails on the bad entry.
      ASSERT_EQ(solver.solve(p), Status::solved) << trial;
      q = p;
      q.H(n - 1, n - 1) = v;
      EXPECT_EQ(solver.solve(q), Status::invalid_input) << trial;
    }
    ASSERT_EQ(solver.solve(p), Status::solved) << trial;
    EXPECT_LE(kkt_max(p, solver), 1e-9) << trial;
  }
}

TEST(DenseAnalysis, AGeneralHessianDifferingOnlyInItsLastEntriesIsRefactorised) {
  // The kept copy of a general H is compared with the new one as n × n contiguous entries (n below the
  // capacity): a change only in the last column must still be seen. A bitwise equal H in another
  // object is the same H.
  std::mt19937_64 rng(1814);
  DenseSolver solver(30, 2, 60);
  for (int trial = 0; trial < 100; ++trial) {
    const int n = uniform_int(rng, 2, 20);
    const DenseProblem p = random_feasible_qp(rng, n, 1, 2 * n, true, false);
    ASSERT_EQ(solver.solve(p), Status::solved) << trial;
    DenseProblem q = p;
    const int variant = trial % 3;
    if (variant == 0) {
      q.H(n - 1, n - 1) *= 3.0;
    } else if (variant == 1) {
      q.H(n - 2, n - 1) += 0.05;  // stays positive definite: the change has eigenvalues ±0.05, H ⪰ 0.1 I
      q.H(n - 1, n - 2) += 0.05;
    }  // variant 2: the same entries in a new matrix
    DenseSolver fresh(30, 2, 60);
    ASSERT_EQ(fresh.solve(q), Status::solved) << trial;
    ASSERT_EQ(solver.solve(q, WarmStart::keep_working_set, DenseChanges::all), Status::solved) << trial;
    EXPECT_LE(kkt_max(q, solver), 1e-9) << trial;
    EXPECT_LE(x_diff(solver, fresh), 1e-9) << trial;
  }
}

}  // namespace
}  // namespace safeteleop::qp
