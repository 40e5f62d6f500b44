#pragma once
// HMI mapping (Sec. 3.3) from the measured handle/stick displacement h [m or normalised deflection] to
// the acceleration command a_operator [m/s^2], per axis.
//
//   kVelocity (the thesis's choice, (3.14)): G_m(s) = k_m s, a = k_m dh/dt: the *velocity* of the
//     handle commands acceleration, so the vehicle velocity follows the handle position
//     (v = k_m h + const) and operator + G_m + double integrator behave like the single integrator of
//     the crossover model (3.12)-(3.13). Discretised by the backward difference
//     a[k] = k_m (h[k] - h[k-1]) / T (exact for a ramp: ramp in -> constant out), optionally followed by
//     a first-order low-pass of time constant T_d (exact discretisation) against measurement noise;
//     with T_d > 0 the mapping is k_m s / (1 + T_d s).
//   kPosition (conventional spring-centred joystick): a = k_p h, the deflection commands acceleration
//     directly. Simpler, but the operator then faces a double integrator and must supply lead
//     (the mapping the thesis argues against in Sec. 3.3); provided for joystick users.
//
// Call map() once per sample period T (the first call returns zero for kVelocity). noexcept,
// allocation-free; a non-finite handle sample yields a zero command and is not stored.

#include <string_view>

#include "safeteleop/core/types.hpp"

namespace safeteleop::operators {

enum class HmiMappingType { kVelocity, kPosition };

struct HmiOptions {
  HmiMappingType type = HmiMappingType::kVelocity;
  double gain = 10.0;               ///< k_m [1/s] (velocity) or k_p [m/s^2 per unit] (position)
  double sample_time = 1e-3;        ///< T, s
  double filter_time_constant = 0;  ///< T_d, s (>= 0), velocity type only
  /// Throws InvalidArgument naming "hmi.<field>".
  void validate() const;
};

/// Shaping of a stick's normalised deflection h in [-1, 1] per axis before the mapping (game controllers,
/// RC sticks, MANUAL_CONTROL): a dead zone around the centre, then RC-style expo
///   d = dead_zone, s = sign(h) max(|h| − d, 0) / (1 − d),  h' = (1 − expo) s + expo s³,
/// continuous, odd, monotone, |h'| <= 1 (inputs beyond ±1 are clipped). noexcept; NaN gives 0.
struct StickShaping {
  double dead_zone = 0.05;  ///< in [0, 0.5]
  double expo = 0.0;        ///< in [0, 1]: 0 = linear, 1 = cubic
  /// Throws InvalidArgument naming "<prefix>.dead_zone" / "<prefix>.expo".
  void validate(std::string_view prefix = "stick") const;
  [[nodiscard]] double apply(double h) const noexcept;
  [[nodiscard]] Vec3 apply(const Vec3& h) const noexcept {
    return {apply(h.x()), apply(h.y()), apply(h.z())};
  }
};

class HmiMapping {
 public:
  explicit HmiMapping(const HmiOptions& options = {});
  /// Acceleration command for the current handle displacement.
  [[nodiscard]] Vec3 map(const Vec3& handle) noexcept;
  void reset() noexcept {
    have_previous_ = false;
    filtered_.setZero();
  }
  [[nodiscard]] const HmiOptions& options() const noexcept { return options_; }

 private:
  HmiOptions options_;
  double phi_ = 0.0;  // exp(-T / T_d)
  Vec3 previous_ = Vec3::Zero();
  Vec3 filtered_ = Vec3::Zero();
  bool have_previous_ = false;
};

}  // namespace safeteleop::operators
