#pragma once
// Exact support-function constraint tightening (beyond the thesis), next to the ellipsoidal one of
// tightening.hpp. The set the true state deviates by is a Minkowski sum of linear images of the
// disturbance set W = E(q_w, Q_w) (and of the initial uncertainty X0 = E(q_0, Q_0) for `robust`); the
// support function of a Minkowski sum is the SUM of the supports, so the exact margin of a row needs
// no outer ellipsoid at all:
//
//   robust (open loop, Ch. 6):  D_k = A^k X0 (+) sum_{j<k} A^(k-1-j) B W
//     h_Dk([a; 0]) = h_X0([a; k Ts a]) + sum_{m<k} h_W(c_m a),   c_m = Ts^2 (m + 1/2) > 0
//                  = h_X0([a; k Ts a]) + (k Ts)^2 / 2 · h_W(a)                         (position rows)
//     velocity:    h_X0([0; e_i]) + k Ts · h_W(e_i)
//   tube (Ch. 7):  S = sum_{m>=0} Phi^m B W,  Phi = A - B K,  K = [k_p I, k_v I]
//     h_S([a; 0]) = sum_m h_W(p_m a) = (sum_m |p_m|) sqrt(a' Q_w a) + (sum_m p_m) a' q_w
//     with the per-axis scalars p_m = [1 0] phi^m b, v_m = [0 1] phi^m b, i_m = [k_p k_v] phi^m b,
//     phi = [1 Ts; 0 1] - b [k_p k_v], b = [Ts^2/2; Ts] (the double integrator is I3 (x) (phi, b)).
//   The series is summed until its terms fall below 1e-15 of the running sum (rho(phi) < 1), and the
//   remainder is bounded by the geometric tail |t_M| rho / (1 - rho), which is added (so the margin
//   stays an upper bound of the exact one).
//
// The ellipsoidal margins of tightening.hpp are outer bounds of these (an outer ellipsoid of a
// Minkowski sum has a larger support in every direction): bench/mpc_tightening.cpp reports the ratio.
// The per-step ellipsoids of the returned Tightening stay the ellipsoidal ones (diagnostics, figures
// and the reachable-box padding use them: conservative). Setup only: allocating, throwing
// InvalidArgument naming the field.

#include <cstdint>

#include "safeteleop/geometry/ellipsoid.hpp"
#include "safeteleop/mpc/tightening.hpp"
#include "safeteleop/reach/mrpi.hpp"

namespace safeteleop::mpc {

/// `ellipsoidal` (the thesis's (6.44)/(7.27)) or `exact` (this header).
enum class TighteningKind : std::uint8_t { ellipsoidal, exact };
[[nodiscard]] const char* to_string(TighteningKind kind) noexcept;

/// Makes `t` (built by deviation_tightening for the same Ts, N, W, X0) exact for `robust`.
void make_exact_deviation(Tightening& t, double Ts, const geometry::Ellipsoid3& W,
                          const geometry::Ellipsoid6& X0);

/// True if K = [k_p I, k_v I] (to 1e-12 relative): the structure make_exact_tube needs.
[[nodiscard]] bool is_per_axis_gain(const reach::FeedbackGain& K) noexcept;

/// Makes `t` (the tube's tightening) exact for the error dynamics e+ = (A - B K) e + B w. Throws
/// InvalidArgument naming "tube.K" unless K = [k_p I, k_v I] with rho(phi) < 1.
void make_exact_tube(Tightening& t, const reach::FeedbackGain& K, double Ts, const geometry::Ellipsoid3& W);

}  // namespace safeteleop::mpc
