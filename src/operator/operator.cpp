#include "safeteleop/operator/operator.hpp"

#include <cmath>
#include <string>

#include "safeteleop/core/error.hpp"

namespace safeteleop::operators {

void AccelerationLimits::validate(std::string_view field) const {
  const std::string f(field);
  require(!lower.hasNaN(), f + ".lower", "must not be NaN", lower.transpose());
  require(!upper.hasNaN(), f + ".upper", "must not be NaN", upper.transpose());
  require((lower.array() <= upper.array()).all(), f + ".lower", "must be <= upper component-wise",
          lower.transpose());
}

void Goal::validate(std::string_view field) const {
  if (!enabled) return;
  const std::string f(field);
  require_finite(f + ".position", position_W);
  require(std::isfinite(tolerance) && tolerance > 0.0, f + ".tolerance", "must be finite and > 0", tolerance);
}

Operator::Operator(const AccelerationLimits& limits, const Goal& goal) : limits_(limits), goal_(goal) {
  limits_.validate();
  goal_.validate();
}

Vec3 Operator::command(double t, const State& observed) noexcept {
  if (!std::isfinite(t) || !observed.p_W.allFinite() || !observed.v_W.allFinite()) {
    return limits_.saturate(Vec3::Zero());
  }
  if (goal_.enabled && (observed.p_W - goal_.position_W).norm() <= goal_.tolerance) reached_ = true;
  Vec3 a = do_command(t, observed);
  if (!a.allFinite()) a.setZero();
  return limits_.saturate(a);
}

// ---------------------------------------------------------------------------------------------
ConstantOperator::ConstantOperator(const ConstantOptions& options, const AccelerationLimits& limits,
                                   const Goal& goal)
    : Operator(limits, goal), options_(options) {
  require_finite("constant.acceleration", options_.acceleration_W);
  require_finite("constant.start_time", options_.start_time);
  require(!std::isnan(options_.stop_time) && options_.stop_time > options_.start_time, "constant.stop_time",
          "must be > start_time", options_.stop_time);
}

Vec3 ConstantOperator::do_command(double t, const State& /*observed*/) noexcept {
  return (t >= options_.start_time && t < options_.stop_time) ? options_.acceleration_W : Vec3::Zero();
}

// ---------------------------------------------------------------------------------------------
ScriptOperator::ScriptOperator(std::vector<ScriptSample> samples, const AccelerationLimits& limits,
                               const Goal& goal)
    : Operator(limits, goal), samples_(std::move(samples)) {
  require(!samples_.empty(), "script", "must have at least one sample");
  for (std::size_t i = 0; i < samples_.size(); ++i) {
    const std::string f = "script[" + std::to_string(i) + "]";
    require_finite(f + ".t", samples_[i].t);
    require_finite(f + ".acceleration", samples_[i].acceleration_W);
    if (i > 0)
      require(samples_[i].t > samples_[i - 1].t, f + ".t", "must be strictly increasing", samples_[i].t);
  }
}

Vec3 ScriptOperator::do_command(double t, const State& /*observed*/) noexcept {
  const std::size_t n = samples_.size();
  if (t <= samples_.front().t) return samples_.front().acceleration_W;
  if (t >= samples_.back().t) return samples_.back().acceleration_W;
  // Find segment i with samples_[i].t <= t < samples_[i+1].t, starting from the cursor.
  if (cursor_ >= n - 1 || samples_[cursor_].t > t) cursor_ = 0;
  while (cursor_ + 1 < n - 1 && samples_[cursor_ + 1].t <= t) ++cursor_;
  const ScriptSample& a = samples_[cursor_];
  const ScriptSample& b = samples_[cursor_ + 1];
  const double s = (t - a.t) / (b.t - a.t);
  return (1.0 - s) * a.acceleration_W + s * b.acceleration_W;
}

}  // namespace safeteleop::operators
