#pragma once
// Operator models: where the operator's acceleration command a_operator (the a_h of Fig. 3.1) comes
// from. One interface, `Operator::command(t, observed_state) -> a_operator` [m/s^2, world frame],
// saturated to the acceleration box of AccelerationLimits, and `reached_goal()`.
//
//   * ConstantOperator: a fixed acceleration between start_time and stop_time (zero outside).
//   * ScriptOperator:   piecewise-linear interpolation of (t_i, a_i) samples, held before the first and
//                       after the last sample.
//   * PursuitOperator (operator/human_model.hpp): the human operator model of Ch. 3 following a path.
//
// The public non-virtual command() validates its inputs (non-finite t or state -> zero command, never
// NaN), calls the private virtual do_command(), replaces a non-finite result by zero and saturates.
// It also latches reached_goal() once the observed position lies within the goal tolerance.
// Real-time contract: command() is noexcept and allocation-free. Construction throws InvalidArgument
// naming the field.

#include <limits>
#include <string_view>
#include <vector>

#include "safeteleop/core/types.hpp"

namespace safeteleop::operators {

/// Component-wise box lower <= a <= upper, m/s^2.
struct AccelerationLimits {
  Vec3 lower = Vec3::Constant(-std::numeric_limits<double>::infinity());
  Vec3 upper = Vec3::Constant(std::numeric_limits<double>::infinity());

  /// Symmetric box |a_i| <= bound_i.
  [[nodiscard]] static AccelerationLimits symmetric(const Vec3& bound) { return {-bound, bound}; }
  /// Throws InvalidArgument "<field>.lower"/".upper" if NaN, or lower > upper.
  void validate(std::string_view field = "operator.limits") const;
  [[nodiscard]] Vec3 saturate(const Vec3& a) const noexcept { return a.cwiseMax(lower).cwiseMin(upper); }
};

/// Optional goal: reached when |p - position| <= tolerance.
struct Goal {
  bool enabled = false;
  Vec3 position_W = Vec3::Zero();  ///< m
  double tolerance = 0.3;          ///< m, > 0
  void validate(std::string_view field = "goal") const;
};

class Operator {
 public:
  virtual ~Operator() = default;
  Operator(const Operator&) = delete;
  Operator& operator=(const Operator&) = delete;

  /// Operator acceleration command at time t [s] for the state the operator observes. noexcept.
  [[nodiscard]] Vec3 command(double t, const State& observed) noexcept;
  /// True once the observed position has been within the goal tolerance (false without a goal).
  [[nodiscard]] bool reached_goal() const noexcept { return reached_; }
  /// Back to the initial internal state.
  void reset() noexcept {
    reached_ = false;
    do_reset();
  }
  [[nodiscard]] const AccelerationLimits& limits() const noexcept { return limits_; }
  [[nodiscard]] const Goal& goal() const noexcept { return goal_; }

 protected:
  /// Validates the limits ("operator.limits") and goal ("goal").
  Operator(const AccelerationLimits& limits, const Goal& goal);

 private:
  [[nodiscard]] virtual Vec3 do_command(double t, const State& observed) noexcept = 0;
  virtual void do_reset() noexcept {}

  AccelerationLimits limits_;
  Goal goal_;
  bool reached_ = false;
};

struct ConstantOptions {
  Vec3 acceleration_W = Vec3::Zero();                          ///< m/s^2
  double start_time = 0.0;                                     ///< s
  double stop_time = std::numeric_limits<double>::infinity();  ///< s, > start_time
};

class ConstantOperator final : public Operator {
 public:
  /// Throws "constant.acceleration" (not finite), "constant.start_time"/"constant.stop_time".
  explicit ConstantOperator(const ConstantOptions& options, const AccelerationLimits& limits = {},
                            const Goal& goal = {});

 private:
  [[nodiscard]] Vec3 do_command(double t, const State& observed) noexcept override;
  ConstantOptions options_;
};

struct ScriptSample {
  double t = 0.0;                      ///< s
  Vec3 acceleration_W = Vec3::Zero();  ///< m/s^2
};

class ScriptOperator final : public Operator {
 public:
  /// Throws "script" (empty), "script[i].t" (not finite or not strictly increasing),
  /// "script[i].acceleration" (not finite).
  explicit ScriptOperator(std::vector<ScriptSample> samples, const AccelerationLimits& limits = {},
                          const Goal& goal = {});

 private:
  [[nodiscard]] Vec3 do_command(double t, const State& observed) noexcept override;
  void do_reset() noexcept override { cursor_ = 0; }
  std::vector<ScriptSample> samples_;
  std::size_t cursor_ = 0;  // index of the segment last used (amortised O(1) for increasing t)
};

}  // namespace safeteleop::operators
