#include "safeteleop/operator/human_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <Eigen/LU>

#include "safeteleop/core/error.hpp"

namespace safeteleop::operators {

// ---------------------------------------------------------------------------------------------
Path::Path(const std::vector<Vec3>& waypoints) {
  require(!waypoints.empty(), "path", "must have at least one waypoint");
  for (std::size_t i = 0; i < waypoints.size(); ++i) {
    require_finite("path[" + std::to_string(i) + "]", waypoints[i]);
    if (points_.empty() || (waypoints[i] - points_.back()).norm() > 1e-12) points_.push_back(waypoints[i]);
  }
  cumulative_.push_back(0.0);
  for (std::size_t i = 1; i < points_.size(); ++i) {
    cumulative_.push_back(cumulative_.back() + (points_[i] - points_[i - 1]).norm());
  }
}

std::size_t Path::segment(double s) const noexcept {
  // Segment i spans [cumulative_[i], cumulative_[i+1]); the last one includes its end.
  const auto it = std::upper_bound(cumulative_.begin(), cumulative_.end(), s);
  const std::size_t i = static_cast<std::size_t>(std::max<std::ptrdiff_t>(0, (it - cumulative_.begin()) - 1));
  return std::min(i, points_.size() >= 2 ? points_.size() - 2 : 0);
}

Vec3 Path::point(double s) const noexcept {
  if (points_.size() == 1) return points_.front();
  s = std::clamp(s, 0.0, length());
  const std::size_t i = segment(s);
  const double len = cumulative_[i + 1] - cumulative_[i];
  const double u = std::clamp((s - cumulative_[i]) / len, 0.0, 1.0);
  return (1.0 - u) * points_[i] + u * points_[i + 1];
}

Vec3 Path::tangent(double s) const noexcept {
  if (points_.size() == 1) return Vec3::Zero();
  const std::size_t i = segment(std::clamp(s, 0.0, length()));
  return (points_[i + 1] - points_[i]).normalized();
}

double Path::project(const Vec3& p) const noexcept {
  if (points_.size() == 1) return 0.0;
  double best = std::numeric_limits<double>::infinity();
  double s_best = 0.0;
  for (std::size_t i = 0; i + 1 < points_.size(); ++i) {
    const Vec3 d = points_[i + 1] - points_[i];
    const double u = std::clamp((p - points_[i]).dot(d) / d.squaredNorm(), 0.0, 1.0);
    const double dist = (points_[i] + u * d - p).squaredNorm();
    if (dist < best) {
      best = dist;
      s_best = cumulative_[i] + u * (cumulative_[i + 1] - cumulative_[i]);
    }
  }
  return s_best;
}

double Path::distance(const Vec3& p) const noexcept { return (point(project(p)) - p).norm(); }

// ---------------------------------------------------------------------------------------------
void PursuitOptions::validate() const {
  auto positive = [](std::string_view field, double v) {
    require(std::isfinite(v) && v > 0.0, field, "must be finite and > 0", v);
  };
  auto nonnegative = [](std::string_view field, double v) {
    require(std::isfinite(v) && v >= 0.0, field, "must be finite and >= 0", v);
  };
  require(!path.empty(), "pursuit.path", "must have at least one waypoint");
  positive("pursuit.speed", speed);
  positive("pursuit.goal_tolerance", goal_tolerance);
  positive("pursuit.sample_time", sample_time);
  positive("pursuit.hmi_gain", hmi_gain);
  nonnegative("pursuit.near_gain", near_gain);
  nonnegative("pursuit.near_preview", near_preview);
  positive("pursuit.far_gain", far_gain);
  nonnegative("pursuit.far_lag", far_lag);
  nonnegative("pursuit.far_preview", far_preview);
  positive("pursuit.error_gain", error_gain);
  nonnegative("pursuit.lead_time", lead_time);
  nonnegative("pursuit.lag_time", lag_time);
  require(lag_time > 0.0 || lead_time == 0.0, "pursuit.lead_time", "needs lag_time > 0 (proper G_e)",
          lead_time);
  positive("pursuit.nms_frequency", nms_frequency);
  positive("pursuit.nms_damping", nms_damping);
  nonnegative("pursuit.noise_std", noise_std);
  positive("pursuit.noise_bandwidth", noise_bandwidth);
  positive("pursuit.max_lead", max_lead);
  positive("pursuit.reference_acceleration", reference_acceleration);
  nonnegative("pursuit.integral_gain", integral_gain);
  positive("pursuit.integral_limit", integral_limit);
  for (std::size_t i = 0; i < path.size(); ++i)
    require_finite("pursuit.path[" + std::to_string(i) + "]", path[i]);
  require(nms_frequency * sample_time < 1.0, "pursuit.sample_time", "must be < 1 / nms_frequency",
          sample_time);
}

namespace {
Goal goal_of(const PursuitOptions& o) {
  o.validate();
  Goal g;
  g.enabled = true;
  g.position_W = o.path.back();
  g.tolerance = o.goal_tolerance;
  return g;
}
}  // namespace

PursuitOperator::PursuitOperator(const PursuitOptions& options, const AccelerationLimits& limits)
    : Operator(limits, goal_of(options)), options_(options), path_(options.path), rng_(options.seed) {
  const double T = options_.sample_time;
  // Tustin: s -> (2/T)(1 - z^-1)/(1 + z^-1).
  {  // G_f = k_f / (1 + T_f s)
    const double al = 2.0 * options_.far_lag / T;
    far_filter_.b0 = options_.far_gain / (1.0 + al);
    far_filter_.b1 = options_.far_gain / (1.0 + al);
    far_filter_.a1 = (1.0 - al) / (1.0 + al);
  }
  {  // G_e = k_e (1 + T_1 s) / (1 + T_2 s)
    const double b1 = 2.0 * options_.lead_time / T;
    const double b2 = 2.0 * options_.lag_time / T;
    equaliser_.b0 = options_.error_gain * (1.0 + b1) / (1.0 + b2);
    equaliser_.b1 = options_.error_gain * (1.0 - b1) / (1.0 + b2);
    equaliser_.a1 = (1.0 - b2) / (1.0 + b2);
  }
  {  // G_nms on x = [h, dh/dt]: x' = A x + B u
    const double w = options_.nms_frequency;
    Mat2 A;
    A << 0.0, 1.0, -w * w, -2.0 * options_.nms_damping * w;
    const Vec2 B(0.0, w * w);
    const Mat2 M = (Mat2::Identity() - 0.5 * T * A).inverse();
    nms_A_ = M * (Mat2::Identity() + 0.5 * T * A);
    nms_B_ = M * B * T;  // x[k] = A_d x[k-1] + B_d (u[k-1] + u[k]) / 2
  }
  noise_phi_ = std::exp(-options_.noise_bandwidth * T);
}

Vec3 PursuitOperator::do_command(double /*t*/, const State& observed) noexcept {
  const PursuitOptions& o = options_;
  const Vec3& p = observed.p_W;
  const Vec3& p0 = path_.waypoints().front();
  const double s_vehicle = path_.project(p);
  const double L = path_.length();
  if (!initialised_) {
    s_d_ = s_vehicle;
    v_ref_ = std::clamp(observed.v_W.dot(path_.tangent(s_d_)), 0.0, o.speed);
  } else {
    const double dv = o.reference_acceleration * o.sample_time;
    const double target =
        std::min(o.speed, std::sqrt(2.0 * o.reference_acceleration * std::max(0.0, L - s_d_)));
    v_ref_ = std::clamp(target, v_ref_ - dv, v_ref_ + dv);
    s_d_ = std::max(s_d_, std::min(s_d_ + v_ref_ * o.sample_time, s_vehicle + o.max_lead));
    s_d_ = std::min(s_d_, L);
  }
  const double s_far = s_d_ + v_ref_ * o.far_preview;
  const double s_near = s_d_ + v_ref_ * o.near_preview;
  const Vec3 far_rel = path_.point(s_far) - p0;
  const Vec3 near_velocity = s_near < L ? Vec3(v_ref_ * path_.tangent(s_near)) : Vec3::Zero();

  if (!initialised_) {
    far_filter_.start(far_rel);
    equaliser_.start(p0 + far_filter_.y_prev - p);
    rng_.seed(o.seed);
    noise_.setZero();
    integral_.setZero();
    nms_x_.row(0) = (observed.v_W / o.hmi_gain).transpose();  // handle at the position of v_0
    nms_x_.row(1).setZero();
    nms_u_prev_ = nms_x_.row(0).transpose();
    initialised_ = true;
  }

  const Vec3 far_filtered = far_filter_.step(far_rel);  // (3.10) G_f
  const Vec3 error = p0 + far_filtered - p;
  const Vec3 u_e = equaliser_.step(error);       // (3.11) G_e
  const Vec3 u_n = o.near_gain * near_velocity;  // (3.10) G_n = k_n s on the known path
  if (o.integral_gain > 0.0) {  // adaptation u_i = k_i \int e dt (forward Euler), clamped (anti-windup)
    const double step = o.integral_gain * o.sample_time;
    for (int i = 0; i < 3; ++i)
      integral_(i) = std::clamp(integral_(i) + step * error(i), -o.integral_limit, o.integral_limit);
  }
  if (o.noise_std > 0.0) {
    std::normal_distribution<double> normal(0.0, 1.0);
    const double k = o.noise_std * std::sqrt(1.0 - noise_phi_ * noise_phi_);
    for (int i = 0; i < 3; ++i) noise_(i) = noise_phi_ * noise_(i) + k * normal(rng_);
  }
  const Vec3 u = u_e + integral_ + u_n + noise_;
  const Vec3 u_avg = 0.5 * (u + nms_u_prev_);
  nms_x_ = nms_A_ * nms_x_ + nms_B_ * u_avg.transpose();  // (3.11) G_nms
  nms_u_prev_ = u;
  return o.hmi_gain * nms_x_.row(1).transpose();  // (3.14) a = k_m dh/dt
}

}  // namespace safeteleop::operators
