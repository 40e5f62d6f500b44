#include "safeteleop/sim/disturbance.hpp"

#include <cmath>
#include <string>

#include "safeteleop/core/error.hpp"

namespace safeteleop::sim {

DisturbanceModel parse_disturbance_model(std::string_view text, std::string_view field) {
  if (text == "none") return DisturbanceModel::kNone;
  if (text == "random") return DisturbanceModel::kRandom;
  if (text == "wind") return DisturbanceModel::kWind;
  if (text == "worst_case") return DisturbanceModel::kWorstCase;
  throw InvalidArgument(std::string(field) + ": must be none | random | wind | worst_case (got " +
                        std::string(text) + ")");
}

Disturbance::Disturbance(const DisturbanceOptions& options, WorstCaseDirection direction)
    : options_(options), direction_(std::move(direction)), rng_(options.seed) {
  require_finite("disturbance.wind", options_.wind_W);
  require(options_.model != DisturbanceModel::kWorstCase || static_cast<bool>(direction_),
          "disturbance.direction", "worst_case needs a direction callback");
  L_ = options_.set.cholesky_factor();
}

Vec3 Disturbance::sample(double t, const State& truth) noexcept {
  switch (options_.model) {
    case DisturbanceModel::kNone:
      return Vec3::Zero();
    case DisturbanceModel::kRandom:
      return sample_uniform_in_ellipsoid<3>(options_.set.center(), L_, rng_);
    case DisturbanceModel::kWind:
      return options_.wind_W;
    case DisturbanceModel::kWorstCase: {
      const Vec3 d = direction_(t, truth);
      const Mat3& Q = options_.set.shape();
      const double s = d.allFinite() ? d.dot(Q * d) : 0.0;
      if (!(s > 1e-300)) return options_.set.center();
      return options_.set.center() + Q * d / std::sqrt(s);  // argmax of d^T w over E(q_w, Q_w)
    }
  }
  return Vec3::Zero();
}

SensorNoise::SensorNoise(const SensorNoiseOptions& options) : options_(options), rng_(options.seed) {
  L_ = options_.set.cholesky_factor();
}

State SensorNoise::observe(const State& truth) noexcept {
  if (!options_.enabled) return truth;
  const Vec6 n = sample_uniform_in_ellipsoid<6>(options_.set.center(), L_, rng_);
  return {truth.p_W + n.head<3>(), truth.v_W + n.tail<3>()};
}

ObstacleMotion::ObstacleMotion(const ObstacleMotionOptions& options) : options_(options), rng_(options.seed) {
  require_finite("motion.velocity", options_.velocity_W);
  require(options_.acceleration_bound.allFinite() && options_.acceleration_bound.minCoeff() >= 0.0,
          "motion.acceleration_bound", "must be finite and >= 0", options_.acceleration_bound.transpose());
  reset();
}

void ObstacleMotion::reset() noexcept {
  d_W_.setZero();
  v_W_ = options_.velocity_W;
  a_W_.setZero();
  t_ = 0.0;
  rng_.seed(options_.seed);
}

bool ObstacleMotion::step(double dt) noexcept {
  if (!(std::isfinite(dt) && dt > 0.0)) return false;
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  for (int i = 0; i < 3; ++i) a_W_(i) = options_.acceleration_bound(i) * uniform(rng_);
  d_W_ += dt * v_W_ + 0.5 * dt * dt * a_W_;
  v_W_ += dt * a_W_;
  t_ += dt;
  return true;
}

}  // namespace safeteleop::sim
