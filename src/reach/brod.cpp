#include "safeteleop/reach/brod.hpp"

#include <cmath>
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

void validate_epsilon(double epsilon) {
  require(std::isfinite(epsilon) && epsilon > 0.0 && epsilon < 1.0, "epsilon", "must be in (0, 1)", epsilon);
}

}  // namespace

geometry::Ellipsoid6 undesirable_set(const geometry::Ellipsoid3& obstacle,
                                     const geometry::Ellipsoid3& velocity, double epsilon) {
  validate_epsilon(epsilon);
  validate_ellipsoid3("obstacle", obstacle);
  validate_ellipsoid3("velocity", velocity);
  Vec6 q;  // (4.12)
  q << obstacle.center(), velocity.center();
  Mat6 Q = Mat6::Zero();  // (4.13)
  Q.topLeftCorner<3, 3>() = 0.5 * (obstacle.shape() + obstacle.shape().transpose()) / (1.0 - epsilon);
  Q.bottomRightCorner<3, 3>() = 0.5 * (velocity.shape() + velocity.shape().transpose()) / epsilon;
  geometry::Ellipsoid6 out;
  out.set_unchecked(q, Q);
  return out;
}

void BrodOptions::validate() const {
  validate_epsilon(epsilon);
  reach.validate();
}

BrodSelector::BrodSelector(std::span<const geometry::Ellipsoid3> obstacles,
                           const geometry::Ellipsoid3& velocity_set, const geometry::Ellipsoid3& input_set,
                           const BrodOptions& options) {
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
    }
    obstacle_shape_.push_back(idx);
    target_centers_.push_back(target.center());
  }
  tube_lo_.resize(obstacle_shape_.size());
  tube_hi_.resize(obstacle_shape_.size());
  for (std::size_t i = 0; i < obstacle_shape_.size(); ++i)
    reach_of(i).tube_bounds(target_centers_[i], tube_lo_[i], tube_hi_[i]);
}

geometry::Ellipsoid6 BrodSelector::undesirable(std::size_t i) const noexcept {
  geometry::Ellipsoid6 out;
  out.set_unchecked(target_centers_[i], reach_of(i).target().shape());
  return out;
}

bool BrodSelector::set_obstacle_center(std::size_t i, const Vec3& q_pf) noexcept {
  if (i >= target_centers_.size() || !q_pf.allFinite()) return false;
  target_centers_[i].head<3>() = q_pf;
  reach_of(i).tube_bounds(target_centers_[i], tube_lo_[i], tube_hi_[i]);
  return true;
}

int BrodSelector::first_reaching_step(std::size_t i, const Vec6& x) const noexcept {
  if (i >= obstacle_shape_.size()) return -1;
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
