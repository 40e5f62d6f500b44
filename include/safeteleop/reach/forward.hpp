#pragma once
// Forward reach sets of the double integrator x[k+1] = A_d x[k] + B_d u[k] (3.28), u in E(q_u, Q_u),
// x[0] in E(x_0, Q_0) (Q_0 = 0: a point), as one outer ellipsoid per sample instant t_k = k Ts,
// k = 0..N, and their projections onto position (App. C.3).
//
// Two forms (ForwardForm):
//  - kDiscrete: the zero-order-hold recursion (6.12)-(6.14) as used in Ch. 6,
//        X[k+1] = outer-MVE(A_d X[k] (+) B_d U)  (two-ellipsoid Minkowski sum (6.23)-(6.27)),
//    valid for inputs held constant over each sample interval.
//  - kContinuous: Algorithm 2 / (5.2)-(5.5), (B.18)-(B.22): the reach set at t_k of x' = A x + B u with
//    u(t) in E(q_u, Q_u) for *every* measurable u(.) (in particular any ZOH sequence), so it contains the
//    discrete sets. Q(t_k) = (p_0 + int p)(Qbar_0 / p_0 + int Qbar_u(tau) / p(tau) dtau) with p(.)
//    piecewise constant on `subintervals` pieces per sample interval; the integrals of the polynomial
//    Qbar_u(tau) = Phi(t_k,tau) B Q_u B^T Phi^T are exact, so the ellipsoid is a certified outer bound for
//    every choice of p (Cauchy-Schwarz); p is the fixed point P_{n+1} = Lambda(P_n) of (5.4)/(B.22),
//    stopped on relative volume change < minkowski.tolerance (Algorithm 2's rule). As the pieces are
//    refined this converges to (5.4) with continuous p(.).
//
// What is precomputed (constructor): every shape Q[k] (6x6) and its position block (3x3), which do not
// depend on the current state because Q_0 and Q_u are fixed. The online update() only propagates the
// centres q[k+1] = A_d q[k] + B_d q_u[k] (6.12)/(B.18) from the current state and operator-command
// centre(s): O(N) fixed-size flops, noexcept, no allocation.
//
// Units: Ts in s, positions m, velocities m/s, inputs m/s^2. State order [p_W; v_W].

#include <span>
#include <vector>

#include "safeteleop/core/types.hpp"
#include "safeteleop/geometry/ellipsoid.hpp"
#include "safeteleop/geometry/minkowski.hpp"

namespace safeteleop::reach {

enum class ForwardForm { kDiscrete, kContinuous };

struct ForwardReachOptions {
  double Ts = 0.0375;  ///< sample time [s] (1.5 s horizon at 40 Hz = 40 steps in Ch. 4-5)
  int N = 40;          ///< number of steps; sets are computed for k = 0..N
  ForwardForm form = ForwardForm::kDiscrete;
  int subintervals = 8;  ///< kContinuous: pieces of constant p(.) per sample interval (>= 1)
  geometry::MinkowskiOptions minkowski{};

  /// Throws InvalidArgument naming the field: Ts > 0 finite, N >= 1, subintervals >= 1, minkowski.*.
  void validate() const;
};

enum class ReachStatus {
  kOk,
  kNonFiniteInput,  ///< x_0 or a q_u was not finite; the output sets were not changed
  kSizeMismatch,    ///< output or input sequence sized for another horizon; nothing changed
};

/// Per-cycle output: centres of the N+1 reach ellipsoids (the shapes live in ForwardReach).
/// Create with ForwardReach::make_sets() (allocates once); update() then writes in place.
class ForwardReachSets {
 public:
  ForwardReachSets() = default;
  explicit ForwardReachSets(int N) : centers_(static_cast<std::size_t>(N) + 1, Vec6::Zero()) {}

  [[nodiscard]] int horizon() const noexcept { return static_cast<int>(centers_.size()) - 1; }
  /// Centre q[k] of the state reach ellipsoid at step k (k = 0..N).
  [[nodiscard]] const Vec6& center(int k) const noexcept { return centers_[static_cast<std::size_t>(k)]; }
  [[nodiscard]] Vec3 position_center(int k) const noexcept { return center(k).head<3>(); }

 private:
  friend class ForwardReach;
  std::vector<Vec6> centers_;
};

class ForwardReach {
 public:
  /// Q_u: input ellipsoid shape (3x3 PSD; the Löwner-John ellipsoid of the input box in use).
  /// Q_0: initial-set shape (6x6 PSD; zero = the initial state is known exactly).
  /// Throws InvalidArgument naming the field (options.*, Q_u, Q_0: non-finite, non-symmetric, not PSD).
  ForwardReach(const ForwardReachOptions& options, const Mat3& Q_u, const Mat6& Q_0 = Mat6::Zero());

  [[nodiscard]] const ForwardReachOptions& options() const noexcept { return options_; }
  [[nodiscard]] int horizon() const noexcept { return options_.N; }

  /// Precomputed shape Q[k] of the state reach ellipsoid at t_k (k = 0..N); Q[0] = Q_0.
  [[nodiscard]] const Mat6& shape(int k) const noexcept { return shapes_[static_cast<std::size_t>(k)]; }
  /// Precomputed shape of its projection onto position (top-left 3x3 block, App. C.3).
  [[nodiscard]] const Mat3& position_shape(int k) const noexcept {
    return position_shapes_[static_cast<std::size_t>(k)];
  }
  /// Diagnostics of the setup-time Minkowski computation of step k (k = 1..N; k = 0 is exact).
  [[nodiscard]] const geometry::MinkowskiInfo& setup_info(int k) const noexcept {
    return infos_[static_cast<std::size_t>(k)];
  }

  /// Output buffers sized for this horizon (allocates; call once at setup).
  [[nodiscard]] ForwardReachSets make_sets() const { return ForwardReachSets(options_.N); }

  /// Online: centres for the initial-set centre x_0 = [p; v] and a constant input centre q_u (the
  /// operator command held over the horizon, as the thesis does). noexcept, allocation-free.
  ReachStatus update(const Vec6& x_0, const Vec3& q_u, ForwardReachSets& sets) const noexcept;
  /// Online: as above with one input centre per step, q_u[k] for k = 0..N-1 (size must be N).
  ReachStatus update(const Vec6& x_0, std::span<const Vec3> q_u, ForwardReachSets& sets) const noexcept;

  /// Reach ellipsoid of step k for the centres in `sets` (fixed-size copy, allocation-free).
  [[nodiscard]] geometry::Ellipsoid6 ellipsoid(const ForwardReachSets& sets, int k) const noexcept;
  /// Its projection onto position.
  [[nodiscard]] geometry::Ellipsoid3 position_ellipsoid(const ForwardReachSets& sets, int k) const noexcept;

 private:
  ForwardReachOptions options_;
  Mat6 A_d_;
  Mat63 B_d_;
  std::vector<Mat6> shapes_;
  std::vector<Mat3> position_shapes_;
  std::vector<geometry::MinkowskiInfo> infos_;
};

/// Setup-time helper shared with the deviation sets: shapes Q[k], k = 0..N, of the reach ellipsoids of
/// x[k+1] = A_d x[k] + B_d u, u in E(., Q_u), x[0] in E(., Q_0). Throws like ForwardReach.
[[nodiscard]] std::vector<Mat6> forward_reach_shapes(const ForwardReachOptions& options, const Mat3& Q_u,
                                                     const Mat6& Q_0,
                                                     std::vector<geometry::MinkowskiInfo>* infos = nullptr);

}  // namespace safeteleop::reach
