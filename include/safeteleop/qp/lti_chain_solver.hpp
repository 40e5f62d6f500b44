#pragma once
// Structure-exploiting dual active-set solver for LtiChainProblem (see problem.hpp): the same
// algorithm and contract as DenseSolver, but every product with the constraint matrix is a chain
// simulation instead of a dense product:
//   all stage rows at x          : one forward simulation, O(N ny² + N ny nw + m ny)
//   A H⁻¹ a_j for a new row j    : one adjoint pass to stage_j + one forward simulation (H diagonal)
//   Aᵀ λ (primal from multipliers): one backward (adjoint) recursion, O(N ny² + |W| ny)
// against O(m n) per iteration for a dense method on the condensed matrix.
//
// Row values include the free response of y_0: row i is l_i ≤ c_iᵀ y_{stage_i}(x) ≤ u_i.
// Multipliers: h∘x + f + Aᵀ y + y_bounds = 0 with A the condensed (dense) stage-row matrix,
// y_i ≥ 0 on an active upper side, ≤ 0 on an active lower side; l_i = u_i rows are equalities.
// Early exit and infeasibility exactly as DenseSolver (farkas_* hold the ray; its support uses the
// bounds shifted by the free response, i.e. the dense problem of to_dense() in kkt.hpp).
// Setup allocates for the capacities; solve() is noexcept and allocation-free.

#include <memory>

#include <Eigen/Core>

#include "safeteleop/core/types.hpp"
#include "safeteleop/qp/problem.hpp"
#include "safeteleop/qp/settings.hpp"

namespace safeteleop::qp {

class LtiChainSolver {
 public:
  /// Capacities: horizon N, decision variables per stage nw, chain state ny, stage rows.
  /// Throws InvalidArgument for non-positive horizon/nw/ny, negative rows, invalid settings.
  LtiChainSolver(int horizon_capacity, int nw, int ny, int rows_capacity, const Settings& settings = {});
  ~LtiChainSolver();
  LtiChainSolver(LtiChainSolver&&) noexcept;
  LtiChainSolver& operator=(LtiChainSolver&&) noexcept;
  LtiChainSolver(const LtiChainSolver&) = delete;
  LtiChainSolver& operator=(const LtiChainSolver&) = delete;

  /// Returns invalid_input for horizon > capacity, nw/ny different from the capacities, rows beyond
  /// capacity, stage outside 1..N, non-finite data, h ≤ 0, l > u or wl > wu.
  Status solve(const LtiChainProblem& problem, WarmStart warm_start = WarmStart::cold) noexcept;

  [[nodiscard]] Eigen::Ref<const VecX> x() const noexcept;         ///< N*nw
  [[nodiscard]] Eigen::Ref<const VecX> y() const noexcept;         ///< rows, multipliers of stage rows
  [[nodiscard]] Eigen::Ref<const VecX> y_bounds() const noexcept;  ///< N*nw
  [[nodiscard]] Eigen::Ref<const VecX> farkas_y() const noexcept;
  [[nodiscard]] Eigen::Ref<const VecX> farkas_y_bounds() const noexcept;
  [[nodiscard]] const Info& info() const noexcept;
  [[nodiscard]] Status status() const noexcept { return info().status; }

  [[nodiscard]] const Settings& settings() const noexcept;
  void set_settings(const Settings& settings);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace safeteleop::qp
