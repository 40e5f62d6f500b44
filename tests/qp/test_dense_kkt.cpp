#include <gtest/gtest.h>

#include <random>

#include "qp_test_support.hpp"
#include "safeteleop/qp/dense_solver.hpp"
#include "safeteleop/qp/kkt.hpp"

namespace safeteleop::qp {
namespace {

using testing::random_feasible_qp;
using testing::uniform_int;

TEST(DenseSolverKkt, TenThousandRandomFeasibleQpsSatisfyKktTo1e9) {
  std::mt19937_64 rng(20261213);
  DenseSolver solver(24, 12, 48);
  int solved = 0;
  for (int trial = 0; trial < 10000; ++trial) {
    const int n = uniform_int(rng, 1, 24);
    const int m_eq = uniform_int(rng, 0, std::min(12, n / 2));
    const int m = uniform_int(rng, 0, std::min(48, 2 * n + 4));
    const bool bounds = uniform_int(rng, 0, 1) == 1;
    const bool diagonal = uniform_int(rng, 0, 2) == 0;
    const DenseProblem p = random_feasible_qp(rng, n, m_eq, m, bounds, diagonal);
    const Status s = solver.solve(p);
    ASSERT_EQ(s, Status::solved) << "trial " << trial << " n=" << n << " m_eq=" << m_eq << " m=" << m;
    const KktResiduals r =
        kkt_residuals(p, solver.x(), solver.y_eq(), solver.y(), bounds ? VecX(solver.y_bounds()) : VecX());
    EXPECT_LE(r.primal, 1e-9) << "trial " << trial;
    EXPECT_LE(r.dual, 1e-9) << "trial " << trial;
    EXPECT_LE(r.complementarity, 1e-9) << "trial " << trial;
    EXPECT_LE(r.stationarity, 1e-9) << "trial " << trial;
    EXPECT_NEAR(solver.info().objective, objective(p, solver.x()),
                1e-9 * (1 + std::abs(objective(p, solver.x()))));
    ++solved;
  }
  EXPECT_EQ(solved, 10000);
}

}  // namespace
}  // namespace safeteleop::qp
