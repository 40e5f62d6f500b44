#pragma once
// Outer ellipsoid of the minimal robust positively invariant (mRPI) set of the tube-MPC error system
// (7.10) with the feedback u = u_bar - K (x - x_bar):
//     e[k+1] = A_K e[k] + w_d[k],   A_K = A_d - B_d K,   w_d in W_d = D_d E(q_w, Q_w).
// The thesis writes u = u_bar + K e with A_K = A_d + B_d K (and A_d in (7.10), a typo), but its
// experimental K = [2.02 I, 2.81 I] is Schur stable only with the minus sign (rho(A_d - B_d K) ~ 0.955 at
// Ts = 33 ms, rho(A_d + B_d K) > 1). We therefore use A_K = A_d - B_d K; a caller with the other
// convention passes -K. Any K with rho(A_K) < 1 is accepted, others are rejected (InvalidArgument "K").
//
// Construction (7.12)-(7.26):
//  1. Reach ellipsoids of the error system from e[0] = 0 (7.16)-(7.20): E[k+1] = outer-MVE(A_K E[k] (+) W_d)
//     by the two-ellipsoid sum (7.23)-(7.25). (The thesis evaluates the continuous-time integral (7.18);
//     the error system has a sampled feedback, so the exact discrete recursion is used instead.)
//     The centre part of W_d is handled exactly: centre of the mRPI = (I - A_K)^-1 D_d q_w.
//  2. Tail bound (7.12)-(7.14), (7.21): F_inf = F_k (+) sum_{i>=k} A_K^i W_d, and
//     sum_{i>=k} A_K^i W_d in lambda^k (1 - lambda)^-1 mu E_L with E_L = E(0, Q_L) a contractive ellipsoid,
//     A_K E_L in lambda E_L. For the *shape* matrix that is A_K Q_L A_K^T <= lambda^2 Q_L; the thesis's
//     (7.22) A^T Q A <= lambda^2 Q is the same condition written for the inverse Q_L^-1 (the two are
//     equivalent: both say ||Q_L^-1/2 A_K Q_L^1/2||_2 <= lambda). Q_L solves the Stein equation
//     Q_L = (A_K / lambda_0) Q_L (A_K / lambda_0)^T + M (M = shape of W_d + small I), and the lambda used
//     is the actual contraction ||Q_L^-1/2 A_K Q_L^1/2||_2 <= lambda_0. mu = min{a : W_d - c in a E_L}
//     = sqrt(lambda_max(Q_L^-1/2 D_d Q_w D_d^T Q_L^-1/2)) (7.13).
//  3. E_s = outer-MVE(E[k] (+) lambda^k (1-lambda)^-1 mu E_L) (7.26), k = k_epsilon (thesis: 3000) or, if
//     growth_tolerance = tol > 0, the first k <= k_epsilon at which both
//       (a) E[k] has stopped changing in every direction: all eigenvalues of Q[k-1]^-1/2 Q[k] Q[k-1]^-1/2
//           lie in (1 - tol, 1 + tol) (a volume test alone is not enough: the outer-MVE recursion is not
//           monotone in volume, its growth can be ~0 or negative long before the shape has converged), and
//       (b) the tail is negligible relative to E[k]: lambda^k (1-lambda)^-1 mu sqrt(lambda_max(
//           Q[k]^-1/2 Q_L Q[k]^-1/2)) < tol, i.e. the tail ellipsoid fits in tol E[k].
//     (Thesis gain, Ts = 33 ms, tol = 1e-10: k = 1040, (b) is the binding condition, volume within 1e-7
//     of k = 3000 and no certificate scaling needed.)
//  4. Certificate: the returned set is verified to be robustly invariant, A_K E_s (+) W_d in E_s, through the
//     sufficient matrix inequality (1 + 1/b) A_K Q A_K^T + (1 + b) Q_W <= Q for the best b > 0; if it fails
//     (the recursion had not converged), E_s is scaled by the smallest alpha >= 1 that satisfies it.
//     Every step is an outer bound, so E_s contains the mRPI for any k.
// Setup only (allocates nothing large but is not real-time; ~ms for k = 3000).

#include "safeteleop/core/types.hpp"
#include "safeteleop/geometry/ellipsoid.hpp"
#include "safeteleop/geometry/minkowski.hpp"

namespace safeteleop::reach {

using FeedbackGain = Eigen::Matrix<double, 3, 6>;

struct MrpiOptions {
  double Ts = 0.033;              ///< sample time [s] (Ch. 7 experiments: 33 ms)
  int k_epsilon = 3000;           ///< number of reach steps k_eps of (7.14) (thesis: 3000); upper bound if
                                  ///< growth_tolerance > 0
  double growth_tolerance = 0.0;  ///< tol > 0: stop at the first k where the shape of E[k] changed by
                                  ///< < tol in every direction (eigenvalues of Q[k-1]^-1 Q[k] in
                                  ///< (1 - tol, 1 + tol)) AND the tail lambda^k (1-lambda)^-1 mu E_L lies
                                  ///< in tol E[k] (see 3. above); 0 = always k_epsilon steps
  double lambda = 0.0;            ///< contraction target lambda_0 in (rho(A_K), 1) for E_L; 0 = (1 + rho) / 2
  geometry::MinkowskiOptions minkowski{};

  /// Throws InvalidArgument naming the field (Ts > 0, k_epsilon >= 1, growth_tolerance >= 0,
  /// lambda in [0, 1), minkowski.*).
  void validate() const;
};

struct MrpiResult {
  geometry::Ellipsoid6 set;        ///< E_s: outer ellipsoid of the mRPI set (7.26), certified invariant
  Mat6 A_K = Mat6::Zero();         ///< A_d - B_d K
  double spectral_radius = 0.0;    ///< rho(A_K)
  Mat6 Q_L = Mat6::Zero();         ///< shape of the contractive ellipsoid E_L (7.22)
  double lambda = 0.0;             ///< contraction of E_L actually achieved (A_K E_L in lambda E_L)
  double mu = 0.0;                 ///< (7.13)
  int steps = 0;                   ///< k used
  double tail_factor = 0.0;        ///< lambda^k (1 - lambda)^-1 mu
  double invariance_scale = 1.0;   ///< alpha >= 1 applied by the certificate (1 = none needed)
  double invariance_margin = 0.0;  ///< min_b lambda_max of the certificate matrix (<= 1 certifies)
};

/// Throws InvalidArgument naming the field: "K" (not finite or rho(A_d - B_d K) >= 1, value = rho),
/// "disturbance.*" (non-finite / non-PSD), "Ts", "k_epsilon", "growth_tolerance", "lambda".
[[nodiscard]] MrpiResult mrpi_outer_ellipsoid(const FeedbackGain& K, const geometry::Ellipsoid3& disturbance,
                                              const MrpiOptions& options = {});

/// Spectral radius of A_d(Ts) - B_d(Ts) K (noexcept helper for checks and tests).
[[nodiscard]] double closed_loop_spectral_radius(const FeedbackGain& K, double Ts) noexcept;

}  // namespace safeteleop::reach
