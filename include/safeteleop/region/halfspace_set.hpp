#pragma once
// Fixed-capacity sets of position half-spaces: the safe region handed to mpc/.
//
// Sign convention (everything in region/ uses it):
//   the SAFE side of row i is   a_i^T p <= b_i,   |a_i| = 1,   p = vehicle position in W [m].
// a_i therefore points from the safe side TOWARD the obstacle the row was made for; b_i is the signed
// distance of the plane from the origin along a_i. The thesis writes planes as alpha^T x + eta >= 0
// ((4.24), (5.7)); with a = -alpha/|alpha|, b = eta/|alpha| it is the same set.
//
// One HalfspaceSet per horizon step k = 1..N (StepRegions). Setup (constructors) allocates; every
// other member is noexcept and allocation-free. A push beyond the capacity is refused and counted
// (overflow()), never silently reallocated.

#include <span>
#include <vector>

#include "safeteleop/core/types.hpp"

namespace safeteleop::region {

/// How a half-space was made (diagnostics, viewer colouring).
enum class HalfspaceSource {
  kSvm,           ///< (4.24) SVM plane between the vehicle (or anchor) position and the obstacle
  kReachOptimal,  ///< Algorithm 4, branch (5.8): optimal plane in the reach-set frame
  kReachFace,     ///< Algorithm 4, branch (5.9): visible face of the undesirable set nearest to E_k's centre
  kInsideObstacle,  ///< anchor inside the undesirable set: plane through the anchor, nearest-facet normal
  kFacet,           ///< anchor inside a moving obstacle's predicted set U[k]: that set's nearest facet
};

[[nodiscard]] const char* to_string(HalfspaceSource source) noexcept;

/// One row a^T p <= b (|a| = 1) of the safe region.
struct Halfspace {
  Vec3 a = Vec3::UnitX();  ///< unit normal, pointing toward the obstacle (unsafe side)
  double b = 0.0;          ///< offset [m]
  int obstacle_id = -1;    ///< id of the obstacle the row was made for (ObstacleField::id())
  int step = 0;            ///< horizon step k (1..N) the row applies to (0 for a single-step region)
  HalfspaceSource source = HalfspaceSource::kSvm;

  /// a^T p - b: <= 0 on the safe side [m] (signed distance, since |a| = 1).
  [[nodiscard]] double violation(const Vec3& p_W) const noexcept { return a.dot(p_W) - b; }
};

class HalfspaceSet {
 public:
  HalfspaceSet() = default;
  /// Room for `capacity` rows (>= 0; throws InvalidArgument naming "capacity").
  explicit HalfspaceSet(int capacity);

  [[nodiscard]] int capacity() const noexcept { return static_cast<int>(rows_.size()); }
  [[nodiscard]] int size() const noexcept { return size_; }
  [[nodiscard]] bool empty() const noexcept { return size_ == 0; }
  /// Rows refused since the last clear() because the set was full.
  [[nodiscard]] int overflow() const noexcept { return overflow_; }

  void clear() noexcept {
    size_ = 0;
    overflow_ = 0;
  }
  /// Appends h if there is room (returns true); otherwise counts an overflow and returns false.
  /// Rows with a non-finite entry or |a| not within 1e-9 of 1 are refused too (returns false, not counted).
  bool push(const Halfspace& h) noexcept;

  [[nodiscard]] const Halfspace& operator[](int i) const noexcept {
    return rows_[static_cast<std::size_t>(i)];
  }
  [[nodiscard]] std::span<const Halfspace> rows() const noexcept {
    return {rows_.data(), static_cast<std::size_t>(size_)};
  }

  /// max_i (a_i^T p - b_i) (-inf for an empty set): <= 0 iff p is in the region [m].
  [[nodiscard]] double max_violation(const Vec3& p_W) const noexcept;
  [[nodiscard]] bool contains(const Vec3& p_W, double tol = 1e-9) const noexcept {
    return max_violation(p_W) <= tol;
  }

 private:
  std::vector<Halfspace> rows_;
  int size_ = 0;
  int overflow_ = 0;
};

/// One HalfspaceSet per horizon step k = 1..N (index 0 unused so that step(k) reads like the thesis).
class StepRegions {
 public:
  StepRegions() = default;
  /// Throws InvalidArgument naming "horizon" (>= 1) or "capacity_per_step" (>= 0).
  StepRegions(int horizon, int capacity_per_step);

  [[nodiscard]] int horizon() const noexcept { return static_cast<int>(steps_.size()) - 1; }
  [[nodiscard]] int capacity_per_step() const noexcept { return capacity_per_step_; }
  /// Region of step k, 1 <= k <= horizon() (precondition, not checked).
  [[nodiscard]] HalfspaceSet& step(int k) noexcept { return steps_[static_cast<std::size_t>(k)]; }
  [[nodiscard]] const HalfspaceSet& step(int k) const noexcept { return steps_[static_cast<std::size_t>(k)]; }

  void clear() noexcept;
  /// Sum of the row counts over k = 1..N.
  [[nodiscard]] int total_size() const noexcept;
  /// Sum of the overflows over k = 1..N.
  [[nodiscard]] int total_overflow() const noexcept;

 private:
  std::vector<HalfspaceSet> steps_;
  int capacity_per_step_ = 0;
};

}  // namespace safeteleop::region
