#pragma once
// Solver-independent checks of QP answers (used by tests and the CLI; allocate, not real-time).
//
// For a DenseProblem and a candidate (x, y_eq, y, y_bounds) in the convention of dense_solver.hpp,
// with row norms ‖a_i‖ (1 for bounds, rows of zero norm count as 1):
//   primal          = max over rows of violation_i / ‖a_i‖ (equalities: |a_iᵀx − b_i| / ‖a_i‖)
//   dual            = max over inequality sides of the wrong-sign part of y_i (y_i > 0 with u_i
//                     infinite, y_i < 0 with l_i infinite) / max(1, ‖y‖∞)
//   complementarity = max_i (y_i⁺ (u_i − a_iᵀx) + y_i⁻ (a_iᵀx − l_i)) / max(1, ‖x‖∞ max(‖Hx‖∞, ‖f‖∞))
//   stationarity    = ‖Hx + f + A_eqᵀy_eq + Aᵀy + y_b‖∞ / max(1, ‖Hx‖∞, ‖f‖∞, ‖A_eqᵀy_eq + Aᵀy + y_b‖∞)
// Empty y_bounds is allowed when the problem has no bounds. Throws InvalidArgument on size mismatch.

#include "safeteleop/core/types.hpp"
#include "safeteleop/qp/problem.hpp"
#include "safeteleop/qp/settings.hpp"

namespace safeteleop::qp {

[[nodiscard]] KktResiduals kkt_residuals(const DenseProblem& problem, const VecX& x, const VecX& y_eq,
                                         const VecX& y, const VecX& y_bounds);

/// Check of a Farkas ray (y_eq, y, y_bounds) proving infeasibility:
///   residual = ‖A_eqᵀy_eq + Aᵀy + y_b‖∞ / max(1e-300, ‖y‖∞·max row norm)   (must be ≈ 0)
///   support  = b_eqᵀy_eq + Σ(u_i y_i⁺ − l_i y_i⁻) + Σ(ub_k y_k⁺ − lb_k y_k⁻), normalised by ‖y‖∞·
///              max(1, max finite |bound|) — must be < 0; +inf if a needed bound is infinite.
/// The ray proves infeasibility when residual is small and support < 0 clearly beyond residual.
struct FarkasCheck {
  double residual = 0.0;
  double support = 0.0;
  [[nodiscard]] bool proves_infeasible(double tolerance = 1e-9) const noexcept {
    return residual <= tolerance && support < -10.0 * tolerance;
  }
};
[[nodiscard]] FarkasCheck farkas_check(const DenseProblem& problem, const VecX& y_eq, const VecX& y,
                                       const VecX& y_bounds);

/// Objective ½xᵀHx + fᵀx.
[[nodiscard]] double objective(const DenseProblem& problem, const VecX& x);

/// The dense problem equivalent to an LtiChainProblem, built by simulating unit inputs:
/// H = diag(h), A row i = ∂(c_iᵀ y_{stage_i})/∂x, l, u shifted by the free response c_iᵀ Φ^{stage_i} y_0,
/// lb = wl, ub = wu, no equalities. Throws InvalidArgument on inconsistent sizes.
[[nodiscard]] DenseProblem to_dense(const LtiChainProblem& problem);

}  // namespace safeteleop::qp
