#pragma once
// Dense dual active-set QP solver (Goldfarb–Idnani family, DAQP-style LDLᵀ of the active-set dual
// Hessian M_WW = A_W H⁻¹ A_Wᵀ with add/remove updates):
//
//   min_x ½ xᵀ H x + fᵀ x   s.t.  A_eq x = b_eq,   l ≤ A x ≤ u,   lb ≤ x ≤ ub,   H ≻ 0.
//
// Multiplier convention (as OSQP): Hx + f + A_eqᵀ y_eq + Aᵀ y + y_bounds = 0, with y_i ≥ 0 when the
// upper side u_i is active, y_i ≤ 0 when the lower side l_i is active, 0 otherwise.
// Rows with l_i = u_i (and bounds lb_k = ub_k) are equalities (free-sign multipliers).
// A diagonal H is detected and uses an O(n) H⁻¹; bounds are unit rows (no n-vector products).
// Linearly dependent active rows are never put in the working set: a dependent violated row swaps
// with a blocking row, or proves infeasibility; a dependent satisfied row (duplicate, redundant
// equality) keeps multiplier 0.
//
// Early exit: the iterates are dual feasible but primal infeasible until the end. On
// max_iterations / time_limit the solver returns that status with the last iterate x(), y()
// (NOT a primal-feasible point); callers must not apply it as if it were solved.
// Infeasible: status infeasible and farkas_*() hold a ray (y_eq, y, y_bounds) with
// A_eqᵀy_eq + Aᵀy + y_bounds = 0 (up to round-off) and support b_eqᵀy_eq + Σ(u_i y_i⁺ − l_i y_i⁻) +
// Σ(ub_k y_k⁺ − lb_k y_k⁻) < 0 (see kkt.hpp: farkas_check).
//
// Setup (constructor) allocates for the capacities; solve() is noexcept and allocation-free for any
// problem with n ≤ n_capacity, m_eq ≤ m_eq_capacity, m ≤ m_capacity.

#include <memory>

#include <Eigen/Core>

#include "safeteleop/core/types.hpp"
#include "safeteleop/qp/problem.hpp"
#include "safeteleop/qp/settings.hpp"

namespace safeteleop::qp {

class DenseSolver {
 public:
  /// Throws InvalidArgument for negative capacities or n_capacity = 0, or invalid settings.
  DenseSolver(int n_capacity, int m_eq_capacity, int m_capacity, const Settings& settings = {});
  ~DenseSolver();
  DenseSolver(DenseSolver&&) noexcept;
  DenseSolver& operator=(DenseSolver&&) noexcept;
  DenseSolver(const DenseSolver&) = delete;
  DenseSolver& operator=(const DenseSolver&) = delete;

  /// Solves `problem`. Empty lb/ub mean no variable bounds; empty A_eq/A mean none.
  /// Returns invalid_input (and changes nothing else) for sizes beyond capacity, inconsistent sizes,
  /// non-finite H, f, A, A_eq, b_eq, NaN bounds, l > u, lb > ub, or H not positive definite.
  Status solve(const DenseProblem& problem, WarmStart warm_start = WarmStart::cold) noexcept;

  [[nodiscard]] Eigen::Ref<const VecX> x() const noexcept;         ///< n
  [[nodiscard]] Eigen::Ref<const VecX> y_eq() const noexcept;      ///< m_eq
  [[nodiscard]] Eigen::Ref<const VecX> y() const noexcept;         ///< m, multipliers of l ≤ Ax ≤ u
  [[nodiscard]] Eigen::Ref<const VecX> y_bounds() const noexcept;  ///< n (zeros if no bounds)
  /// Farkas ray of the last infeasible solve (zeros otherwise), same layout as the multipliers.
  [[nodiscard]] Eigen::Ref<const VecX> farkas_y_eq() const noexcept;
  [[nodiscard]] Eigen::Ref<const VecX> farkas_y() const noexcept;
  [[nodiscard]] Eigen::Ref<const VecX> farkas_y_bounds() const noexcept;
  [[nodiscard]] const Info& info() const noexcept;
  [[nodiscard]] Status status() const noexcept { return info().status; }

  [[nodiscard]] const Settings& settings() const noexcept;
  /// Throws InvalidArgument if `settings` is invalid.
  void set_settings(const Settings& settings);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace safeteleop::qp
