#pragma once
// Exact solver for the tiny separating-plane QPs of the safe-region algorithms:
//
//   min_a ½‖a − a0‖²   s.t.   G a ≤ h,     a ∈ R^D   (D = 2, 3 or 6; any number m of rows)
//
// (4.24) SVM plane between a point p and obstacle vertices v_j:
//   min aᵀa  s.t.  aᵀp + η ≥ 1,  aᵀv_j + η ≤ 0.  For a fixed a the η-interval is
//   [1 − aᵀp, −max_j aᵀv_j], non-empty iff aᵀ(p − v_j) ≥ 1 ∀j; so the problem is the min-norm
//   problem with rows g_j = −(p − v_j), h_j = −1. At the optimum the interval is a single point;
//   we return η = −max_j aᵀv_j (the plane touches the obstacle, (4.23)). It is the dual of the
//   point-to-hull distance: a* = (p − x*)/‖p − x*‖², x* the point of conv{v_j} nearest to p.
//   Infeasible iff p ∈ conv{v_j} (including its boundary).
// (5.8) plane in the reach-set frame (η fixed to 1):
//   min aᵀa  s.t.  aᵀy_t + 1 ≥ 0,  aᵀv_j + 1 ≤ 0.
//
// Method: Goldfarb–Idnani dual active set with H = I (so J = Q of the active-normal QR), with
// Givens updates of the D×D orthogonal factor and the triangular factor. Deterministic (no
// randomisation), exact up to rounding, finite: each full step increases the dual objective.
// The workspace is O(D²) on the stack: the call is noexcept and allocation-free for any m.
// Pass G as a column-major m×D matrix (a row-major argument would be copied into a temporary).
//
// Failure modes (status, never an exception, never NaN in `a`):
//   kInfeasible    — a Farkas certificate y ≥ 0 with Gᵀy = 0, hᵀy < 0 is returned on the rows
//                    `active[0..active_count)` (multipliers = y, the entering row has y = 1);
//   kMaxIterations — iteration bound hit (degenerate cycling); `a` is the last dual-feasible iterate;
//   kInvalidInput  — non-finite data or mismatched sizes.

#include <array>

#include <Eigen/Core>

#include "safeteleop/core/types.hpp"

namespace safeteleop::qp {

enum class MinNormStatus { kSolved, kInfeasible, kMaxIterations, kInvalidInput };

[[nodiscard]] const char* to_string(MinNormStatus status) noexcept;

struct MinNormOptions {
  int max_iterations = 200;  ///< bound on active-set changes (adds + drops)
  /// A row counts as violated when (g_iᵀa − h_i)/‖g_i‖ > tolerance · (1 + |h_i|/‖g_i‖).
  double tolerance = 1e-11;
};

template <int D>
struct MinNormResult {
  Vec<D> a = Vec<D>::Zero();  ///< minimiser (zero unless kSolved / kMaxIterations)
  MinNormStatus status = MinNormStatus::kInvalidInput;
  int iterations = 0;               ///< active-set changes
  int active_count = 0;             ///< number of entries used in `active` / `multipliers`
  std::array<int, D + 1> active{};  ///< row indices of the active set (or of the Farkas certificate)
  /// KKT multipliers λ ≥ 0 of the active rows: a − a0 + Σ λ_i g_i = 0 (kSolved), or the Farkas
  /// certificate y (kInfeasible).
  std::array<double, D + 1> multipliers{};
};

/// min ½‖a − a0‖² s.t. G a ≤ h. G: m×D (column-major), h: m. Rows with g_i = 0 are checked as
/// 0 ≤ h_i (infeasible with certificate y = e_i otherwise).
template <int D>
[[nodiscard]] MinNormResult<D> solve_min_norm(
    const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, D>>& G, const Eigen::Ref<const VecX>& h,
    const Vec<D>& a0, const MinNormOptions& options = {}) noexcept;

/// Same with a0 = 0: min ½‖a‖² s.t. G a ≤ h.
template <int D>
[[nodiscard]] MinNormResult<D> solve_min_norm(
    const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, D>>& G, const Eigen::Ref<const VecX>& h,
    const MinNormOptions& options = {}) noexcept {
  return solve_min_norm<D>(G, h, Vec<D>::Zero(), options);
}

/// A separating plane {x : aᵀx + η = 0}; the safe side is aᵀx + η ≥ 0.
template <int D>
struct SeparatingPlane {
  Vec<D> a = Vec<D>::Zero();
  double eta = 0.0;
  MinNormStatus status = MinNormStatus::kInvalidInput;
  int iterations = 0;
};

/// (4.24) Hard-margin SVM plane between `point` and the vertices (columns of `vertices`, D×n):
/// aᵀpoint + η ≥ 1, aᵀv_j + η ≤ 0 with minimal ‖a‖; η = −max_j aᵀv_j. The distance from the
/// point to the hull is 1/‖a‖. kInfeasible when the point lies in the hull of the vertices.
template <int D>
[[nodiscard]] SeparatingPlane<D> svm_separating_plane(
    const Vec<D>& point, const Eigen::Ref<const Eigen::Matrix<double, D, Eigen::Dynamic>>& vertices,
    const MinNormOptions& options = {}) noexcept;

/// (5.8) Plane in the mapped reach-set frame with η = 1: aᵀtarget + 1 ≥ 0, aᵀv_j + 1 ≤ 0, minimal
/// ‖a‖ (the plane farthest from the origin that keeps the origin and the target on its safe side).
/// kInfeasible when no such plane exists (origin in the hull, or the hull between the origin and
/// the target): Algorithm 4 then falls back to (5.9).
template <int D>
[[nodiscard]] SeparatingPlane<D> reach_separating_plane(
    const Vec<D>& target, const Eigen::Ref<const Eigen::Matrix<double, D, Eigen::Dynamic>>& vertices,
    const MinNormOptions& options = {}) noexcept;

}  // namespace safeteleop::qp
