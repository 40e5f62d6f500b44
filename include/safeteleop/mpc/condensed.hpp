#pragma once
// Condensed MPC QP of the double integrator (4.25)/(5.16)/(7.3), decision variables the inputs
// x = [u[0]; …; u[N-1]] ∈ R^{3N} (accelerations, m/s²), state y = [p; v] (m, m/s, world frame):
//
//   min  Σ_k (u[k] − u_h[k])ᵀ R[k] (u[k] − u_h[k])                       (4.25a), R[k] diagonal > 0
//   s.t. y[k+1] = A_d y[k] + B_d u[k],  y[0] = x0                         (4.25b), (3.28)
//        u_lower ≤ u[k] ≤ u_upper,        k = 0 … N−1                     (4.26)-(4.27), variable bounds
//          (optionally u[0] in a box of its own: first_input_box, e.g. the safety filter's pinned command)
//        v_lower + m_v[k] ≤ v[k] ≤ v_upper − m_v[k],  k = 1 … N         (4.28), (6.44) per-step margins
//        A_p[k] p[k] ≤ b_p[k],            k = 1 … N  (per-step half-spaces) (5.16d)
//        v[N] = 0                          if terminal_zero_velocity        (7.3c) (replaces the box at N)
//
// In the solver's form ½xᵀHx + fᵀx: H = 2 diag(R), f = −2 R u_h, so the QP objective plus the
// constant Σ u_hᵀ R u_h equals the MPC cost (4.25a).
//
// Produced as a qp::LtiChainProblem (Φ = A_d, Γ = B_d, y0 = x0, nw = 3, ny = 6) and, on request, as
// the equivalent qp::DenseProblem (rows obtained by simulating unit inputs; l, u shifted by the free
// response of x0; lb, ub = input box; no A_eq: the terminal rows are l = u = 0 rows of A).
//
// Row order, for each stage k = 1 … N: the 3 velocity rows (x, y, z), then the half-spaces of step k.
// Row normalisation: every stage row is divided by its Euclidean norm in u-space (the norm of the
// corresponding row of the dense matrix), so the dense rows have unit norm and a violation is in the
// units of u (m/s²):  velocity row at stage k: ‖·‖ = Ts √k;  position row a at stage k:
// ‖·‖ = ‖a‖ Ts² √(Σ_{i=1..k} (i − ½)²) = ‖a‖ Ts² √(k (4k² − 1)/12). (Position rows scale like Ts²;
// unnormalised they would be ~1e-3 of the velocity rows.) row_scale() returns the divisor of each row.
//
// Setup (constructor) allocates for the capacity (horizon N, max half-spaces per step M); the
// per-cycle build() is noexcept and allocation-free and returns a status (invalid_input for
// non-finite data, Ts ≤ 0, R ≤ 0, lower > upper, zero half-space normals, counts outside 0 … M).

#include <cstdint>

#include <Eigen/Core>

#include "safeteleop/core/types.hpp"
#include "safeteleop/qp/problem.hpp"

namespace safeteleop::mpc {

struct CondensedQpCapacity {
  int horizon = 50;                  ///< N (number of inputs), > 0
  int max_halfspaces_per_step = 10;  ///< M, ≥ 0
  void validate() const;             ///< throws InvalidArgument naming the field
};

/// ok; invalid_input (non-finite or inconsistent data); empty_velocity_box: the per-step velocity margin
/// m_v[k] leaves no velocity at some stage (lower + m > upper − m), so no plan exists (Ch. 6, large W).
enum class CondensedStatus : std::uint8_t { ok, invalid_input, empty_velocity_box };
[[nodiscard]] const char* to_string(CondensedStatus status) noexcept;

/// Inputs of one cycle. Sized by the builder's constructor; write the entries in place.
struct CondensedQpData {
  double Ts = 1.0 / 30.0;                               ///< sample time, s
  Vec6 x0 = Vec6::Zero();                               ///< [p0; v0] at the start of the horizon
  Eigen::Matrix<double, 3, Eigen::Dynamic> u_operator;  ///< 3×N, u_h[k], m/s²
  Eigen::Matrix<double, 3, Eigen::Dynamic> weights;     ///< 3×N, diagonal of R[k] (> 0)
  Vec3 input_lower = Vec3::Constant(-2.0);              ///< (4.27) −b_u[0:3]
  Vec3 input_upper = Vec3::Constant(2.0);               ///< (4.27) b_u[3:6]
  Vec3 velocity_lower = Vec3::Constant(-1.5);           ///< (4.28) ±kInfinity for none
  Vec3 velocity_upper = Vec3::Constant(1.5);
  /// 3×N, column k−1: margin m_v[k] ≥ 0 [m/s] subtracted from both sides of the velocity box at stage k
  /// ((6.44) per step; zero = nominal). Not applied to the terminal row v[N] = 0.
  Eigen::Matrix<double, 3, Eigen::Dynamic> velocity_margin;
  /// When true, u[0] is bounded by [first_input_lower, first_input_upper] instead of the input box
  /// (equal bounds pin it); u[1 … N−1] keep the input box.
  bool first_input_box = false;
  Vec3 first_input_lower = Vec3::Zero();
  Vec3 first_input_upper = Vec3::Zero();
  bool terminal_zero_velocity = false;  ///< (7.3c)
  /// Half-spaces of step k (1 … N) are rows (k−1)·M … (k−1)·M + count[k−1] − 1: a_jᵀ p[k] ≤ b_j.
  Eigen::Matrix<double, Eigen::Dynamic, 3> halfspace_A;  ///< (N·M)×3
  VecX halfspace_b;                                      ///< N·M
  Eigen::VectorXi halfspace_count;                       ///< N, each in 0 … M

  /// R[k] = w I for all k.
  void set_constant_weights(double w) noexcept { weights.setConstant(w); }
  /// (7.4) R[k] = (first + (last − first) k/(N−1)) I, e.g. 1000 → 1.
  void set_falling_weights(double first, double last) noexcept;
};

/// Where a stage row comes from (for inspection and tests).
enum class RowKind : std::uint8_t { velocity, terminal_velocity, halfspace };

class CondensedDoubleIntegratorQp {
 public:
  /// Allocates every buffer for the capacity. Throws InvalidArgument for a bad capacity.
  explicit CondensedDoubleIntegratorQp(const CondensedQpCapacity& capacity);

  [[nodiscard]] const CondensedQpCapacity& capacity() const noexcept { return capacity_; }
  [[nodiscard]] CondensedQpData& data() noexcept { return data_; }
  [[nodiscard]] const CondensedQpData& data() const noexcept { return data_; }

  /// Fills chain() from data(); noexcept, allocation-free. On invalid_input chain() is unchanged.
  [[nodiscard]] CondensedStatus build() noexcept;

  /// The LtiChainProblem of the last successful build().
  [[nodiscard]] const qp::LtiChainProblem& chain() const noexcept { return chain_; }

  /// The equivalent dense problem of the last successful build() (unit-input simulation).
  /// Allocation-free when `out` already has the sizes of a previous call with the same row count.
  void to_dense(qp::DenseProblem& out) const;

  /// Divisor applied to stage row i (its u-space norm before normalisation), i < chain().rows.
  [[nodiscard]] double row_scale(int i) const noexcept { return row_scale_(i); }
  [[nodiscard]] RowKind row_kind(int i) const noexcept { return static_cast<RowKind>(row_kind_(i)); }
  /// Velocity component (0…2) or index j of the half-space within its step.
  [[nodiscard]] int row_index(int i) const noexcept { return row_index_(i); }

 private:
  CondensedQpCapacity capacity_;
  CondensedQpData data_;
  qp::LtiChainProblem chain_;
  VecX row_scale_;
  Eigen::VectorXi row_kind_;
  Eigen::VectorXi row_index_;
};

}  // namespace safeteleop::mpc
