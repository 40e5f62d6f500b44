#pragma once
// Backward reach sets of the double integrator by intersections of external tight ellipsoids
// (Ch. 4.2, App. B.3 (B.23)-(B.33), closed-form integrals App. C.1 (4.6)-(4.7), (C.1)-(C.4)).
//
// Model: x' = A x + B u with x = [p; v] in R^6 (m, m/s; world frame, z-up), u in E(q_u, Q_u) in R^3
// (m/s^2), target ("undesirable") set X_f = E(q_f, Q_f) in R^6. The backward reach set of time-to-go
// tau = t_f - t is
//   W(tau) = { x : exists admissible u(.) with x(t_f) in X_f when x(t) = x }            (B.7)
//          = G(tau) Z(tau),  G(tau) = Phi(t, t_f) = [I, -tau I; 0, I],                  (B.28)-(B.29)
//   Z(tau) = E(q_f, Q_f) (+) ( - int_0^tau [s I; I] E(q_u, Q_u) ds ),  s = t_f - tau'.
// Equivalently x in W(tau)  <=>  y = [p + tau v; v] in Z(tau) (drift-free prediction of x).
// Z(tau) is the intersection over all directions l of the external ellipsoids tight along l (B.23):
//   centre q_z = q_f - [tau^2/2 q_u; tau q_u]                                             (B.30), (4.6)
//   shape  Q_z^l = (p_0 + h)(Q_f / p_0 + J (x) Q_u),  p_0 = sqrt(l^T Q_f l),               (B.31), (4.7)
//   h = int_0^tau sqrt(c1 s^2 + c2 s + c3) ds,  J = int_0^tau [s^2, s; s, 1] / sqrt(...) ds (C.3)-(C.4)
//   c1 = l_p^T Q_u l_p, c2 = 2 l_p^T Q_u l_v, c3 = l_v^T Q_u l_v.
// (The thesis orders the state as (x, v_x, y, v_y, z, v_z), hence its c_i use l_1, l_3, l_5; here the
// state is [p; v] and l = [l_p; l_v]. In (B.31) the second integral runs from t, not t_0.)
//
// Discretisation: the horizon T is split into N steps, time-to-go tau_k = k T / N, k = 0..N. Step 0 is
// the target itself (exact). An external ellipsoid stays external for any positive weights p_0, p(s)
// (Cauchy-Schwarz), so degenerate directions are regularised (p^2 += 1e-12 scale) and nearly
// velocity-only directions use a constant weight; both keep every ellipsoid external (sound).
//
// Everything is time invariant, so the tight ellipsoids of every (step, direction) are built once at
// setup (allocating); the online membership test is noexcept, allocation-free and exits at the first
// ellipsoid (or bounding box) that excludes the state.

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "safeteleop/core/types.hpp"
#include "safeteleop/geometry/ellipsoid.hpp"

namespace safeteleop::reach {

/// Integrals over s in [0, T] of R(s) = sqrt(c1 s^2 + c2 s + c3) (App. C.1, (C.3)-(C.4)):
/// h = int R, J11 = int s^2 / R, J12 = int s / R, J22 = int 1 / R.
struct RootQuadraticIntegrals {
  double h = 0.0;
  double J11 = 0.0;
  double J12 = 0.0;
  double J22 = 0.0;
};

/// Closed forms of App. C.1 for the three cases c1 > 0, (c1 = 0, c2 != 0), (c1 = c2 = 0).
/// Preconditions: c1 >= 0, T >= 0, c1 s^2 + c2 s + c3 >= 0 on [0, T]. Returns nullopt if they fail, if an
/// input is not finite, or if an integral diverges (a double root of the quadratic inside [0, T]).
/// Accurate to ~1e-12 relative when c1 T^2 >= 1e-4 (c3 + |c2| T) or c1 = 0; for smaller positive c1
/// the c1 > 0 formulas lose digits to cancellation (BackwardReach never uses them there).
[[nodiscard]] std::optional<RootQuadraticIntegrals> root_quadratic_integrals(double c1, double c2, double c3,
                                                                             double T) noexcept;

/// Shape Q_z^l (B.31)/(4.7) of the external ellipsoid of Z(tau) tight along direction l (any l != 0;
/// the length of l does not matter), with the regularised weights described above. Also returns the
/// support value sqrt(l^T Q_z^l l) / |l| along l, which equals p_0 + h (the exact support of Z - q_z)
/// up to the regularisation.
struct TightShape {
  Mat6 shape = Mat6::Zero();
  double support = 0.0;
};
[[nodiscard]] TightShape tight_external_shape(const Mat6& target_shape, const Mat3& input_shape,
                                              const Vec6& l, double time_to_go) noexcept;

/// Setup options (validated once; throw InvalidArgument naming the field).
struct BackwardReachOptions {
  double horizon = 1.5;               ///< T [s], > 0
  int steps = 45;                     ///< N >= 1; sets at tau_k = k T / N, k = 0..N
  int direction_count = 1120;         ///< directions per step (thesis: 1120), >= 1
  std::uint64_t direction_seed = 20;  ///< seed of the quasi-uniform direction set (deterministic)
  /// Directions are uniform on the unit sphere in the coordinates that whiten the reference shape
  /// M_k = Q_f + tau_k int_0^tau_k [s^2, s; s, 1] (x) Q_u ds (positions and velocities have very
  /// different scales in the undesirable set); false: uniform in raw [p; v] coordinates.
  bool whiten_directions = true;
  void validate() const;
};

/// The 2n unit axes followed by `count - 12` seeded Gaussian directions normalised to unit length
/// (first `count` of these if count < 12). Throws InvalidArgument if count < 1.
[[nodiscard]] std::vector<Vec6> unit_sphere_directions(int count, std::uint64_t seed);

/// Backward reach sets W(tau_k), k = 0..N, of one undesirable set, as intersections of
/// `direction_count` tight external ellipsoids per step. Every stored ellipsoid contains W(tau_k), so
/// "x not in the intersection" proves x cannot reach X_f at t + tau_k (soundness); the intersection
/// tends to W(tau_k) as the directions become dense.
/// The target centre can be moved at query time: the tables depend only on the shapes, so obstacles of
/// the same shape share one BackwardReach (see BrodSelector).
/// Memory: N * direction_count * 21 doubles (8.5 MB for N = 45, 1120 directions).
class BackwardReach {
 public:
  /// Throws InvalidArgument naming the field: "target.center", "target.shape" (non-finite, asymmetric,
  /// not PSD), "input.center", "input.shape", "horizon", "steps", "direction_count".
  BackwardReach(const geometry::Ellipsoid6& target, const geometry::Ellipsoid3& input,
                const BackwardReachOptions& options = {});

  [[nodiscard]] int steps() const noexcept { return steps_; }
  [[nodiscard]] int direction_count() const noexcept { return direction_count_; }
  [[nodiscard]] double horizon() const noexcept { return horizon_; }
  /// tau_k = k T / N [s].
  [[nodiscard]] double time_to_go(int k) const noexcept { return horizon_ * k / steps_; }
  [[nodiscard]] const geometry::Ellipsoid6& target() const noexcept { return target_; }
  [[nodiscard]] const geometry::Ellipsoid3& input() const noexcept { return input_; }

  /// (4.6) centre q_w(tau_k) of every tight ellipsoid of step k in state coordinates, for the target
  /// centre `target_center` (default: the constructor's).
  [[nodiscard]] Vec6 center(int k, const Vec6& target_center) const noexcept;
  [[nodiscard]] Vec6 center(int k) const noexcept { return center(k, target_.center()); }

  /// Direction l (z coordinates, unit length) of ellipsoid j of step k >= 1.
  [[nodiscard]] Vec6 direction(int k, int j) const noexcept;

  /// Tight ellipsoid j of step k in state coordinates: E(q_w, G Q_z^l G^T) (B.28)-(B.29), (4.6)-(4.7).
  /// Step 0 has one ellipsoid, the target itself (j ignored). Not for the real-time path.
  [[nodiscard]] geometry::Ellipsoid6 tight_ellipsoid(int k, int j) const;

  /// x in W(tau_k) (intersection of the step's ellipsoids, tolerance 1e-9 on the normalised
  /// distance). noexcept, allocation-free. k outside [0, N] -> false. Non-finite x -> true
  /// (conservative: "may reach").
  [[nodiscard]] bool contains(int k, const Vec6& x, const Vec6& target_center) const noexcept;
  [[nodiscard]] bool contains(int k, const Vec6& x) const noexcept {
    return contains(k, x, target_.center());
  }

  /// BROD test: smallest k in [0, N] with x in W(tau_k), or -1 if the state cannot reach the target
  /// at any sample time of the horizon. Non-finite x -> 0. noexcept, allocation-free.
  [[nodiscard]] int first_reaching_step(const Vec6& x, const Vec6& target_center) const noexcept;
  [[nodiscard]] int first_reaching_step(const Vec6& x) const noexcept {
    return first_reaching_step(x, target_.center());
  }

  /// Axis-aligned box [lo, hi] (state coordinates) containing the whole backward reach tube
  /// union_k W(tau_k) for the target centre `target_center`: the union of the per-step bounding boxes.
  /// O(N), noexcept, allocation-free; used as a one-test prefilter by BrodSelector.
  void tube_bounds(const Vec6& target_center, Vec6& lo, Vec6& hi) const noexcept;

  /// max_j (y - q_z)^T (Q_z^{l_j})^-1 (y - q_z) over all ellipsoids of step k (no early exit, no box
  /// prefilter); <= 1 means x in the intersection. For tests and diagnostics; noexcept, allocation-free.
  [[nodiscard]] double max_normalized_distance(int k, const Vec6& x,
                                               const Vec6& target_center) const noexcept;

 private:
  static constexpr int kPacked = 21;  // upper triangle of a symmetric 6x6
  [[nodiscard]] const double* step_table(int k) const noexcept {
    return inverse_shapes_.data() + static_cast<std::size_t>(k - 1) * direction_count_ * kPacked;
  }
  [[nodiscard]] Vec6 offset_z(int k, const Vec6& x, const Vec6& target_center) const noexcept;

  geometry::Ellipsoid6 target_;
  geometry::Ellipsoid3 input_;
  double horizon_ = 0.0;
  int steps_ = 0;
  int direction_count_ = 0;
  std::vector<Vec6> base_directions_;   // unit directions before whitening
  std::vector<Mat6> whitening_;         // per step k >= 1: L_k^-T (identity if not whitening)
  std::vector<double> inverse_shapes_;  // [(k-1), j, 21] packed coefficients of (Q_z^l)^-1 (2x off-diag)
  std::vector<Vec6> box_half_widths_;   // per step k >= 0: bounding box of the intersection (x coords)
  std::array<double, kPacked> target_inverse_{};  // step 0
};

/// Verdict of the exact check.
enum class ReachVerdict { kReachable, kUnreachable, kUndecided };

/// Gauge gamma = min{ t >= 0 : y - q_z in t (Z(tau) - q_z) } bracketed by certified bounds:
/// lower from a tight external ellipsoid (E_l contains Z), upper from an admissible witness point of Z
/// (a target point plus a bang-bang input) plus the residual measured in E(0, Q_f), which lies in
/// Z - q_z. x can reach the target at tau exactly when gamma <= 1.
struct GaugeResult {
  ReachVerdict verdict = ReachVerdict::kUndecided;
  double gauge_lower = 0.0;
  double gauge_upper = 0.0;
  int iterations = 0;
  Vec6 direction = Vec6::Zero();  ///< best separating / supporting direction found (z coordinates)
};

/// Exact-for-the-ellipsoidal-model reachability check, for comparison with the intersection of tight
/// ellipsoids: x reaches X_f at time-to-go tau iff the forward reach set of x (Phi x + int Phi B U)
/// meets X_f, i.e. iff no separating hyperplane exists: max_l [l^T y - rho(l | Z(tau))] <= 0.
/// Solved by the fixed point l <- (Q_z^l)^-1 (y - q_z) with certified lower/upper bounds on the gauge.
/// noexcept and allocation-free after construction; ~1-3 us per iteration.
class ExactBackwardCheck {
 public:
  /// Same validation as BackwardReach (directions are not used).
  ExactBackwardCheck(const geometry::Ellipsoid6& target, const geometry::Ellipsoid3& input,
                     const BackwardReachOptions& options = {});

  [[nodiscard]] int steps() const noexcept { return steps_; }
  [[nodiscard]] double time_to_go(int k) const noexcept { return horizon_ * k / steps_; }

  /// Gauge at step k in [0, N] (k outside -> kUndecided). With stop_at_verdict the iteration stops as
  /// soon as the bounds decide gamma <= 1 or gamma > 1; otherwise it runs until
  /// upper - lower <= rel_tol * max(1, lower) or max_iterations. Non-finite x -> kUndecided.
  [[nodiscard]] GaugeResult gauge(int k, const Vec6& x, const Vec6& target_center,
                                  bool stop_at_verdict = true, double rel_tol = 1e-9,
                                  int max_iterations = 60) const noexcept;
  [[nodiscard]] GaugeResult gauge(int k, const Vec6& x) const noexcept {
    return gauge(k, x, target_.center());
  }

  /// Smallest k whose verdict is not kUnreachable (undecided counts as reachable), or -1.
  [[nodiscard]] int first_reaching_step(const Vec6& x, const Vec6& target_center) const noexcept;
  [[nodiscard]] int first_reaching_step(const Vec6& x) const noexcept {
    return first_reaching_step(x, target_.center());
  }

 private:
  geometry::Ellipsoid6 target_;
  geometry::Ellipsoid3 input_;
  double horizon_ = 0.0;
  int steps_ = 0;
  Mat6 target_inverse_ = Mat6::Zero();  // (Q_f + reg I)^-1
};

}  // namespace safeteleop::reach
