#include "reach_stage.hpp"

#include <algorithm>
#include <cmath>

#include "obstacle_registry.hpp"

namespace safeteleop::assist::detail {

region::BoxReachLimits box_reach_limits(const Options& options, int N) noexcept {
  region::BoxReachLimits limits;
  limits.a_lower = options.acceleration.lower;
  limits.a_upper = options.acceleration.upper;
  limits.v_lower = options.velocity.lower;
  limits.v_upper = options.velocity.upper;
  limits.Ts = 1.0 / options.rate;
  limits.steps = N;
  return limits;
}

ReachStage::ReachStage(const Options& options, const mpc::Formulation& form, int N,
                       const geometry::Ellipsoid3& input_set, const mpc::Tightening& tightening)
    : N_(N),
      Ts_(1.0 / options.rate),
      velocity_(options.velocity),
      box_filter_(form.reach_box_filter),
      tightening_(&tightening),
      input_center_(input_set.center()) {
  const auto n1 = static_cast<std::size_t>(N) + 1;
  if (form.region == mpc::RegionKind::reach) {
    reach::ForwardReachOptions fo;
    fo.Ts = Ts_;
    fo.N = N;
    // Algorithm 2, (5.2)-(5.5): the continuous-time outer ellipsoid contains every ZOH sequence's reach
    // set and is 1.36x tighter per axis than the discrete recursion (6.12)-(6.14) at 1.5 s
    // (tests/assist: ReachSetsFit), so Algorithms 3-4 are oriented by a set that fits.
    fo.form = reach::ForwardForm::kContinuous;
    Mat3 Q_u = input_set.shape();
    if (form.robustness == mpc::Robustness::deviation && !options.disturbance.shape().isZero(0.0)) {
      // outer bound of U (+) W: (1 + 1/β) Q_u + (1 + β) Q_w, β = √(tr Q_u / tr Q_w)  (6.23)-(6.26)
      const Mat3& Q_w = options.disturbance.shape();
      const double beta = std::sqrt(Q_u.trace() / std::max(1e-300, Q_w.trace()));
      Q_u = (1.0 + 1.0 / beta) * Q_u + (1.0 + beta) * Q_w;
    }
    const Mat6 Q_0 =
        form.robustness == mpc::Robustness::deviation ? options.state_uncertainty.shape() : Mat6::Zero();
    forward_.emplace(fo, Q_u, Q_0);
    sets_ = forward_->make_sets();
    // guarded with a disturbance set: the true position is the nominal one plus the tube error, so the
    // reach ellipsoids of Algorithms 3-4 are padded by the tube's position set (outer Minkowski sum,
    // trace-optimal β (6.23)-(6.26)); constant shapes, so only the centres move per cycle
    if (form.robustness == mpc::Robustness::tube && tightening.active) {
      pad_center_.assign(n1, Vec3::Zero());
      pad_shape_.assign(n1, Mat3::Zero());
      for (int k = 0; k <= N; ++k) {
        const auto i = static_cast<std::size_t>(k);
        const Mat3 Q1 = forward_->position_shape(k), Q2 = tightening.position_shape[i];
        const double t1 = std::sqrt(std::max(0.0, Q1.trace())), t2 = std::sqrt(std::max(0.0, Q2.trace()));
        pad_center_[i] = tightening.position_center[i];
        if (t1 <= 0.0 || t2 <= 0.0) {
          pad_shape_[i] = Q1 + Q2;  // one of them is a point
        } else {
          const double beta = t1 / t2;
          pad_shape_[i] = (1.0 + 1.0 / beta) * Q1 + (1.0 + beta) * Q2;
        }
      }
    }
  }
  E_.assign(n1, geometry::Ellipsoid3());
  predicted_.assign(n1, Vec3::Zero());
  box_lo_.assign(n1, Vec3::Zero());
  box_hi_.assign(n1, Vec3::Zero());
  limits_ = box_reach_limits(options, N);
}

void ReachStage::targets(const Vec6& x0, std::span<const Vec3> u_h) noexcept {
  Vec3 p = x0.head<3>(), v = x0.tail<3>();
  predicted_[0] = p;
  for (int k = 0; k < N_; ++k) {
    const Vec3 v_lo = velocity_.lower.cwiseMin(v), v_hi = velocity_.upper.cwiseMax(v);
    const Vec3 v_next = (v + Ts_ * u_h[static_cast<std::size_t>(k)]).cwiseMax(v_lo).cwiseMin(v_hi);
    p = p + 0.5 * Ts_ * (v + v_next);  // exact for the constant input (v_next - v) / Ts
    v = v_next;
    predicted_[static_cast<std::size_t>(k) + 1] = p;
  }
}

void ReachStage::update(const Vec6& x0, Diagnostics& diag) noexcept {
  if (forward_.has_value()) {
    (void)forward_->update(x0, input_center_, sets_);  // centres only; the shapes are precomputed
    for (int k = 0; k <= N_; ++k) {
      const auto i = static_cast<std::size_t>(k);
      E_[i] = forward_->position_ellipsoid(sets_, k);
      if (!pad_shape_.empty()) E_[i].set_unchecked(E_[i].center() + pad_center_[i], pad_shape_[i]);
      diag.reach_center[i] = E_[i].center();
      diag.reach_shape[i] = E_[i].shape();
    }
    diag.reach_valid = true;
  }
  if (box_filter_) {
    const mpc::Tightening& t = *tightening_;
    for (int k = 0; k <= N_; ++k) {
      const auto s = static_cast<std::size_t>(k);
      region::reachable_box(x0, limits_, k * Ts_, box_lo_[s], box_hi_[s]);
      if (t.active) {
        const Vec3 pad =
            t.position_center[s].cwiseAbs() + t.position_shape[s].diagonal().cwiseMax(0.0).cwiseSqrt();
        box_lo_[s] -= pad;
        box_hi_[s] += pad;
      }
    }
  }
}

bool ReachStage::rows_unreachable_from(const Vec6& x, const ObstacleRegistry& registry,
                                       std::span<const char> has_row,
                                       const Vec3& disturbance_bound) const noexcept {
  region::BoxReachLimits lim = limits_;
  lim.a_lower = limits_.a_lower - disturbance_bound;
  lim.a_upper = limits_.a_upper + disturbance_bound;
  lim.v_lower = Vec3::Constant(-1e30);
  lim.v_upper = Vec3::Constant(1e30);
  for (int k = 1; k <= N_; ++k) {
    Vec3 lo, hi;
    region::reachable_box(x, lim, k * Ts_, lo, hi);
    for (std::size_t i = 0; i < registry.size(); ++i) {
      if (!has_row[i] || !registry.present(i)) continue;
      if (region::undesirable_meets_box(registry.field(), static_cast<int>(i), registry.moving(i) ? k : 0, lo,
                                        hi))
        return false;
    }
  }
  return true;
}

}  // namespace safeteleop::assist::detail
