#pragma once
// Backward-reachability obstacle detection, BROD (Ch. 4.2): an obstacle is *dangerous* if the current
// state x lies in the backward reach set of its undesirable set at some sample time of the horizon
// (B.10), each reach set being the intersection of external tight ellipsoids (reach/backward.hpp).
//
// Undesirable set of obstacle i (4.12)-(4.13), in R^6 = [p; v]:
//   X_f^i = E([q_pf^i; q_vf], blkdiag(Q_pf^i / (1 - eps), Q_vf / eps)),  0 < eps < 1 (thesis: 0.04)
// with E(q_pf^i, Q_pf^i) the Loewner-John ellipsoid of the inflated obstacle (4.14)-(4.17) and
// E(q_vf, Q_vf) that of the velocity box (4.18)-(4.21). App. C.2: for (p - q_pf)^T Q_pf^-1 (p - q_pf) <= 1
// and (v - q_vf)^T Q_vf^-1 (v - q_vf) <= 1 the 6-D quadratic form is <= (1 - eps) + eps = 1, so X_f^i
// contains obstacle x velocity-set. Because only the sample instants tau_k = k T / N are checked, a
// collision strictly between two samples is not covered (the thesis' discretisation (B.10)).
//
// Obstacles with identical Q_pf share one BackwardReach table (memory per distinct shape:
// N * directions * 21 doubles); centres can be moved online (set_obstacle_center) at no cost.

#include <cstdint>
#include <span>
#include <vector>

#include "safeteleop/geometry/ellipsoid.hpp"
#include "safeteleop/reach/backward.hpp"

namespace safeteleop::reach {

/// (4.12)-(4.13). Throws InvalidArgument naming "epsilon" (must be in (0, 1)), "obstacle.center",
/// "obstacle.shape", "velocity.center", "velocity.shape" (non-finite, asymmetric, not PSD).
[[nodiscard]] geometry::Ellipsoid6 undesirable_set(const geometry::Ellipsoid3& obstacle,
                                                   const geometry::Ellipsoid3& velocity, double epsilon);

struct BrodOptions {
  double epsilon = 0.04;       ///< scaling of (4.13), in (0, 1)
  BackwardReachOptions reach;  ///< horizon, steps, directions
  void validate() const;
};

enum class BrodStatus {
  kOk,
  kNonFiniteState,  ///< x had NaN/Inf: every obstacle is reported dangerous at step 0 (conservative)
  kOutputTooSmall,  ///< output span shorter than obstacle_count(): nothing written
};

struct BrodResult {
  BrodStatus status = BrodStatus::kOk;
  int dangerous_count = 0;
};

class BrodSelector {
 public:
  /// obstacles[i]: Loewner-John ellipsoid of inflated obstacle i (position, m); velocity_set: ellipsoid of
  /// the velocity box (m/s); input_set: ellipsoid of the input box (m/s^2). Throws InvalidArgument naming
  /// the field ("obstacles[i].center", "velocity.shape", "input.shape", "epsilon", "horizon", "steps",
  /// "direction_count", ...). Builds one BackwardReach per distinct obstacle shape (allocating).
  BrodSelector(std::span<const geometry::Ellipsoid3> obstacles, const geometry::Ellipsoid3& velocity_set,
               const geometry::Ellipsoid3& input_set, const BrodOptions& options = {});

  /// No obstacle yet, room for `capacity` (>= 0) of them without reallocating the per-obstacle arrays;
  /// add them with set_obstacle(). Throws like the constructor above.
  BrodSelector(const geometry::Ellipsoid3& velocity_set, const geometry::Ellipsoid3& input_set,
               const BrodOptions& options, std::size_t capacity);

  /// Setup for ONE obstacle (i < obstacle_count(): replaces obstacle i; i == obstacle_count(): appends):
  /// its undesirable set (4.12)-(4.13) and the BackwardReach table of its shape, shared if another
  /// obstacle has exactly this shape, else built (build_table) — the other obstacles are untouched. A
  /// table no obstacle uses any more is overwritten by the next new shape (memory stays at the distinct
  /// shapes in use). Work: one BackwardReach (N * direction_count tight ellipsoids, tens of ms) for a new
  /// shape, O(shapes) otherwise. With build_table false a new shape gets no table: the obstacle is
  /// *pending* and reported dangerous at step 0 by every query (conservative: BROD may only clear an
  /// obstacle it has a table for); no allocation once capacity obstacles were reserved.
  /// Throws InvalidArgument naming "obstacles[i]..." or "i" (beyond obstacle_count()); on a throw nothing
  /// changed.
  void set_obstacle(std::size_t i, const geometry::Ellipsoid3& obstacle, bool build_table = true);
  /// Every obstacle becomes pending and no table is shared any more (their storage is reused by the next
  /// new shapes): the selector then answers as one that never built a table. noexcept, no allocation.
  void forget_tables() noexcept;
  /// Obstacle i has a BackwardReach table (false: pending, see set_obstacle).
  [[nodiscard]] bool has_table(std::size_t i) const noexcept {
    return i < obstacle_shape_.size() && obstacle_shape_[i] != kNoTable;
  }

  [[nodiscard]] std::size_t obstacle_count() const noexcept { return obstacle_shape_.size(); }
  [[nodiscard]] std::size_t shape_count() const noexcept { return reaches_.size(); }
  /// Precondition: has_table(i).
  [[nodiscard]] const BackwardReach& reach_of(std::size_t i) const noexcept {
    return reaches_[obstacle_shape_[i]];
  }
  /// Undesirable-set centre [q_pf^i; q_vf] of obstacle i.
  [[nodiscard]] const Vec6& target_center(std::size_t i) const noexcept { return target_centers_[i]; }
  /// Undesirable set (4.12)-(4.13) of obstacle i.
  [[nodiscard]] geometry::Ellipsoid6 undesirable(std::size_t i) const noexcept;

  /// Moves obstacle i (same shape) to position centre q_pf [m]; noexcept, allocation-free. Returns false
  /// (and changes nothing) if i is out of range or the centre is not finite.
  bool set_obstacle_center(std::size_t i, const Vec3& q_pf) noexcept;

  /// First step k in [0, N] at which obstacle i is reachable from x, or -1 (safe). noexcept, no allocation.
  [[nodiscard]] int first_reaching_step(std::size_t i, const Vec6& x) const noexcept;

  /// BROD for every obstacle: first_step[i] = first reaching step of obstacle i or -1 (not dangerous).
  /// noexcept, allocation-free; first_step.size() must be >= obstacle_count().
  BrodResult select(const Vec6& x, std::span<int> first_step) const noexcept;

 private:
  static constexpr std::size_t kNoTable = static_cast<std::size_t>(-1);

  BrodOptions options_;
  geometry::Ellipsoid3 velocity_set_, input_set_;
  std::vector<BackwardReach> reaches_;       // one per distinct obstacle shape
  std::vector<Mat3> table_shapes_;           // per table: the obstacle shape Q_pf it was built for
  std::vector<int> table_refs_;              // per table: obstacles using it
  std::vector<std::size_t> obstacle_shape_;  // obstacle -> index into reaches_
  std::vector<Vec6> target_centers_;
  std::vector<Mat3> obstacle_shapes_;  // per obstacle: Q_pf (pending obstacles have no table to ask)
  std::vector<Vec6> tube_lo_;          // per obstacle: bounding box of its whole reach tube (prefilter)
  std::vector<Vec6> tube_hi_;
};

}  // namespace safeteleop::reach
