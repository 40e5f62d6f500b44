#include "safeteleop/mpc/tube.hpp"

#include <cmath>

#include "safeteleop/core/error.hpp"

namespace safeteleop::mpc {

reach::FeedbackGain thesis_tube_gain() noexcept {
  reach::FeedbackGain K = reach::FeedbackGain::Zero();
  K.leftCols<3>() = 2.02 * Mat3::Identity();
  K.rightCols<3>() = 2.81 * Mat3::Identity();
  return K;
}

bool Tube::contains_error(const Vec6& e, double tol) const noexcept {
  if (S.shape().isZero(0.0)) return (e - S.center()).norm() <= tol;
  return S.contains(e, tol);
}

Tube make_tube(const reach::FeedbackGain& K, const geometry::Ellipsoid3& disturbance, double Ts, int N,
               int k_epsilon) {
  require(N >= 1, "tube.horizon", "must be >= 1", N);
  Tube tube;
  tube.K = K;
  tube.spectral_radius = reach::closed_loop_spectral_radius(K, Ts);
  require(std::isfinite(tube.spectral_radius) && tube.spectral_radius < 1.0, "tube.K",
          "rho(A_d - B_d K) must be < 1 (u = u_bar - K (x - x_bar))", tube.spectral_radius);
  tube.tightening = no_tightening(N);
  if (disturbance.shape().isZero(0.0) && disturbance.center().isZero(0.0)) {
    tube.S = geometry::Ellipsoid6();
    return tube;
  }
  reach::MrpiOptions mo;
  mo.Ts = Ts;
  mo.k_epsilon = k_epsilon;
  mo.growth_tolerance = 1e-10;
  const reach::MrpiResult r = reach::mrpi_outer_ellipsoid(K, disturbance, mo);  // (7.12)-(7.26)
  tube.S = r.set;
  const Mat6& Q = r.set.shape();
  tube.tightening.active = true;
  for (int k = 0; k <= N; ++k) {
    tube.tightening.position_center[static_cast<std::size_t>(k)] = r.set.center().head<3>();
    tube.tightening.position_shape[static_cast<std::size_t>(k)] = Q.topLeftCorner<3, 3>();
  }
  tube.tightening.velocity_margin =
      Q.bottomRightCorner<3, 3>().diagonal().cwiseMax(0.0).cwiseSqrt() + r.set.center().tail<3>().cwiseAbs();
  const Mat3 KSK = K * Q * K.transpose();  // (7.27) input set tightened by K S
  tube.tightening.input_margin = KSK.diagonal().cwiseMax(0.0).cwiseSqrt() + (K * r.set.center()).cwiseAbs();
  return tube;
}

}  // namespace safeteleop::mpc
