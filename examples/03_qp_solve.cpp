// 03: the dual active-set QP solver of qp/ on a small problem, with its KKT certificate.
//   min ½‖x − (1, 2)‖²  s.t.  x₁ + x₂ ≤ 1,  0 ≤ x
// The optimum is the projection of (1, 2) onto the triangle: (0, 1).
#include <cmath>
#include <cstdio>

#include "safeteleop/qp/solver.hpp"

int main() {
  using namespace safeteleop;
  qp::DenseProblem problem;
  problem.H = MatX::Identity(2, 2);
  problem.f = -Eigen::Vector2d(1.0, 2.0);
  problem.A = (MatX(1, 2) << 1.0, 1.0).finished();
  problem.l = VecX::Constant(1, -qp::kInfinity);
  problem.u = VecX::Constant(1, 1.0);
  problem.lb = VecX::Zero(2);
  problem.ub = VecX::Constant(2, qp::kInfinity);

  qp::DenseSolver solver(2, 0, 1);
  const qp::Status status = solver.solve(problem);
  const auto x = solver.x();
  std::printf("status %s, x = (%.6f, %.6f), %d iterations\n", qp::to_string(status), x(0), x(1),
              solver.info().iterations);
  const qp::KktResiduals kkt =
      qp::kkt_residuals(problem, VecX(x), VecX(solver.y_eq()), VecX(solver.y()), VecX(solver.y_bounds()));
  std::printf("KKT residuals: primal %.1e, dual %.1e, complementarity %.1e, stationarity %.1e\n", kkt.primal,
              kkt.dual, kkt.complementarity, kkt.stationarity);
  const bool ok = status == qp::Status::solved && kkt.max() < 1e-12 && std::abs(x(0)) < 1e-12 &&
                  std::abs(x(1) - 1.0) < 1e-12;
  return ok ? 0 : 1;
}
