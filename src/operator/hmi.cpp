#include "safeteleop/operator/hmi.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "safeteleop/core/error.hpp"

namespace safeteleop::operators {

void HmiOptions::validate() const {
  require(std::isfinite(gain) && gain > 0.0, "hmi.gain", "must be finite and > 0", gain);
  require(std::isfinite(sample_time) && sample_time > 0.0, "hmi.sample_time", "must be finite and > 0",
          sample_time);
  require(std::isfinite(filter_time_constant) && filter_time_constant >= 0.0, "hmi.filter_time_constant",
          "must be finite and >= 0", filter_time_constant);
}

void StickShaping::validate(std::string_view prefix) const {
  const std::string p(prefix);
  require(std::isfinite(dead_zone) && dead_zone >= 0.0 && dead_zone <= 0.5, p + ".dead_zone",
          "must be in [0, 0.5]", dead_zone);
  require(std::isfinite(expo) && expo >= 0.0 && expo <= 1.0, p + ".expo", "must be in [0, 1]", expo);
}

double StickShaping::apply(double h) const noexcept {
  if (!std::isfinite(h)) return 0.0;
  const double magnitude = std::min(std::abs(h), 1.0);
  const double s = std::max(magnitude - dead_zone, 0.0) / (1.0 - dead_zone);
  return std::copysign((1.0 - expo) * s + expo * s * s * s, h);
}

HmiMapping::HmiMapping(const HmiOptions& options) : options_(options) {
  options_.validate();
  phi_ = options_.filter_time_constant > 0.0 ? std::exp(-options_.sample_time / options_.filter_time_constant)
                                             : 0.0;
}

Vec3 HmiMapping::map(const Vec3& handle) noexcept {
  if (!handle.allFinite()) return Vec3::Zero();
  if (options_.type == HmiMappingType::kPosition) return options_.gain * handle;
  if (!have_previous_) {
    previous_ = handle;
    have_previous_ = true;
    return Vec3::Zero();
  }
  const Vec3 raw = options_.gain * (handle - previous_) / options_.sample_time;  // (3.14) G_m = k_m s
  previous_ = handle;
  filtered_ = phi_ * filtered_ + (1.0 - phi_) * raw;
  return filtered_;
}

}  // namespace safeteleop::operators
