#include "safeteleop/mpc/tightening.hpp"

#include <algorithm>
#include <cmath>

namespace safeteleop::mpc {

double ellipsoid_row_margin(const Vec3& a, const Vec3& q, const Mat3& Q) noexcept {
  const double quad = a.dot(Q * a);
  return a.dot(q) + std::sqrt(std::max(0.0, quad));  // (6.44) support function h_E(a)
}

Tightening no_tightening(int N) {
  Tightening t;
  t.position_center.assign(static_cast<std::size_t>(N) + 1, Vec3::Zero());
  t.position_shape.assign(static_cast<std::size_t>(N) + 1, Mat3::Zero());
  return t;
}

Tightening deviation_tightening(const reach::DeviationSets& sets) {
  const int N = sets.horizon();
  Tightening t = no_tightening(N);
  t.active = true;
  t.velocity_margin_step.assign(static_cast<std::size_t>(N) + 1, Vec3::Zero());
  for (int k = 0; k <= N; ++k) {
    const auto& E = sets.ellipsoid(k);
    t.position_center[static_cast<std::size_t>(k)] = E.center().head<3>();
    t.position_shape[static_cast<std::size_t>(k)] = E.shape().topLeftCorner<3, 3>();
    const Vec3 vm = E.shape().bottomRightCorner<3, 3>().diagonal().cwiseMax(0.0).cwiseSqrt() +
                    E.center().tail<3>().cwiseAbs();
    t.velocity_margin_step[static_cast<std::size_t>(k)] = vm;  // (6.44) on the velocity box of step k
    t.velocity_margin = t.velocity_margin.cwiseMax(vm);
  }
  return t;
}

void tighten_box(const Vec3& lower, const Vec3& upper, const Vec3& margin, Vec3& lower_out,
                 Vec3& upper_out) noexcept {
  for (int i = 0; i < 3; ++i) {
    const double mid = 0.5 * (lower(i) + upper(i));
    lower_out(i) = std::min(lower(i) + margin(i), mid);
    upper_out(i) = std::max(upper(i) - margin(i), mid);
  }
}

}  // namespace safeteleop::mpc
