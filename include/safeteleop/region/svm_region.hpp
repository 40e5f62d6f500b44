#pragma once
// SVM safe region (4.24) and its BROD-filtered form (Ch. 4).
//
// (4.24)  min |alpha|^2  s.t.  alpha^T p + eta >= 1,  alpha^T v_j + eta <= 0  (v_j: vertices of the
// undesirable set U) is the point-to-polytope distance problem: with x* the point of U nearest to p,
//   a = (x* - p) / |x* - p|,   b = a^T x*        (our convention a^T p <= b is SAFE, |a| = 1)
// i.e. the plane touches U at x*, every vertex satisfies a^T v_j >= b, and the vehicle is at distance
// |x* - p| inside the safe side. Solved with qp::svm_separating_plane (exact dual active set) in the
// obstacle frame (translation invariance: no per-cycle vertex copies); if that solver reports
// kMaxIterations the plane is rebuilt from geometry::nearest_point_in_hull.
//
// Vehicle inside U (or on its boundary within 1e-9 m, where (4.24) is infeasible): the row is the
// half-space through p with the normal of the NEAREST facet j = argmax_j (a_j^T p - b_j) of U, pushing
// out:  -a_j^T x <= -a_j^T p  (source kInsideObstacle, status kInsideObstacle). It contains p (on its
// boundary) and excludes every point of U deeper than p along a_j; it cannot exclude all of U.
//
// Ch. 5 comparison ("SVM" curves of Fig. 5.3/5.5): svm_step_regions() writes the same construction
// into every horizon step; for moving obstacles step k uses U[k]. With anchor kPredicted the point of
// step k is the predicted position instead of the current one.
//
// All calls are noexcept and allocation-free; outputs are never NaN.

#include <span>
#include <vector>

#include "safeteleop/geometry/ellipsoid.hpp"
#include "safeteleop/reach/brod.hpp"
#include "safeteleop/region/halfspace_set.hpp"
#include "safeteleop/region/obstacle_field.hpp"

namespace safeteleop::region {

enum class RegionStatus {
  kOk,                ///< every requested row written
  kInsideObstacle,    ///< at least one anchor was inside an undesirable set (rows still written)
  kCapacityExceeded,  ///< an output set was full; rows were dropped (see HalfspaceSet::overflow())
  kInvalidInput,      ///< non-finite input or sizes inconsistent with the field; outputs cleared
};

[[nodiscard]] const char* to_string(RegionStatus status) noexcept;

struct RegionInfo {
  RegionStatus status = RegionStatus::kOk;
  int rows = 0;              ///< rows written
  int inside_obstacle = 0;   ///< rows of source kInsideObstacle
  int dangerous = 0;         ///< BROD: obstacles selected; reach: (obstacle, step) pairs flagged by Alg. 3
  int solver_fallbacks = 0;  ///< (4.24)/(5.8) solver hit its iteration cap and a fallback was used
  int dropped = 0;           ///< rows refused by a full output set
};

/// Status of a single plane construction.
enum class PlaneStatus {
  kOk,              ///< separating plane written (touches U)
  kInsideObstacle,  ///< p in U: nearest-facet plane through p written
  kInvalidInput,    ///< non-finite p or bad index: nothing written
};

/// (4.24) plane between p and the undesirable set of obstacle i at step k. `out.step` is set to k.
PlaneStatus svm_halfspace(const ObstacleField& field, int i, int k, const Vec3& p_W, Halfspace& out,
                          bool* solver_fallback = nullptr) noexcept;

/// SVM region for the current position: one row per obstacle (moving obstacles: U[0]). out is cleared.
RegionInfo svm_region(const ObstacleField& field, const Vec3& p_W, HalfspaceSet& out) noexcept;

enum class SvmAnchor {
  kCurrent,    ///< every step uses the current position p (the thesis's SVM region, constant in k)
  kPredicted,  ///< step k uses predicted_W[k]
};

/// The SVM region written for every step k = 1..N of `out` (moving obstacles: U[k]). predicted_W
/// (size >= N + 1, index k) is read only for kPredicted. out.horizon() must be <= field.horizon() if
/// the field holds moving obstacles. out is cleared.
/// With box_lo/box_hi (size >= N + 1; the positions reachable at step k under the input and velocity
/// boxes, region::reachable_box, plus any robustness margin) an obstacle whose U(i, k) misses the box
/// of step k gets no row at step k: exact (no admissible plan can be there), and it keeps the Ch. 7
/// methods from braking for obstacles that cannot be reached (beyond the thesis).
RegionInfo svm_step_regions(const ObstacleField& field, const Vec3& p_W, StepRegions& out,
                            SvmAnchor anchor = SvmAnchor::kCurrent, std::span<const Vec3> predicted_W = {},
                            std::span<const Vec3> box_lo = {}, std::span<const Vec3> box_hi = {}) noexcept;

/// Box limits of the exact BROD refinement (BrodSvmRegion::set_box_refinement).
struct BoxReachLimits {
  Vec3 a_lower = Vec3::Constant(-1.0), a_upper = Vec3::Constant(1.0);  ///< input box [m/s²], contains 0
  Vec3 v_lower = Vec3::Constant(-1.0), v_upper = Vec3::Constant(1.0);  ///< velocity box [m/s], contains 0
  double Ts = 1.0 / 30.0;                                              ///< sample time [s], > 0
  int steps = 45;                                                      ///< horizon N, >= 0
};

/// Exact per-axis reachability of a static undesirable set (beyond the thesis). Under a box input
/// and a box velocity limit the axes of the double integrator decouple, so the positions reachable
/// at time t form the box B(t) = prod_a [p_min,a(t), p_max,a(t)] with, per axis (a_hi >= 0):
///   p_max(t) = v0 t + a_hi t^2 / 2                       for t <= t1 = (v_hi - v0) / a_hi,
///            = v0 t1 + a_hi t1^2 / 2 + v_hi (t - t1)     after (full acceleration, then coasting),
/// and p_min the mirror image (v_hi, v_lo widened to contain v0). Between the samples t_k = k Ts a
/// trajectory moves at most max|v| Ts per axis, so B(t_k) padded by that covers the whole horizon.
/// Returns true if some padded B(t_k), k = 0..steps, may meet U_i (box support test against every
/// facet plane of U_i and its bounding box: conservative, never misses an intersection).
[[nodiscard]] bool box_reachable(const ObstacleField& field, int i, const Vec6& x,
                                 const BoxReachLimits& limits) noexcept;
/// A box that reaches no more than this into U [m] only touches it (floating-point rounding of the
/// box edges): touching is not reaching, the clearance there is still d_s (4.5).
inline constexpr double kTouchTolerance = 1e-9;
/// May U(i, k) meet the box [lo_W, hi_W] with positive depth? Bounding-box overlap and the box's support
/// against every facet plane (conservative: false only if they are disjoint or merely touch, to within
/// kTouchTolerance).
[[nodiscard]] bool undesirable_meets_box(const ObstacleField& field, int i, int k, const Vec3& lo_W,
                                         const Vec3& hi_W) noexcept;
/// The box B(t) above (unpadded): every position reachable at time t from x = [p; v].
void reachable_box(const Vec6& x, const BoxReachLimits& limits, double t, Vec3& lo, Vec3& hi) noexcept;

/// BROD selection (Ch. 4) + SVM planes for the dangerous obstacles only.
/// Built once from a complete field (allocates: one BackwardReach per distinct obstacle shape).
/// Moving obstacles are always treated as dangerous (their BROD would need a time-varying target).
class BrodSvmRegion {
 public:
  /// velocity_set / input_set: Loewner-John ellipsoids of the velocity and input boxes (4.18)-(4.21).
  /// Throws InvalidArgument naming the field (see reach::BrodSelector) or "field" (empty or built
  /// without Loewner-John ellipsoids).
  BrodSvmRegion(const ObstacleField& field, const geometry::Ellipsoid3& velocity_set,
                const geometry::Ellipsoid3& input_set, const reach::BrodOptions& options = {});
  /// No obstacle yet (room for `capacity`); each obstacle of the field is added by set_obstacle() when it
  /// is added to or replaced in the field. Throws like the constructor above (not for the empty field).
  BrodSvmRegion(int capacity, const geometry::Ellipsoid3& velocity_set, const geometry::Ellipsoid3& input_set,
                const reach::BrodOptions& options = {});
  /// Setup for obstacle i of `field` only (i <= the obstacles known so far; appends or replaces): its
  /// BROD data (reach::BrodSelector::set_obstacle: one BackwardReach if its shape is new and
  /// build_table; else pending, i.e. dangerous unless the box refinement clears it). Throws
  /// InvalidArgument naming "field" (no Loewner-John ellipsoids), "i" or the selector's field; on a
  /// throw nothing changed.
  void set_obstacle(const ObstacleField& field, int i, bool build_table = true);

  /// reach::BrodSelector::forget_tables (every obstacle pending until set_obstacle again).
  void forget_tables() noexcept { selector_.forget_tables(); }

  /// Turns on the exact refinement: an obstacle BROD flags but box_reachable() proves unreachable
  /// within the horizon is not dangerous. BROD's ellipsoids (Loewner-John of the inflated obstacle and
  /// of the input box, sqrt(3) larger than the box along each axis) flag obstacles beside the path
  /// that no admissible input can reach; the refinement removes exactly those (never a reachable one).
  void set_box_refinement(const BoxReachLimits& limits) noexcept {
    refine_ = true;
    limits_ = limits;
  }
  /// Obstacles BROD flagged that the refinement cleared in the last update.
  [[nodiscard]] int refined_out() const noexcept { return refined_out_; }

  /// Copies the current obstacle translations into the BROD targets (call after moving obstacles).
  void sync(const ObstacleField& field) noexcept;
  /// x = [p; v] of the vehicle. Writes one SVM row per dangerous obstacle into out (cleared).
  RegionInfo update(const ObstacleField& field, const Vec6& x, HalfspaceSet& out) noexcept;

  /// First reaching step of each obstacle from the last update (-1: not dangerous).
  [[nodiscard]] std::span<const int> first_steps() const noexcept {
    return {first_step_.data(), selector_.obstacle_count()};
  }
  [[nodiscard]] const reach::BrodSelector& selector() const noexcept { return selector_; }

 private:
  reach::BrodSelector selector_;
  std::vector<int> first_step_;
  std::vector<char> moving_;
  bool refine_ = false;
  BoxReachLimits limits_;
  int refined_out_ = 0;
};

}  // namespace safeteleop::region
