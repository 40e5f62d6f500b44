// Exact support-function tightening; see the header for the derivation.
#include "safeteleop/mpc/tightening_exact.hpp"

#include <cmath>

#include "safeteleop/core/error.hpp"

namespace safeteleop::mpc {

const char* to_string(TighteningKind kind) noexcept {
  return kind == TighteningKind::exact ? "exact" : "ellipsoidal";
}

void make_exact_deviation(Tightening& t, double Ts, const geometry::Ellipsoid3& W,
                          const geometry::Ellipsoid6& X0) {
  require(std::isfinite(Ts) && Ts > 0.0, "Ts", "must be finite and > 0", Ts);
  const int N = t.horizon();
  require(N >= 0, "tightening.horizon", "must be >= 0", N);
  const auto n = static_cast<std::size_t>(N) + 1;
  t.active = true;
  t.exact = true;
  t.Q_w = W.shape();
  t.q_w = W.center();
  t.has_x0 = !X0.shape().isZero(0.0) || !X0.center().isZero(0.0);
  t.Q_x0 = X0.shape();
  t.q_x0 = X0.center();
  t.w_abs.assign(n, 0.0);
  t.w_signed.assign(n, 0.0);
  t.x0_velocity_gain.assign(n, 0.0);
  for (std::size_t k = 0; k < n; ++k) {
    const double tk = static_cast<double>(k) * Ts;
    t.w_abs[k] = 0.5 * tk * tk;  // sum_{m<k} Ts^2 (m + 1/2), all positive
    t.w_signed[k] = t.w_abs[k];
    t.x0_velocity_gain[k] = tk;  // A^k' [a; 0] = [a; k Ts a]
  }
  // velocity box of step k: h_X0([0; ±e_i]) + k Ts h_W(±e_i); worst step N
  t.velocity_margin_step.assign(n, Vec3::Zero());
  for (std::size_t k = 0; k < n; ++k) {
    const double tk = static_cast<double>(k) * Ts;
    for (int i = 0; i < 3; ++i) {
      const double w = std::sqrt(std::max(0.0, W.shape()(i, i))) + std::abs(W.center()(i));
      const double x0 = std::sqrt(std::max(0.0, X0.shape()(3 + i, 3 + i))) + std::abs(X0.center()(3 + i));
      t.velocity_margin_step[k](i) = tk * w + (t.has_x0 ? x0 : 0.0);
    }
  }
  t.velocity_margin = t.velocity_margin_step[static_cast<std::size_t>(N)];
}

bool is_per_axis_gain(const reach::FeedbackGain& K) noexcept {
  reach::FeedbackGain per_axis = reach::FeedbackGain::Zero();
  per_axis.leftCols<3>() = K(0, 0) * Mat3::Identity();
  per_axis.rightCols<3>() = K(0, 3) * Mat3::Identity();
  return (K - per_axis).cwiseAbs().maxCoeff() <= 1e-12 * (1.0 + K.cwiseAbs().maxCoeff());
}

void make_exact_tube(Tightening& t, const reach::FeedbackGain& K, double Ts, const geometry::Ellipsoid3& W) {
  require(std::isfinite(Ts) && Ts > 0.0, "Ts", "must be finite and > 0", Ts);
  const double k_p = K(0, 0), k_v = K(0, 3);
  require(is_per_axis_gain(K), "tube.K", "exact tightening needs K = [k_p I, k_v I]", K(0, 1));
  Eigen::Matrix2d phi;
  const Eigen::Vector2d b(0.5 * Ts * Ts, Ts);
  phi << 1.0, Ts, 0.0, 1.0;
  phi -= b * Eigen::RowVector2d(k_p, k_v);
  const double rho = phi.eigenvalues().cwiseAbs().maxCoeff();
  require(std::isfinite(rho) && rho < 1.0, "tube.K", "rho(A_d - B_d K) must be < 1", rho);
  double p_abs = 0.0, p_sum = 0.0, v_abs = 0.0, v_sum = 0.0, i_abs = 0.0, i_sum = 0.0;
  Eigen::Vector2d g = b;  // phi^m b
  for (int m = 0; m < 1000000; ++m) {
    const double p = g(0), v = g(1), in = k_p * g(0) + k_v * g(1);
    p_abs += std::abs(p), p_sum += p;
    v_abs += std::abs(v), v_sum += v;
    i_abs += std::abs(in), i_sum += in;
    g = phi * g;
    const double term = g.cwiseAbs().maxCoeff() * (1.0 + std::abs(k_p) + std::abs(k_v));
    if (term <= 1e-15 * std::max({p_abs, v_abs, i_abs})) {
      // the remaining terms decay like rho^m from here: add their geometric sum term / (1 - rho)
      const double tail = term / (1.0 - rho);
      p_abs += tail, v_abs += tail, i_abs += tail;
      break;
    }
  }
  const int N = t.horizon();
  const auto n = static_cast<std::size_t>(N) + 1;
  t.active = true;
  t.exact = true;
  t.Q_w = W.shape();
  t.q_w = W.center();
  t.has_x0 = false;
  t.w_abs.assign(n, p_abs);
  t.w_signed.assign(n, p_sum);
  t.x0_velocity_gain.assign(n, 0.0);
  for (int i = 0; i < 3; ++i) {
    const double s = std::sqrt(std::max(0.0, W.shape()(i, i)));
    t.velocity_margin(i) = v_abs * s + std::abs(v_sum * W.center()(i));
    t.input_margin(i) = i_abs * s + std::abs(i_sum * W.center()(i));
  }
}

}  // namespace safeteleop::mpc
