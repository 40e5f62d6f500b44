#pragma once
// Constraint tightening of the robust (6.47) and tube (7.31) formulations, as per-row MARGINS that the
// formulation subtracts from the nominal offsets:
//
//   position row  aᵀ p[k] ≤ b   →   aᵀ p̄[k] ≤ b − m_k(a),   m_k(a) = aᵀ q_k + √(aᵀ Q_k a)      (6.44), (7.27)
//   velocity box  v̄ ≤ v_upper − m_v,  v̄ ≥ v_lower + m_v,    m_v,i = √(Q_vv)_ii (worst step)     (6.43)-(6.44)
//   input box     ū ≤ u_upper − m_u,  ū ≥ u_lower + m_u,    m_u,i = √(K S Kᵀ)_ii (tube only)    (7.27)-(7.28)
//
// where E(q_k, Q_k) is the position part of the set the true state may deviate by from the nominal at
// step k: the open-loop deviation ellipsoid (reach/deviation.hpp) for `robust`, the constant mRPI outer
// ellipsoid S (reach/mrpi.hpp) for `tube`. m_k(a) is the support function of that ellipsoid, i.e. the
// exact H-form Pontryagin difference (geometry::pontryagin_offsets) for one row.
//
// Hook for a less conservative tightening (e.g. an exact support-function tightening in
// mpc/tightening_exact.hpp): anything that can fill `Tightening` — per-step ellipsoids or directly
// the velocity/input margins — plugs in; the formulation only calls row_margin(a, k) and reads the
// box margins. Setup functions allocate; row_margin() is noexcept and allocation-free.
//
// Velocity margins are per step where the set grows with k (robust: velocity_margin_step[k]; the
// condensed QP takes one margin per stage), constant for the tube; `velocity_margin` is the worst step.
// A velocity box emptied by its margin at some step makes the QP infeasible by construction: the
// condensed builder reports it (CondensedStatus::empty_velocity_box) and the assistant says so
// (assist::Status::tightening_empty). tighten_box (inputs) collapses an emptied box to its midpoint.

#include <algorithm>
#include <cmath>
#include <vector>

#include "safeteleop/core/types.hpp"
#include "safeteleop/geometry/ellipsoid.hpp"
#include "safeteleop/reach/deviation.hpp"

namespace safeteleop::mpc {

/// (6.44) support of E(q, Q) along a: aᵀ q + √(aᵀ Q a) (≥ aᵀ q; Q PSD). noexcept.
[[nodiscard]] double ellipsoid_row_margin(const Vec3& a, const Vec3& q, const Mat3& Q) noexcept;

struct Tightening {
  bool active = false;                     ///< false: every margin is zero
  std::vector<Vec3> position_center;       ///< q_k, k = 0..N
  std::vector<Mat3> position_shape;        ///< Q_k, k = 0..N
  Vec3 velocity_margin = Vec3::Zero();     ///< m_v [m/s], the largest over the steps
  std::vector<Vec3> velocity_margin_step;  ///< m_v[k], k = 0..N; empty = velocity_margin at every step
  Vec3 input_margin = Vec3::Zero();        ///< m_u [m/s²]

  // Exact support-function margins (mpc/tightening_exact.hpp); when `exact`, row_margin is
  //   w_abs[k] sqrt(a' Q_w a) + w_signed[k] a' q_w  +  h_X0([a; x0_velocity_gain[k] a])  (if has_x0).
  bool exact = false;
  std::vector<double> w_abs, w_signed, x0_velocity_gain;  ///< per step k = 0..N
  Mat3 Q_w = Mat3::Zero();
  Vec3 q_w = Vec3::Zero();
  bool has_x0 = false;
  Mat6 Q_x0 = Mat6::Zero();
  Vec6 q_x0 = Vec6::Zero();

  [[nodiscard]] int horizon() const noexcept { return static_cast<int>(position_center.size()) - 1; }
  /// Velocity margin of step k (0 ≤ k ≤ horizon()); zero when inactive.
  [[nodiscard]] Vec3 velocity_margin_at(int k) const noexcept {
    if (!active) return Vec3::Zero();
    return velocity_margin_step.empty() ? velocity_margin : velocity_margin_step[static_cast<std::size_t>(k)];
  }
  /// m_k(a) for a row of step k (0 when inactive). Precondition 0 ≤ k ≤ horizon().
  [[nodiscard]] double row_margin(const Vec3& a, int k) const noexcept {
    if (!active) return 0.0;
    const auto i = static_cast<std::size_t>(k);
    if (!exact) return ellipsoid_row_margin(a, position_center[i], position_shape[i]);
    double m = w_abs[i] * std::sqrt(std::max(0.0, a.dot(Q_w * a))) + w_signed[i] * a.dot(q_w);
    if (has_x0) {
      Vec6 g;
      g << a, x0_velocity_gain[i] * a;
      m += g.dot(q_x0) + std::sqrt(std::max(0.0, g.dot(Q_x0 * g)));
    }
    return m;
  }
};

/// No tightening for horizon N (allocates the per-step arrays, zero).
[[nodiscard]] Tightening no_tightening(int N);
/// (6.44) Ch. 6: per-step deviation ellipsoids; velocity margin from the largest step.
[[nodiscard]] Tightening deviation_tightening(const reach::DeviationSets& sets);

/// Tightened box [lower + m, upper − m], collapsed to its midpoint where it would be empty.
void tighten_box(const Vec3& lower, const Vec3& upper, const Vec3& margin, Vec3& lower_out,
                 Vec3& upper_out) noexcept;

}  // namespace safeteleop::mpc
