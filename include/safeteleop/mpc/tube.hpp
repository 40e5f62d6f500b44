#pragma once
// Ellipsoidal tube MPC (7.9)-(7.31): nominal system x̄[k+1] = A_d x̄ + B_d ū, ancillary law
//   u = ū − K (x − x̄)        (the sign that makes the thesis's K = [2.02 I, 2.81 I] stabilising,
//                              see reach/mrpi.hpp; the thesis writes u = ū + K e),
// error e = x − x̄ kept inside the mRPI outer ellipsoid S = E(q_s, Q_s) (7.12)-(7.26), and the
// nominal constraints tightened by S (position, velocity) and by K S (input), (7.27)-(7.28).
// Setup only (allocating, throwing InvalidArgument naming the field: "tube.K", "disturbance.*").

#include "safeteleop/core/types.hpp"
#include "safeteleop/geometry/ellipsoid.hpp"
#include "safeteleop/mpc/tightening.hpp"
#include "safeteleop/reach/mrpi.hpp"

namespace safeteleop::mpc {

/// The thesis's experimental gain (Ch. 7.3): K = [2.02 I, 2.81 I] (used with u = ū − K e).
[[nodiscard]] reach::FeedbackGain thesis_tube_gain() noexcept;

struct Tube {
  reach::FeedbackGain K = reach::FeedbackGain::Zero();
  geometry::Ellipsoid6 S;        ///< mRPI outer ellipsoid of the error (a point when W = {0})
  Tightening tightening;         ///< position rows by S_pp, velocity by S_vv, input by K S Kᵀ (7.27)
  double spectral_radius = 0.0;  ///< ρ(A_d − B_d K)
  /// (x − x̄) ∈ S, with a relative tolerance: whether the measured state is still inside the tube.
  [[nodiscard]] bool contains_error(const Vec6& e, double tol = 1e-9) const noexcept;
};

/// Builds the tube for sample time Ts and horizon N. A zero disturbance shape gives S = {centre}, no
/// tightening. k_epsilon: reach steps of the mRPI construction (thesis 3000).
[[nodiscard]] Tube make_tube(const reach::FeedbackGain& K, const geometry::Ellipsoid3& disturbance, double Ts,
                             int N, int k_epsilon = 3000);

}  // namespace safeteleop::mpc
