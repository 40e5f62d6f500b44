#include "safeteleop/reach/forward.hpp"

#include <array>
#include <cmath>

#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/core/error.hpp"

namespace safeteleop::reach {

void ForwardReachOptions::validate() const {
  require(std::isfinite(Ts) && Ts > 0.0, "Ts", "must be finite and > 0", Ts);
  require(N >= 1, "N", "must be >= 1", N);
  require(subintervals >= 1, "subintervals", "must be >= 1", subintervals);
  minkowski.validate();
}

namespace {

/// Exact integral of Qbar_u over s = t_k - tau in [s_lo, s_hi] for the double integrator:
/// Phi(t_k, tau) B = [s I; I], so Qbar_u(s) = [s^2 Q_u, s Q_u; s Q_u, Q_u].
Mat6 integral_of_input_shape(const Mat3& Q_u, double s_lo, double s_hi) {
  Mat6 G;
  const double i2 = (s_hi * s_hi * s_hi - s_lo * s_lo * s_lo) / 3.0;
  const double i1 = 0.5 * (s_hi * s_hi - s_lo * s_lo);
  const double i0 = s_hi - s_lo;
  G.topLeftCorner<3, 3>() = i2 * Q_u;
  G.topRightCorner<3, 3>() = i1 * Q_u;
  G.bottomLeftCorner<3, 3>() = i1 * Q_u;
  G.bottomRightCorner<3, 3>() = i0 * Q_u;
  return G;
}

}  // namespace

std::vector<Mat6> forward_reach_shapes(const ForwardReachOptions& options, const Mat3& Q_u, const Mat6& Q_0,
                                       std::vector<geometry::MinkowskiInfo>* infos) {
  options.validate();
  const geometry::Ellipsoid3 input_set(Vec3::Zero(), Q_u, "Q_u");  // validates finite/symmetric/PSD
  const geometry::Ellipsoid6 initial_set(Vec6::Zero(), Q_0, "Q_0");
  const Mat3 Qu = input_set.shape();
  const Mat6 Q0 = initial_set.shape();
  const int N = options.N;
  const double Ts = options.Ts;
  const Mat6 A_d = DoubleIntegrator::A_d(Ts);
  const Mat63 B_d = DoubleIntegrator::B_d(Ts);

  std::vector<Mat6> shapes(static_cast<std::size_t>(N) + 1);
  if (infos) infos->assign(static_cast<std::size_t>(N) + 1, geometry::MinkowskiInfo{});
  shapes[0] = Q0;
  if (options.form == ForwardForm::kDiscrete) {
    const Mat6 Q_ub = B_d * Qu * B_d.transpose();  // (6.25)
    for (int k = 0; k < N; ++k) {
      const Mat6 propagated = A_d * shapes[static_cast<std::size_t>(k)] * A_d.transpose();
      const std::array<Mat6, 2> summands{propagated, Q_ub};
      Mat6 Q;
      const auto info = geometry::minkowski_sum_shape<6>(summands, options.minkowski, Q);  // (6.24)-(6.27)
      shapes[static_cast<std::size_t>(k) + 1] = Q;
      if (infos) (*infos)[static_cast<std::size_t>(k) + 1] = info;
    }
    return shapes;
  }
  // Continuous form (5.4)/(B.22) with p(.) piecewise constant on m pieces per sample interval.
  const int m = options.subintervals;
  std::vector<Mat6> summands;
  summands.reserve(static_cast<std::size_t>(N) * static_cast<std::size_t>(m) + 1);
  for (int k = 1; k <= N; ++k) {
    summands.clear();
    const double t_k = k * Ts;
    const Mat6 Phi = DoubleIntegrator::A_d(t_k);     // Phi(t_k, t_0)
    summands.push_back(Phi * Q0 * Phi.transpose());  // Qbar_0 (B.21); a zero shape is skipped
    const int pieces = k * m;
    const double h = t_k / pieces;
    for (int j = 0; j < pieces; ++j) {
      const double s_lo = j * h, s_hi = (j + 1) * h;
      // One piece: E(0, h * int Qbar_u) contains the set integral over the piece (Cauchy-Schwarz).
      summands.push_back(h * integral_of_input_shape(Qu, s_lo, s_hi));
    }
    Mat6 Q;
    const auto info = geometry::minkowski_sum_shape<6>(summands, options.minkowski, Q);
    shapes[static_cast<std::size_t>(k)] = Q;
    if (infos) (*infos)[static_cast<std::size_t>(k)] = info;
  }
  return shapes;
}

ForwardReach::ForwardReach(const ForwardReachOptions& options, const Mat3& Q_u, const Mat6& Q_0)
    : options_(options), A_d_(DoubleIntegrator::A_d(options.Ts)), B_d_(DoubleIntegrator::B_d(options.Ts)) {
  shapes_ = forward_reach_shapes(options, Q_u, Q_0, &infos_);
  position_shapes_.resize(shapes_.size());
  for (std::size_t k = 0; k < shapes_.size(); ++k) position_shapes_[k] = shapes_[k].topLeftCorner<3, 3>();
}

ReachStatus ForwardReach::update(const Vec6& x_0, const Vec3& q_u, ForwardReachSets& sets) const noexcept {
  if (sets.horizon() != options_.N) return ReachStatus::kSizeMismatch;
  if (!x_0.allFinite() || !q_u.allFinite()) return ReachStatus::kNonFiniteInput;
  // (6.12)/(B.18): q[k+1] = A_d q[k] + B_d q_u, written out for the double integrator.
  const double Ts = options_.Ts;
  const Vec3 dp = 0.5 * Ts * Ts * q_u;
  const Vec3 dv = Ts * q_u;
  Vec3 p = x_0.head<3>(), v = x_0.tail<3>();
  sets.centers_[0] = x_0;
  for (int k = 1; k <= options_.N; ++k) {
    p += Ts * v + dp;
    v += dv;
    auto& c = sets.centers_[static_cast<std::size_t>(k)];
    c.head<3>() = p;
    c.tail<3>() = v;
  }
  return ReachStatus::kOk;
}

ReachStatus ForwardReach::update(const Vec6& x_0, std::span<const Vec3> q_u,
                                 ForwardReachSets& sets) const noexcept {
  if (sets.horizon() != options_.N || q_u.size() != static_cast<std::size_t>(options_.N)) {
    return ReachStatus::kSizeMismatch;
  }
  if (!x_0.allFinite()) return ReachStatus::kNonFiniteInput;
  for (const auto& u : q_u) {
    if (!u.allFinite()) return ReachStatus::kNonFiniteInput;
  }
  sets.centers_[0] = x_0;
  for (int k = 0; k < options_.N; ++k) {
    sets.centers_[static_cast<std::size_t>(k) + 1] = A_d_ * sets.centers_[static_cast<std::size_t>(k)] +
                                                     B_d_ * q_u[static_cast<std::size_t>(k)];  // (6.12)
  }
  return ReachStatus::kOk;
}

geometry::Ellipsoid6 ForwardReach::ellipsoid(const ForwardReachSets& sets, int k) const noexcept {
  geometry::Ellipsoid6 e;
  e.set_unchecked(sets.center(k), shape(k));
  return e;
}

geometry::Ellipsoid3 ForwardReach::position_ellipsoid(const ForwardReachSets& sets, int k) const noexcept {
  geometry::Ellipsoid3 e;
  e.set_unchecked(sets.position_center(k), position_shape(k));
  return e;
}

}  // namespace safeteleop::reach
