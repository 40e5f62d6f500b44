#include "safeteleop/reach/brod.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <Eigen/Eigenvalues>

#include "safeteleop/core/error.hpp"

namespace safeteleop::reach {
namespace {

void validate_ellipsoid3(const std::string& field, const geometry::Ellipsoid3& e) {
  require_finite(field + ".center", e.center());
  require_finite(field + ".shape", e.shape());
  const Mat3& Q = e.shape();
  const double scale = std::max(1.0, Q.cwiseAbs().maxCoeff());
  require((Q - Q.transpose()).cwiseAbs().maxCoeff() <= 1e-9 * scale, field + ".shape", "must be symmetric",
          Q);
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(Q, Eigen::EigenvaluesOnly);
  require(eig.eigenvalues().minCoeff() >= -1e-12 * scale, field + ".shape", "must be positive semi-definite",
          eig.eigenvalues().transpose());
}

// What validate_ellipsoid3 checks, without building its messages (the cycle's registrations).
bool ellipsoid3_ok(const geometry::Ellipsoid3& e) noexcept {
  if (!e.center().allFinite() || !e.shape().allFinite()) return false;
  const Mat3& Q = e.shape();
  const double scale = std::max(1.0, Q.cwiseAbs().maxCoeff());
  if (!((Q - Q.transpose()).cwiseAbs().maxCoeff() <= 1e-9 * scale)) return false;
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(Q, Eigen::EigenvaluesOnly);
  return eig.eigenvalues().minCoeff() >= -1e-12 * scale;
}

// (4.12)-(4.13) for validated inputs.
geometry::Ellipsoid6 undesirable_unchecked(const geometry::Ellipsoid3& obstacle,
                                           const geometry::Ellipsoid3& velocity, double epsilon) noexcept {
  Vec6 q;  // (4.12)
  q << obstacle.center(), velocity.center();
  Mat6 Q = Mat6::Zero();  // (4.13)
  Q.topLeftCorner<3, 3>() = 0.5 * (obstacle.shape() + obstacle.shape().transpose()) / (1.0 - epsilon);
  Q.bottomRightCorner<3, 3>() = 0.5 * (velocity.shape() + velocity.shape().transpose()) / epsilon;
  geometry::Ellipsoid6 out;
  out.set_unchecked(q, Q);
  return out;
}

void validate_epsilon(double epsilon) {
  require(std::isfinite(epsilon) && epsilon > 0.0 && epsilon < 1.0, "epsilon", "must be in (0, 1)", epsilon);
}

}  // namespace

geometry::Ellipsoid6 undesirable_set(const geometry::Ellipsoid3& obstacle,
                                     const geometry::Ellipsoid3& velocity, double epsilon) {
  validate_epsilon(epsilon);
  validate_ellipsoid3("obstacle", obstacle);
  validate_ellipsoid3("velocity", velocity);
  return undesirable_unchecked(obstacle, velocity, epsilon);
}

void BrodOptions::validate() const {
  validate_epsilon(epsilon);
  reach.validate();
}

BrodSelector::BrodSelector(std::span<const geometry::Ellipsoid3> obstacles,
                           const geometry::Ellipsoid3& velocity_set, const geometry::Ellipsoid3& input_set,
                           const BrodOptions& options)
    : options_(options), velocity_set_(velocity_set), input_set_(input_set) {
  options.validate();
  validate_ellipsoid3("velocity", velocity_set);
  validate_ellipsoid3("input", input_set);
  std::vector<Mat3> shapes;
  for (std::size_t i = 0; i < obstacles.size(); ++i) {
    validate_ellipsoid3("obstacles[" + std::to_string(i) + "]", obstacles[i]);
  }
  obstacle_shape_.reserve(obstacles.size());
  target_centers_.reserve(obstacles.size());
  for (const auto& obstacle : obstacles) {
    std::size_t idx = shapes.size();
    for (std::size_t s = 0; s < shapes.size(); ++s) {
      if (shapes[s] == obstacle.shape()) {
        idx = s;
        break;
      }
    }
    const geometry::Ellipsoid6 target = undesirable_set(obstacle, velocity_set, options.epsilon);
    if (idx == shapes.size()) {
      shapes.push_back(obstacle.shape());
      reaches_.emplace_back(target, input_set, options.reach);
      table_refs_.push_back(0);
    }
    ++table_refs_[idx];
    obstacle_shape_.push_back(idx);
    target_centers_.push_back(target.center());
    obstacle_shapes_.push_back(obstacle.shape());
  }
  table_shapes_ = shapes;
  tube_lo_.resize(obstacle_shape_.size());
  tube_hi_.resize(obstacle_shape_.size());
  for (std::size_t i = 0; i < obstacle_shape_.size(); ++i)
    reach_of(i).tube_bounds(target_centers_[i], tube_lo_[i], tube_hi_[i]);
}

BrodSelector::BrodSelector(const geometry::Ellipsoid3& velocity_set, const geometry::Ellipsoid3& input_set,
                           const BrodOptions& options, std::size_t capacity)
    : options_(options), velocity_set_(velocity_set), input_set_(input_set) {
  options.validate();
  validate_ellipsoid3("velocity", velocity_set);
  validate_ellipsoid3("input", input_set);
  obstacle_shape_.reserve(capacity);
  target_centers_.reserve(capacity);
  tube_lo_.reserve(capacity);
  tube_hi_.reserve(capacity);
  obstacle_shapes_.reserve(capacity);
}

void BrodSelector::set_obstacle(std::size_t i, const geometry::Ellipsoid3& obstacle, bool build_table) {
  require(i <= obstacle_shape_.size(), "i", "must be <= obstacle_count()", i);
  if (!ellipsoid3_ok(obstacle))
    validate_ellipsoid3("obstacles[" + std::to_string(i) + "]", obstacle);  // throws
  // velocity_set_ and epsilon were validated by the constructor: no message is built (no allocation)
  const geometry::Ellipsoid6 target = undesirable_unchecked(obstacle, velocity_set_, options_.epsilon);
  const bool replacing = i < obstacle_shape_.size();
  const std::size_t old_table = replacing ? obstacle_shape_[i] : kNoTable;
  std::size_t idx = kNoTable;
  for (std::size_t s = 0; s < reaches_.size(); ++s) {  // a table of exactly this shape (in use or not)
    if (table_shapes_[s] == obstacle.shape()) {
      idx = s;
      break;
    }
  }
  if (idx == kNoTable && build_table) {  // a new distinct shape: its table, into one nobody uses if any
    std::size_t slot = reaches_.size();
    for (std::size_t s = 0; s < reaches_.size(); ++s) {
      if (table_refs_[s] == 0 || (s == old_table && table_refs_[s] == 1)) {  // unused once i moves
        slot = s;
        break;
      }
    }
    BackwardReach table(target, input_set_, options_.reach);  // the one expensive part; may throw
    if (slot == reaches_.size()) {
      reaches_.push_back(std::move(table));
      table_shapes_.push_back(obstacle.shape());
      table_refs_.push_back(0);
    } else {
      reaches_[slot] = std::move(table);
      table_shapes_[slot] = obstacle.shape();
    }
    idx = slot;
  }
  // commit (nothing below throws but the growth of the per-obstacle arrays beyond the reserved capacity)
  if (!replacing) {
    tube_lo_.emplace_back();
    tube_hi_.emplace_back();
    obstacle_shape_.push_back(kNoTable);
    target_centers_.push_back(target.center());
    obstacle_shapes_.push_back(obstacle.shape());
  }
  if (old_table != kNoTable) --table_refs_[old_table];
  if (idx != kNoTable) ++table_refs_[idx];
  obstacle_shape_[i] = idx;
  target_centers_[i] = target.center();
  obstacle_shapes_[i] = obstacle.shape();
  if (idx != kNoTable) reach_of(i).tube_bounds(target_centers_[i], tube_lo_[i], tube_hi_[i]);
}

void BrodSelector::forget_tables() noexcept {
  for (std::size_t s = 0; s < reaches_.size(); ++s) {
    table_refs_[s] = 0;
    table_shapes_[s] = Mat3::Constant(std::numeric_limits<double>::quiet_NaN());  // equal to no shape
  }
  std::fill(obstacle_shape_.begin(), obstacle_shape_.end(), kNoTable);
}

geometry::Ellipsoid6 BrodSelector::undesirable(std::size_t i) const noexcept {
  geometry::Ellipsoid6 out;
  if (has_table(i)) {
    out.set_unchecked(target_centers_[i], reach_of(i).target().shape());
    return out;
  }
  Mat6 Q = Mat6::Zero();  // (4.13), as undesirable_set() writes it
  Q.topLeftCorner<3, 3>() =
      0.5 * (obstacle_shapes_[i] + obstacle_shapes_[i].transpose()) / (1.0 - options_.epsilon);
  Q.bottomRightCorner<3, 3>() =
      0.5 * (velocity_set_.shape() + velocity_set_.shape().transpose()) / options_.epsilon;
  out.set_unchecked(target_centers_[i], Q);
  return out;
}

bool BrodSelector::set_obstacle_center(std::size_t i, const Vec3& q_pf) noexcept {
  if (i >= target_centers_.size() || !q_pf.allFinite()) return false;
  target_centers_[i].head<3>() = q_pf;
  if (has_table(i)) reach_of(i).tube_bounds(target_centers_[i], tube_lo_[i], tube_hi_[i]);
  return true;
}

int BrodSelector::first_reaching_step(std::size_t i, const Vec6& x) const noexcept {
  if (i >= obstacle_shape_.size()) return -1;
  if (!has_table(i)) return 0;  // pending (set_obstacle without a table): conservative
  if (x.allFinite() && ((x.array() < tube_lo_[i].array()).any() || (x.array() > tube_hi_[i].array()).any())) {
    return -1;  // outside the bounding box of the whole tube
  }
  return reach_of(i).first_reaching_step(x, target_centers_[i]);
}

BrodResult BrodSelector::select(const Vec6& x, std::span<int> first_step) const noexcept {
  BrodResult result;
  if (first_step.size() < obstacle_count()) {
    result.status = BrodStatus::kOutputTooSmall;
    return result;
  }
  const bool finite = x.allFinite();
  if (!finite) result.status = BrodStatus::kNonFiniteState;
  for (std::size_t i = 0; i < obstacle_count(); ++i) {
    first_step[i] = finite ? first_reaching_step(i, x) : 0;
    if (first_step[i] >= 0) ++result.dangerous_count;
  }
  return result;
}

}  // namespace safeteleop::reach
