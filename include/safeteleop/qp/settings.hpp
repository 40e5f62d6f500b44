#pragma once
// Settings, status and per-solve information shared by the QP solvers of qp/.

#include <cstdint>

namespace safeteleop::qp {

/// Outcome of one solve() call. Only `solved` means x() is the exact optimum (to tolerances).
enum class Status : std::uint8_t {
  solved,          ///< KKT point found: primal feasible, multipliers of the right sign
  infeasible,      ///< primal infeasible; farkas() holds a verified dual ray
  max_iterations,  ///< iteration bound hit; x() is the last (dual feasible, maybe primal infeasible) iterate
  time_limit,      ///< time budget hit; x() as for max_iterations
  infeasible_unverified,  ///< the method indicated infeasibility (a null direction or a diverging dual) but
                          ///< no ray passed the solver's own Farkas test (precision lost to huge
                          ///< multipliers): neither answer nor certificate. x() as for max_iterations;
                          ///< farkas_*() hold the last (unverified) candidate
  invalid_input,          ///< sizes beyond capacity, non-finite data, l > u, lb > ub, H not positive definite
  not_solved,             ///< no solve yet
};

/// Short lower-case name ("solved", "infeasible", ...); never null.
[[nodiscard]] const char* to_string(Status status) noexcept;

/// How solve() starts.
enum class WarmStart : std::uint8_t {
  cold,              ///< empty working set
  keep_working_set,  ///< start from the previous working set, refactorised for the new data (any data may
                     ///< change). LtiChainSolver: working rows exactly equal to the previous solve's (and
                     ///< h, Φ, Γ unchanged) keep their factorisation and multipliers; changed ones are
                     ///< re-added
  keep,              ///< keep working set AND factorisation. Precondition: only f, l, u, b_eq, lb, ub
                     ///< (LtiChain: f, wl, wu, l, u, y0) changed since the previous solve of this solver.
};

/// Plain settings struct; validate() throws InvalidArgument naming the bad field.
struct Settings {
  int max_iterations = 2000;        ///< bound on active-set changes per solve
  double time_limit_us = 0.0;       ///< wall-clock budget per solve in µs; 0 = no limit
  double primal_tolerance = 1e-10;  ///< allowed violation of a row normalised to ‖a_i‖ = 1 (units of x)
  double dual_tolerance = 1e-12;  ///< multipliers above -dual_tolerance·max(1,‖λ‖∞) count as non-negative
  double singular_tolerance = 1e-11;  ///< relative LDLᵀ pivot below which an added row is linearly dependent
  /// When the most violated row is a variable bound, also add every other violated bound (λ = 0,
  /// dependent ones skipped); those the next KKT solves give a negative multiplier leave again, O(|W|²)
  /// each. Saves one simulation and one scan of every row per bound when a plan is pushed onto its
  /// input box over many stages. false: one row per iteration (the textbook method). Same answer.
  bool batch_violated_bounds = true;
  /// LtiChainSolver: when Φ = [I, aI; 0, I] and Γ = [bI; cI] (the 3-axis double integrator, ny = 6,
  /// nw = 3, exact comparison), the chain simulations run per axis (9 multiplications per stage instead
  /// of 54 for the dense 6×6 and 6×3 products). false: dense products. Same answer up to round-off.
  /// DenseSolver ignores it.
  bool chain_axis_kernels = true;
  /// When a solve ends infeasible but neither candidate ray verifies (a dual that diverged through nearly
  /// dependent rows the pivot test accepted), solve once more from a cold start with singular_tolerance
  /// multiplied by this factor, within what is left of time_limit_us: the nearly dependent rows then count
  /// as dependent and the exact null-direction ray is found. 1 = no retry (infeasible_unverified at once).
  /// Measured: the one unverified case of the qp tests under clang (a diverged dual at |λ| = 2e25)
  /// verifies with factors 10 to 1e5. >= 1.
  double unverified_retry_singular_factor = 1e3;
  void validate() const;
};

/// Relative KKT residuals of an answer (see kkt.hpp for the exact definitions).
struct KktResiduals {
  double primal = 0.0;           ///< max violation of rows normalised to unit norm
  double dual = 0.0;             ///< max wrong-sign multiplier / max(1, ‖y‖∞)
  double complementarity = 0.0;  ///< max |y_i|·slack_i / max(1, ‖x‖∞·max(‖Hx‖∞, ‖f‖∞))
  double stationarity = 0.0;  ///< ‖Hx + f + Aᵀy‖∞ / max(1, ‖Hx‖∞, ‖f‖∞, ‖Aᵀy‖∞)
  [[nodiscard]] double max() const noexcept;
};

/// Information about the last solve.
struct Info {
  Status status = Status::not_solved;
  int iterations = 0;          ///< active-set changes (additions + removals)
  int active_constraints = 0;  ///< size of the final working set (including equalities)
  double objective = 0.0;      ///< ½xᵀHx + fᵀx at the returned x
  double solve_us = 0.0;       ///< wall-clock time of solve(), µs
  bool axis_kernels =
      false;  ///< LtiChainSolver: the per-axis chain kernels ran (Settings::chain_axis_kernels)
};

}  // namespace safeteleop::qp
