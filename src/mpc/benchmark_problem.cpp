#include "safeteleop/mpc/benchmark_problem.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/core/error.hpp"

namespace safeteleop::mpc {

namespace {

constexpr double kPathAmplitudeY = 0.25;  // m
constexpr double kPathWavelengthY = 6.0;  // m
constexpr double kPathHeight = 1.0;       // m
constexpr double kPathAmplitudeZ = 0.15;  // m
constexpr double kPathWavelengthZ = 9.0;  // m
constexpr double kObstacleSpacing = 0.8;  // m along x between obstacle slots
constexpr double kSearchWindow = 6.0;     // m along x searched for nearest obstacles

double path_y(double x) noexcept {
  return kPathAmplitudeY * std::sin(2.0 * std::numbers::pi * x / kPathWavelengthY);
}
double path_z(double x) noexcept {
  return kPathHeight + kPathAmplitudeZ * std::sin(2.0 * std::numbers::pi * x / kPathWavelengthZ);
}
double path_dy(double x) noexcept {
  const double w = 2.0 * std::numbers::pi / kPathWavelengthY;
  return kPathAmplitudeY * w * std::cos(w * x);
}
double path_dz(double x) noexcept {
  const double w = 2.0 * std::numbers::pi / kPathWavelengthZ;
  return kPathAmplitudeZ * w * std::cos(w * x);
}

Vec3 clip(const Vec3& u, const Vec3& lo, const Vec3& hi) noexcept { return u.cwiseMax(lo).cwiseMin(hi); }

}  // namespace

BenchmarkProblemOptions BenchmarkProblemOptions::easy() { return {}; }

BenchmarkProblemOptions BenchmarkProblemOptions::hard() {
  BenchmarkProblemOptions o;
  o.halfspaces_per_step = 10;
  o.terminal_zero_velocity = true;
  o.falling_weights = true;
  o.cruise_speed = 3.0;
  o.operator_gain = 10.0;
  o.operator_height_offset = 0.6;
  o.planes_at_previous_plan = true;
  return o;
}

void BenchmarkProblemOptions::validate() const {
  require(horizon > 0 && horizon <= 10000, "horizon", "must be in 1..10000", horizon);
  require(std::isfinite(Ts) && Ts > 0.0 && Ts <= 1.0, "Ts", "must be in (0, 1] s", Ts);
  require(halfspaces_per_step >= 0 && halfspaces_per_step <= 100, "halfspaces", "must be in 0..100",
          halfspaces_per_step);
  require(cycles > 0 && cycles <= 1000000, "cycles", "must be in 1..1000000", cycles);
  require_finite("input_max", input_max);
  require_finite("velocity_max", velocity_max);
  require((input_max.array() > 0.0).all(), "input_max", "must be positive", input_max.transpose());
  require((velocity_max.array() > 0.0).all(), "velocity_max", "must be positive", velocity_max.transpose());
  require(std::isfinite(cruise_speed) && cruise_speed > 0.0 && cruise_speed <= 3.0 * velocity_max(0),
          "cruise_speed", "must be in (0, 3 velocity_max.x]", cruise_speed);
  require(std::isfinite(operator_gain) && operator_gain > 0.0 && operator_gain <= 100.0, "operator_gain",
          "must be in (0, 100]", operator_gain);
  require(
      std::isfinite(operator_height_offset) && operator_height_offset >= 0.0 && operator_height_offset <= 1.0,
      "operator_height_offset", "must be in [0, 1] m", operator_height_offset);
  require(std::isfinite(min_margin) && min_margin > 0.0, "min_margin", "must be positive", min_margin);
  if (terminal_zero_velocity) {
    const double braking_time = (velocity_max.array() / input_max.array()).maxCoeff() + Ts;
    require(horizon * Ts >= braking_time, "horizon",
            "horizon * Ts is shorter than the braking time needed by the terminal constraint", horizon * Ts);
  }
}

BenchmarkSequence::BenchmarkSequence(const BenchmarkProblemOptions& options)
    : options_((options.validate(), options)),
      rng_(options.seed),
      qp_(CondensedQpCapacity{options.horizon, options.halfspaces_per_step}) {
  const int N = options_.horizon;
  reference_plan_.setZero(3, N);
  previous_plan_.setZero(3, N);
  // ---- world: obstacle slots every kObstacleSpacing m on both sides of the path ----
  const double length = options_.cruise_speed * options_.Ts * options_.cycles + 2.0 * kSearchWindow;
  for (double x = -kSearchWindow; x < length; x += kObstacleSpacing) {
    for (int side = -1; side <= 1; side += 2) {
      if (uniform() < 0.15) continue;  // gaps
      const Vec3 half(0.15 + 0.25 * uniform(), 0.15 + 0.25 * uniform(), 0.0);
      const double cx = x + 0.3 * (uniform() - 0.5);
      const double clearance = 0.35 + 0.55 * uniform();
      // Lateral clearance measured from the path over the box's x-extent.
      double y_edge = side > 0 ? -1e9 : 1e9;
      for (double xs = cx - half(0); xs <= cx + half(0) + 1e-12; xs += 0.05) {
        y_edge = side > 0 ? std::max(y_edge, path_y(xs)) : std::min(y_edge, path_y(xs));
      }
      const double cy = y_edge + side * (clearance + half(1));
      const double height = 0.6 + 1.4 * uniform();
      obstacles_.push_back({Vec3(cx - half(0), cy - half(1), 0.0), Vec3(cx + half(0), cy + half(1), height)});
    }
  }
  std::sort(obstacles_.begin(), obstacles_.end(),
            [](const BoxObstacle& a, const BoxObstacle& b) { return a.lower.x() < b.lower.x(); });
  candidates_.reserve(obstacles_.size());

  // ---- fixed QP data ----
  CondensedQpData& d = qp_.data();
  d.Ts = options_.Ts;
  d.input_lower = -options_.input_max;
  d.input_upper = options_.input_max;
  d.velocity_lower = -options_.velocity_max;
  d.velocity_upper = options_.velocity_max;
  d.terminal_zero_velocity = options_.terminal_zero_velocity;
  if (options_.falling_weights) {
    d.set_falling_weights(1000.0, 1.0);  // (7.4)
  } else {
    d.set_constant_weights(1.0);
  }
  // ---- initial state: on the path, at cruise speed ----
  state_.p_W = Vec3(0.0, path_y(0.0), path_z(0.0));
  state_.v_W =
      Vec3(options_.cruise_speed, path_dy(0.0) * options_.cruise_speed, path_dz(0.0) * options_.cruise_speed);
  state_.v_W = clip(state_.v_W, -options_.velocity_max, options_.velocity_max);
  build_cycle();
}

double BenchmarkSequence::uniform() noexcept { return static_cast<double>(rng_() >> 11) * 0x1.0p-53; }

void BenchmarkSequence::build_cycle() {
  const int N = options_.horizon;
  const int M = options_.halfspaces_per_step;
  const double Ts = options_.Ts;
  CondensedQpData& d = qp_.data();

  // ---- operator: speed hold along x, PD on the path (+ slowly varying offset) in y and z ----
  if (cycle_ % 45 == 0) lateral_offset_target_ = 0.3 * (uniform() - 0.5);
  lateral_offset_ += 0.05 * (lateral_offset_target_ - lateral_offset_);
  if (options_.operator_height_offset > 0.0) {  // no draw otherwise: the easy sequence is unchanged
    if (cycle_ % 30 == 0) height_offset_target_ = 2.0 * options_.operator_height_offset * (uniform() - 0.5);
    height_offset_ += 0.1 * (height_offset_target_ - height_offset_);
  }
  const Vec3& p = state_.p_W;
  const Vec3& v = state_.v_W;
  const double vx = std::max(0.1, v.x());
  Vec3 a_operator;
  a_operator.x() = 1.5 * (options_.cruise_speed - v.x());
  const double gain = options_.operator_gain;
  a_operator.y() = gain * (path_y(p.x()) + lateral_offset_ - p.y()) + 2.5 * (path_dy(p.x()) * vx - v.y());
  a_operator.z() = gain * (path_z(p.x()) + height_offset_ - p.z()) + 2.5 * (path_dz(p.x()) * vx - v.z());
  operator_command_ = clip(a_operator, -options_.input_max, options_.input_max);

  d.x0 = state_.stacked();
  for (int k = 0; k < N; ++k) d.u_operator.col(k) = operator_command_;  // held constant (thesis)

  // ---- reference plan (feasible point by construction): braking plan or shifted previous plan ----
  const bool use_plan = options_.planes_at_previous_plan && has_plan_;
  Vec6 y = d.x0;
  Eigen::Matrix<double, 3, Eigen::Dynamic> p_ref(3, N);
  for (int k = 0; k < N; ++k) {
    const Vec3 u = use_plan && k + 1 < N
                       ? clip(Vec3(previous_plan_.col(k + 1)), -options_.input_max, options_.input_max)
                       : clip(-y.tail<3>() / Ts, -options_.input_max, options_.input_max);
    reference_plan_.col(k) = u;
    y = DoubleIntegrator::step(y, u, Ts);
    p_ref.col(k) = y.head<3>();  // p[k+1]
  }

  // ---- per-step half-spaces from the M nearest obstacles ----
  for (int k = 0; k < N; ++k) {
    const Vec3 q = p_ref.col(k);
    candidates_.clear();
    const auto first = std::lower_bound(obstacles_.begin(), obstacles_.end(), q.x() - kSearchWindow,
                                        [](const BoxObstacle& b, double x) { return b.lower.x() < x; });
    for (auto it = first; it != obstacles_.end() && it->lower.x() <= q.x() + kSearchWindow; ++it) {
      const Vec3 nearest = q.cwiseMax(it->lower).cwiseMin(it->upper);
      candidates_.emplace_back((q - nearest).squaredNorm(), static_cast<int>(it - obstacles_.begin()));
    }
    const int count = std::min<int>(M, static_cast<int>(candidates_.size()));
    std::partial_sort(candidates_.begin(), candidates_.begin() + count, candidates_.end());
    for (int j = 0; j < count; ++j) {
      const BoxObstacle& box =
          obstacles_[static_cast<std::size_t>(candidates_[static_cast<std::size_t>(j)].second)];
      const Vec3 nearest = q.cwiseMax(box.lower).cwiseMin(box.upper);
      Vec3 n = q - nearest;
      double distance = n.norm();
      const Eigen::Index row = static_cast<Eigen::Index>(k) * M + j;
      if (distance < 1e-9 && use_plan) {
        // Reference on a face (the previous plan pressed it) or inside by round-off: the plane of the
        // nearest face, moved out to the reference if needed (slack ≥ 0 keeps the reference feasible).
        int axis = 0;
        double depth = std::numeric_limits<double>::infinity();
        double sign = 1.0;
        for (int i = 0; i < 3; ++i) {
          if (q(i) - box.lower(i) < depth) {
            depth = q(i) - box.lower(i);
            axis = i;
            sign = -1.0;
          }
          if (box.upper(i) - q(i) < depth) {
            depth = box.upper(i) - q(i);
            axis = i;
            sign = 1.0;
          }
        }
        const Vec3 normal = sign * Vec3::Unit(axis);  // outward normal of that face
        const Vec3 on_face = q + (sign * depth) * Vec3::Unit(axis);
        d.halfspace_A.row(row) = -normal.transpose();
        d.halfspace_b(row) = std::max(-normal.dot(on_face), -normal.dot(q));
        continue;
      }
      if (distance < 1e-9) {  // reference inside the box: push away from its centre
        n = q - 0.5 * (box.lower + box.upper);
        if (n.norm() < 1e-9) n = Vec3::UnitZ();
        distance = 0.0;
      }
      n.normalize();
      // Safe side nᵀp ≥ nᵀx*  ⇔  (−n)ᵀ p ≤ −nᵀx*; slack at p_ref at least min_margin (braking
      // reference), or the supporting plane itself (previous-plan reference, slack = distance > 0).
      const double margin = use_plan ? 0.0 : options_.min_margin;
      const double b = distance >= margin ? -n.dot(nearest) : -n.dot(q) + margin;
      d.halfspace_A.row(row) = -n.transpose();
      d.halfspace_b(row) = b;
    }
    d.halfspace_count(k) = count;
  }
  const CondensedStatus status = qp_.build();
  require(status == CondensedStatus::ok, "benchmark", "internal error: condensed QP rejected its data");
}

void BenchmarkSequence::apply(const Vec3& u) {
  const double Ts = options_.Ts;
  Vec3 applied = clip(u, -options_.input_max, options_.input_max);
  // Keep v[1] in the velocity box (a no-op for the first input of a solved plan).
  applied =
      clip(applied, (-options_.velocity_max - state_.v_W) / Ts, (options_.velocity_max - state_.v_W) / Ts);
  applied = clip(applied, -options_.input_max, options_.input_max);
  const Vec6 x = DoubleIntegrator::step(state_.stacked(), applied, Ts);
  state_ = State::from_stacked(x);
  state_.v_W = clip(state_.v_W, -options_.velocity_max, options_.velocity_max);
  ++cycle_;
  build_cycle();
}

void BenchmarkSequence::advance(const Vec3& first_input) {
  require_finite("first_input", first_input);
  has_plan_ = false;
  apply(first_input);
}

void BenchmarkSequence::advance_with_plan(const Eigen::Ref<const VecX>& plan) {
  const int N = options_.horizon;
  require(plan.size() == 3 * static_cast<Eigen::Index>(N), "plan", "must have 3 N entries", plan.size());
  require_finite("plan", plan);
  for (int k = 0; k < N; ++k) previous_plan_.col(k) = plan.segment<3>(3 * static_cast<Eigen::Index>(k));
  has_plan_ = true;
  apply(Vec3(plan.head<3>()));
}

void BenchmarkSequence::advance() {
  has_plan_ = false;
  apply(operator_command_);
}

}  // namespace safeteleop::mpc
