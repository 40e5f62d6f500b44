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
//
// Cost per call: a solve with DenseChanges::all reads each matrix once: [A_eq; A] for each column's
// nonzero row range and every row's norm (whose sums of squares are the finiteness test), H for
// finiteness and the diagonal test (a general H bitwise equal to the previous one: one memcmp; H
// refactorised only if it changed); a row's nonzero span is found when the method first uses it. What the
// caller changed since the previous solve is declared with DenseChanges (the contract below); with
// DenseChanges::vectors a solve validates only f, b_eq, l, u, lb, ub (O(n + m)) and its cost is the
// method's work: x_u, the row values over the spans, the scan, the working-set updates.

#include <cstdint>
#include <memory>

#include <Eigen/Core>

#include "safeteleop/core/types.hpp"
#include "safeteleop/qp/problem.hpp"
#include "safeteleop/qp/settings.hpp"

namespace safeteleop::qp {

/// What changed in the problem since the previous solve() of the same solver: the caller's promise.
/// It is not checked entry by entry (that would cost the pass it saves): after a false promise the
/// answer is meaningless (stale ranges, spans, norms, factorisation), but the solve stays memory-safe (the
/// sizes are checked on every call) and the next solve that declares the change is exact. Whatever is
/// declared, a solve whose sizes (n, m_eq, m) differ from the previous one's, or that follows an
/// invalid_input, reads everything (as `all`). The matrices are not copied: the solver reads the
/// caller's H, A_eq, A (those passed to this solve) in the products.
enum class DenseChanges : std::uint8_t {
  /// Anything may have changed: H, A_eq, A are analysed once each (finiteness, diagonal test, column
  /// ranges, row norms, O(n² + (m_eq + m)·n) at most); H is refactorised only if it differs from the
  /// previous one.
  all,
  /// H is identical to the previous solve's (A_eq, A and the vectors may change): H is not read.
  no_hessian,
  /// Only f, b_eq, l, u, lb, ub changed (values; the presence of lb/ub may change too): no matrix is
  /// validated or analysed, and keep_working_set keeps the whole factorisation. Implied by
  /// WarmStart::keep.
  vectors,
};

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
  /// non-finite H, f, A, A_eq, b_eq, NaN bounds, l > u, lb > ub, or H not positive definite (the
  /// matrices are checked when they are read, see DenseChanges).
  Status solve(const DenseProblem& problem, WarmStart warm_start = WarmStart::cold,
               DenseChanges changes = DenseChanges::all) noexcept;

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
