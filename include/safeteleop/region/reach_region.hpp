#pragma once
// Forward-reachability safe region (Ch. 5, Algorithms 1, 3, 4): one HalfspaceSet per horizon step.
//
// Inputs per step k = 1..N: the position reach ellipsoid E_k = E(q_k, Q_k) of the vehicle
// (reach/forward.hpp, position_ellipsoid) and the predicted position t_k (the target point, 5.3.3).
// With Q_k = L L^T (geometry::Ellipsoid::cholesky_factor, regularised if flat) and the map
// y = L^-1 (x - q) (5.6), E_k becomes the unit ball and U = {A x <= b} becomes {(A L) y <= b - A q}.
//
// Algorithm 3 (conservative intersection detection): U may meet E_k iff for EVERY row
//   (b - A q)_j + |L^T a_j| >= 0          (origin in the mapped polytope inflated by the row norms)
// It never misses an intersection (the inflated polytope contains U_y (+) unit ball); it may report one
// that does not exist (near edges/corners).
//
// Target point rule (5.3.3): t_k = predicted position; if it lies in some undesirable set of step k
// (max_violation > -target_margin), it is moved to the nearest point outside that set: the projection
// onto the facet plane j of least depth, pushed out by target_margin (exact nearest point of the
// complement for an interior point), preferring among the facets whose projection lies in E_k the one
// of least depth; this is repeated over the obstacles (at most target_passes passes). If it is
// still inside one, the step's status is kTargetInside and that obstacle gets a kInsideObstacle row.
//
// Algorithm 4 (optimal separating hyperplane) for every obstacle flagged by Algorithm 3:
//   (5.8) min |alpha_y|^2 s.t. alpha_y^T y_t + 1 >= 0, alpha_y^T v_y + 1 <= 0 (qp::reach_separating_plane);
//         feasible and |alpha_y| < 1 (|eta| > |alpha|: the plane misses the unit ball)  ->  no row;
//         feasible otherwise -> row; alpha = L^-T alpha_y, eta = 1 - alpha_y^T L^-1 q, normalised.
//   (5.9) (5.8) infeasible (origin in U_y or U_y between the origin and y_t): the facet j of U visible
//         from the target (a_j^T t > b_j) with the least mapped distance |b_j - a_j^T q| / |L^T a_j|
//         from the origin; row: -a_j^T x <= -b_j (the facet plane, flipped). Exact: excludes U.
// The row's safe side contains the target and U lies on the unsafe side (every vertex, to rounding).
//
// Broad phase (beyond the thesis, exact: it only skips pairs that cannot meet): per update the
// bounding box of E_1..E_N (semi-extents sqrt(Q_ii)) is formed and obstacles whose undesirable set,
// swept over the horizon, lies outside it are skipped; per step, an obstacle whose box misses the
// box of E_k is kNoIntersection without Algorithm 3, and the target rule only tests obstacles whose
// box contains the target. This makes the cost grow with the obstacles NEAR the reach sets, not all.
// Rows are written as a^T p <= b, |a| = 1 (halfspace_set.hpp), step = k, obstacle_id = field id.
//
// Setup allocates a workspace for field.max_vertices(); update() is noexcept and allocation-free.

#include <span>
#include <vector>

#include "safeteleop/geometry/ellipsoid.hpp"
#include "safeteleop/reach/forward.hpp"
#include "safeteleop/region/halfspace_set.hpp"
#include "safeteleop/region/obstacle_field.hpp"
#include "safeteleop/region/svm_region.hpp"

namespace safeteleop::region {

/// Algorithm 3 on raw data: rows A x <= b + A d (unit or not), E(q, L L^T). True = may intersect.
[[nodiscard]] bool conservative_intersection(const Eigen::Ref<const geometry::HalfspaceMatrix>& A,
                                             const Eigen::Ref<const VecX>& b, const Vec3& d_W,
                                             const Vec3& q_W, const Mat3& L) noexcept;

/// Outcome of Algorithm 4 for one (obstacle, step).
enum class SeparationOutcome {
  kNoIntersection,  ///< Algorithm 3: E_k cannot meet U; no row
  kReachMisses,     ///< (5.8) feasible with |eta| > |alpha|: the optimal plane misses E_k; no row
  kOptimalPlane,    ///< (5.8) row
  kFacePlane,       ///< (5.9) row
  kTargetInside,    ///< target in U (no visible face): kInsideObstacle row through the target
  kInvalidInput,    ///< non-finite data or bad index: nothing written
};

[[nodiscard]] const char* to_string(SeparationOutcome outcome) noexcept;

struct ReachRegionOptions {
  double target_margin = 1e-4;  ///< [m] how far outside U a moved target is placed (> 0)
  int target_passes = 3;        ///< passes of the target rule over the obstacles (>= 1)
  /// Throws InvalidArgument naming the field.
  void validate() const;
};

struct ReachStepInfo {
  int intersecting = 0;          ///< obstacles flagged by Algorithm 3
  int optimal_planes = 0;        ///< (5.8) rows
  int face_planes = 0;           ///< (5.9) rows
  int reach_misses = 0;          ///< (5.8) feasible but |eta| > |alpha|
  int target_inside = 0;         ///< kTargetInside rows
  bool target_moved = false;     ///< the target rule moved the predicted position
  int kept_rows = 0;             ///< rows re-separated from the kept plan's position (update with keep)
  Vec3 target_W = Vec3::Zero();  ///< the target point used
};

class ReachRegion {
 public:
  /// Workspace for the field's largest undesirable set (at least `vertex_capacity` vertices) and
  /// `horizon` steps (>= 1, naming "horizon").
  ReachRegion(const ObstacleField& field, int horizon, const ReachRegionOptions& options = {},
              int vertex_capacity = 0);

  /// Setup (allocating only when it grows): room for undesirable sets of `vertices` vertices, so that
  /// obstacles added to the field later need no new ReachRegion.
  void reserve_vertices(int vertices);
  [[nodiscard]] int vertex_capacity() const noexcept { return vertex_capacity_; }

  [[nodiscard]] int horizon() const noexcept { return static_cast<int>(steps_.size()) - 1; }
  [[nodiscard]] const ReachRegionOptions& options() const noexcept { return options_; }

  /// Algorithm 4 for obstacle i at step k against E_k = E(q, L L^T) and target t (precondition: the
  /// field's max_vertices() is <= the workspace's, i.e. the field did not grow since construction).
  SeparationOutcome separate(const ObstacleField& field, int i, int k, const Vec3& q_W, const Mat3& L,
                             const Vec3& target_W, Halfspace& out, bool* solver_fallback = nullptr) noexcept;

  /// Target rule (5.3.3) for step k; returns the target and whether it had to be moved.
  Vec3 target_point(const ObstacleField& field, int k, const geometry::Ellipsoid3& E_k,
                    const Vec3& predicted_W, bool* moved = nullptr,
                    int* inside_obstacle = nullptr) const noexcept;

  /// Full region: E[k], predicted_W[k] for k = 0..N (sizes >= out.horizon() + 1; index 0 unused);
  /// out.horizon() must equal horizon(). out is cleared first.
  RegionInfo update(const ObstacleField& field, std::span<const geometry::Ellipsoid3> E,
                    std::span<const Vec3> predicted_W, StepRegions& out) noexcept;
  /// Same with the box [box_lo[k], box_hi[k]] of the positions the vehicle (plus any robustness
  /// margin) can reach at step k under its input AND velocity boxes (region::reachable_box; beyond the
  /// thesis, whose E_k ignores the velocity box): obstacles whose U(i, k) misses that box get no row at
  /// step k (exact: no admissible plan can be there), and the target rule prefers moved targets inside
  /// it (a target pushed past an obstacle the vehicle cannot pass in time gives a face plane (5.9)
  /// that makes the QP infeasible). Spans of size >= N + 1.
  ///
  /// Kept plan (beyond the thesis; empty spans = off): keep_W[k] is a position the caller needs
  /// inside the region of step k (the previous plan shifted by one step, or a braking plan), and
  /// keep_margin[k] >= 0 the slack it needs (a bound of the robustness margin of step k). The
  /// per-step rule (5.3.3) places targets independently per step, so a predicted path through a thin
  /// obstacle gives front-face rows at early steps and back-face rows at late ones, which no plan
  /// can satisfy. A row of obstacle i at step k that leaves keep_W[k] less slack than keep_margin[k]
  /// is recomputed by Algorithm 4 with keep_W[k] as the target (when keep_W[k] is outside U(i, k))
  /// and replaced if that gives keep_W[k] more slack. Every row is still an Algorithm 4 row (U on its
  /// unsafe side), so the region stays obstacle-free; when every kept position is outside its U the
  /// kept plan satisfies every row and the QP (which also admits the plan's inputs) stays feasible —
  /// the recursive feasibility of Ch. 7 Prop. 1 restored for the reach region.
  RegionInfo update(const ObstacleField& field, std::span<const geometry::Ellipsoid3> E,
                    std::span<const Vec3> predicted_W, std::span<const Vec3> box_lo,
                    std::span<const Vec3> box_hi, StepRegions& out, std::span<const Vec3> keep_W = {},
                    std::span<const double> keep_margin = {}) noexcept;
  /// Same with E_k = reach.position_ellipsoid(sets, k) and the targets = their centres.
  RegionInfo update(const ObstacleField& field, const reach::ForwardReach& reach,
                    const reach::ForwardReachSets& sets, StepRegions& out) noexcept;

  /// Per-step diagnostics of the last update (k = 1..N).
  [[nodiscard]] const ReachStepInfo& step_info(int k) const noexcept {
    return steps_[static_cast<std::size_t>(k)];
  }

 private:
  RegionInfo update_step(const ObstacleField& field, int k, const geometry::Ellipsoid3& E_k,
                         const Vec3& predicted_W, const Vec3* box_lo, const Vec3* box_hi, const Vec3* keep_W,
                         double keep_margin, HalfspaceSet& out) noexcept;
  Vec3 target_among(const ObstacleField& field, std::span<const int> candidates, int k,
                    const geometry::Ellipsoid3& E_k, const Vec3& predicted_W, const Vec3* box_lo,
                    const Vec3* box_hi, bool* moved, int* inside_obstacle) const noexcept;

  ReachRegionOptions options_;
  int vertex_capacity_ = 0;
  geometry::VertexMatrix mapped_vertices_;  // 3 x vertex_capacity_
  std::vector<ReachStepInfo> steps_;
  std::vector<geometry::Ellipsoid3> E_scratch_;
  std::vector<Vec3> target_scratch_;
  std::vector<int> candidates_;  // obstacles whose swept box meets the reach sets' box (capacity)
  std::vector<int> all_;         // 0..capacity-1 (public target_point)
};

}  // namespace safeteleop::region
