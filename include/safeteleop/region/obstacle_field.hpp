#pragma once
// Obstacles prepared for the safe-region algorithms: their UNDESIRABLE SETS (what the vehicle's
// reference point must stay out of), built at setup, only translated online.
//
// Static obstacle (Ch. 4-5): shape P_B = {x : A x <= b} given in its own frame (a geometry::Polytope);
// undesirable set  U = P_B (+) B(0, r) + d_W,  r = vehicle_radius + safety_distance, i.e. the rows
// A x <= b + r + A d ((4.5) with R = R_u, and 5.3.5 with R_u + d_s; rows are unit norm) and the vertex
// enumeration of that H-form. d_W is the online translation (set_translation): it shifts the offsets
// and the vertices only, so the per-cycle cost is zero (the algorithms work in the obstacle frame).
// Also prepared at setup: the Loewner-John ellipsoid of U (4.14)-(4.17) for BROD (reach/brod.hpp).
//
// Moving obstacle with uncertain motion (Ch. 6, (6.30)-(6.42)); other vehicles are moving obstacles:
//   x_c = [p_c; v_c],  x_c[k+1] = A_d x_c[k] + B_d u_c[k]  (3.28, the same Ts as the vehicle),
//   x_c[0] in E(x_c0, Q_c0),  u_c[k] in E(q_uc, Q_uc)  ((6.50)-(6.52)),
// reach ellipsoids E(q_c[k], Q_c[k]) (reach::forward_reach_shapes, discrete ZOH form, precomputed:
// they are time invariant), projected onto position by the shadow E(q_p[k], Q_pp[k]) (the top-left
// block; (6.32)-(6.34) is the same projection written with Q^-1), and the undesirable set of step k is
// Proposition 1 (6.35)-(6.42) followed by the sphere inflation:
//   U[k] = { x : A x <= b + A q_p[k] + |A L_k|_row + r },   L_k L_k^T = Q_pp[k],
// which contains p_c[k] + P_B (+) B(0, r) for every admissible obstacle trajectory. The shape part
// (b + |A L_k|_row + r and its vertices) is precomputed for k = 0..N; online set_state() only
// propagates the centres q_c[k+1] = A_d q_c[k] + B_d q_uc.
//
// Indexing: obstacle index i = 0..size()-1 (order of add_*), with a user id; step k = 0..N (static
// obstacles ignore k). Setup (add_*, replace_*) allocates and throws InvalidArgument naming the field;
// the accessors and online setters are noexcept and allocation-free, and so are try_add_static /
// try_replace_static (a static obstacle into preallocated slot storage, ObstacleFieldOptions::slot_rows:
// the same numbers as add_static / replace_static, see geometry::inflate_into).

#include <memory>
#include <span>
#include <vector>

#include "safeteleop/core/types.hpp"
#include "safeteleop/geometry/ellipsoid.hpp"
#include "safeteleop/geometry/inflation.hpp"
#include "safeteleop/geometry/lowner_john.hpp"
#include "safeteleop/geometry/polytope.hpp"

namespace safeteleop::region {

struct ObstacleFieldOptions {
  double vehicle_radius = 0.3;   ///< R_u [m], >= 0 (4.5)
  double safety_distance = 0.1;  ///< d_s [m], >= 0 (5.3.5; 10 cm in the experiments)
  double Ts = 1.5 / 45.0;        ///< sample time of the horizon [s] (moving obstacles), > 0
  int horizon = 45;              ///< N (moving obstacles get sets for k = 0..N), >= 1
  int capacity = 1024;           ///< maximum number of obstacles, >= 1
  bool lowner_john = true;       ///< compute the Loewner-John ellipsoids (needed for BROD only)
  /// Moving obstacles: facet offsets from the EXACT support of the obstacle's reachable positions at step k,
  /// h(a) = |L_0^T P_k^T a| + sum_j |L_u^T G_j^T a| (P_k, G_j the position rows of A_d^k and A_d^j B_d), the
  /// tightest offsets with the shape's normals of shape (+) (A_d^k E(0, Q_c0) (+) sum_j A_d^j B_d E(0,
  /// Q_uc)). false (default): the thesis's (6.38) with the recursive ellipsoidal over-approximation of that
  /// sum (6.32)-(6.34), which is larger. The position ellipsoids position_reach() are the thesis's either
  /// way.
  bool exact_obstacle_support = false;
  /// Faces of the largest shape try_add_static / try_replace_static take without allocating (0 = those
  /// are unavailable). Every slot is preallocated for an undesirable set of slot_rows rows and
  /// 2 * slot_rows vertices (V <= 2 F - 4 for a 3-polytope), plus one workspace; in [0, 512].
  int slot_rows = 0;

  /// Throws InvalidArgument naming the bad field and value.
  void validate() const;
  /// r = vehicle_radius + safety_distance [m].
  [[nodiscard]] double inflation_radius() const noexcept { return vehicle_radius + safety_distance; }
};

/// Uncertain motion model of a moving obstacle ((6.50)-(6.52) defaults; e = 1e-6 for the flat axes).
struct MovingObstacleModel {
  Mat6 Q_c0 = (Vec6() << 0.05 * 0.05, 1e-6, 1e-6, 0.1 * 0.1, 1e-6, 1e-6).finished().asDiagonal();
  Mat3 Q_uc = Vec3(0.1 * 0.1, 1e-6, 1e-6).asDiagonal();
  /// Throws InvalidArgument naming "Q_c0" / "Q_uc" (non-finite, non-symmetric, not PSD).
  void validate() const;
};

class ObstacleField {
 public:
  explicit ObstacleField(const ObstacleFieldOptions& options = {});

  // ---- setup (allocating, throwing) ----
  /// Adds a static obstacle with shape `shape_B` (its own frame; translation 0 until set_translation).
  /// Returns its index. Throws naming "capacity" (full) or "id" (duplicate). Flat polytopes are fine.
  int add_static(int id, const geometry::Polytope& shape_B);
  /// Adds a moving obstacle; its state starts at x_c0 = 0 (call set_state). Returns its index.
  int add_moving(int id, const geometry::Polytope& shape_B, const MovingObstacleModel& model = {});
  /// Replaces obstacle i (same index and id, translation 0 until set) by a static / moving obstacle of
  /// shape `shape_B`: the work of add_static / add_moving for this one shape, the other obstacles are
  /// untouched. The new entry is computed in full before it replaces the old one (if it throws, i is
  /// unchanged). Throws naming "i" (out of range) and what add_* throws. max_rows() / max_vertices() only
  /// grow.
  void replace_static(int i, const geometry::Polytope& shape_B);
  void replace_moving(int i, const geometry::Polytope& shape_B, const MovingObstacleModel& model = {});

  // ---- registration without allocation (noexcept; options().slot_rows > 0) ----
  /// add_static / replace_static into the preallocated storage of the slot: false (nothing changed) if
  /// the field is full, i is out of range, slot_rows is 0, the shape has more faces than slot_rows or its
  /// undesirable set more vertices than the slot holds, or it is flat with r = 0 (call add_static then).
  /// For a duplicate id try_add_static returns false too. Work: O(F^4) for F faces, plus the
  /// Loewner-John ellipsoid if options().lowner_john.
  [[nodiscard]] bool try_add_static(int id, const geometry::Polytope& shape_B) noexcept;
  [[nodiscard]] bool try_replace_static(int i, const geometry::Polytope& shape_B) noexcept;

  // ---- online (noexcept, allocation-free) ----
  /// Static obstacle i: translation d_W [m]. Moving obstacle: set_state([d; 0], 0). False (nothing
  /// changed) if i is out of range or d is not finite.
  bool set_translation(int i, const Vec3& d_W) noexcept;
  /// Moving obstacle i: current state estimate x_c0 = [p; v] (centre of E(x_c0, Q_c0)) and input centre
  /// q_uc [m/s^2]; propagates the centres. Static obstacle: sets the translation to p (v, q_uc ignored).
  /// False (nothing changed) if i is out of range or an input is not finite.
  bool set_state(int i, const Vec6& x_c0, const Vec3& q_uc = Vec3::Zero()) noexcept;

  // ---- queries (noexcept, allocation-free; preconditions 0 <= i < size(), 0 <= k <= horizon()) ----
  [[nodiscard]] const ObstacleFieldOptions& options() const noexcept { return options_; }
  [[nodiscard]] int size() const noexcept { return size_; }
  [[nodiscard]] int horizon() const noexcept { return options_.horizon; }
  [[nodiscard]] int id(int i) const noexcept { return entry(i).id; }
  /// Index of the obstacle with this id, or -1.
  [[nodiscard]] int index_of(int id) const noexcept;
  [[nodiscard]] bool is_moving(int i) const noexcept { return entry(i).moving; }
  /// Largest row / vertex count of any undesirable set (workspace sizes).
  [[nodiscard]] int max_rows() const noexcept { return max_rows_; }
  [[nodiscard]] int max_vertices() const noexcept { return max_vertices_; }

  /// Undesirable set of obstacle i at step k in its own frame: U_rel = {y : A y <= b_rel}, vertices
  /// V_rel; the world set is U = U_rel + translation(i, k).
  /// Views into the field's storage (valid until obstacle i is replaced).
  [[nodiscard]] Eigen::Map<const geometry::HalfspaceMatrix> normals(int i, int k) const noexcept;
  [[nodiscard]] Eigen::Map<const VecX> offsets_relative(int i, int k) const noexcept;
  [[nodiscard]] Eigen::Map<const geometry::VertexMatrix> vertices_relative(int i, int k) const noexcept;
  /// Static: d_W; moving: the position centre q_p[k] of the obstacle's reach set [m].
  [[nodiscard]] const Vec3& translation(int i, int k) const noexcept;

  /// Axis-aligned bounding box of U_rel(i, k) (tight: from its vertices), obstacle frame; the world
  /// box is [lo + translation, hi + translation]. Used as an exact-disjointness prefilter.
  [[nodiscard]] const Vec3& box_lower_relative(int i, int k) const noexcept;
  [[nodiscard]] const Vec3& box_upper_relative(int i, int k) const noexcept;
  /// True if the world box of U(i, k) and [lo_W, hi_W] overlap (touching counts as overlap).
  [[nodiscard]] bool box_overlaps(int i, int k, const Vec3& lo_W, const Vec3& hi_W) const noexcept;
  /// World box of U(i, k) united over k = 0..horizon() (static: the one box), refreshed by the setters.
  [[nodiscard]] const Vec3& sweep_lower(int i) const noexcept { return entry(i).sweep_lo; }
  [[nodiscard]] const Vec3& sweep_upper(int i) const noexcept { return entry(i).sweep_hi; }

  /// max_j (a_j^T p - b_j) of the world undesirable set (signed distance to the nearest facet plane).
  [[nodiscard]] double max_violation(int i, int k, const Vec3& p_W) const noexcept;
  [[nodiscard]] bool contains(int i, int k, const Vec3& p_W, double tol = 1e-9) const noexcept {
    return max_violation(i, k, p_W) <= tol;
  }
  /// Loewner-John ellipsoid of the static undesirable set (moving: of U_rel at k = 0), world frame.
  /// The point {translation} if options().lowner_john is false.
  [[nodiscard]] geometry::Ellipsoid3 lowner_john(int i) const noexcept;
  /// Moving obstacle: position reach ellipsoid E(q_p[k], Q_pp[k]) of the obstacle's reference point
  /// (static: the point {d_W}).
  [[nodiscard]] geometry::Ellipsoid3 position_reach(int i, int k) const noexcept;

  /// World undesirable set as a Polytope (allocating; tests and viewers).
  [[nodiscard]] geometry::Polytope undesirable_polytope(int i, int k = 0) const;

 private:
  // Storage of one obstacle: per step s < steps, rows(s) x 3 normals (column-major), rows(s) offsets and
  // 3 x vertices(s) vertices, at a stride of 4 row_cap + 3 vertex_cap doubles in `data`.
  struct Entry {
    int id = -1;
    bool moving = false;
    int steps = 0;  // 1 static, horizon + 1 moving
    int row_cap = 0, vertex_cap = 0;
    std::vector<double> data;
    std::vector<int> rows, vertices;                        // per step
    std::vector<Mat3> Q_pp;                                 // moving: position shadow shapes per step
    std::vector<Vec3> centers;                              // translation per step
    std::vector<Vec3> box_lo, box_hi;                       // per step: bounding box of V_rel
    Vec3 sweep_lo = Vec3::Zero(), sweep_hi = Vec3::Zero();  // world box over all steps
    geometry::Ellipsoid3 lj_rel;                            // Loewner-John ellipsoid of U_rel (step 0)
    [[nodiscard]] std::size_t stride() const noexcept {
      return 4 * static_cast<std::size_t>(row_cap) + 3 * static_cast<std::size_t>(vertex_cap);
    }
    [[nodiscard]] const double* A(std::size_t s) const noexcept { return data.data() + s * stride(); }
    [[nodiscard]] const double* b(std::size_t s) const noexcept { return A(s) + 3 * row_cap; }
    [[nodiscard]] const double* V(std::size_t s) const noexcept { return b(s) + row_cap; }
  };
  /// One undesirable set as computed at setup (allocating).
  struct StepSet {
    geometry::HalfspaceMatrix A;
    VecX b;
    geometry::VertexMatrix V;
  };
  [[nodiscard]] const Entry& entry(int i) const noexcept { return entries_[static_cast<std::size_t>(i)]; }
  [[nodiscard]] static std::size_t step_index(const Entry& e, int k) noexcept {
    return e.moving ? static_cast<std::size_t>(k) : 0u;
  }
  /// Sizes e for `steps` steps of at least rows x vertices (allocating only to grow).
  void reserve_entry(Entry& e, int steps, int rows, int vertices) const;
  static void store_step(Entry& e, std::size_t s, const Eigen::Ref<const geometry::HalfspaceMatrix>& A,
                         const Eigen::Ref<const VecX>& b,
                         const Eigen::Ref<const geometry::VertexMatrix>& V) noexcept;
  void fill_static(Entry& e, int id, const geometry::Polytope& shape_B) const;
  void fill_moving(Entry& e, int id, const geometry::Polytope& shape_B,
                   const MovingObstacleModel& model) const;
  [[nodiscard]] bool try_fill_static(Entry& e, int id, const geometry::Polytope& shape_B) noexcept;
  void finish_entry(Entry& e) noexcept;
  /// add_static / add_moving: checks capacity and id, fills the next preallocated slot with fill(entry) and
  /// appends it; on a throw the slot keeps its storage and the field is unchanged.
  template <typename Fill>
  int append_entry(int id, Fill&& fill);
  static void refresh_sweep(Entry& e) noexcept;

  ObstacleFieldOptions options_;
  Mat6 A_d_;
  Mat63 B_d_;
  std::vector<Entry> entries_;  // options_.capacity entries, the first size_ in use
  int size_ = 0;
  int max_rows_ = 0;
  int max_vertices_ = 0;
  // try_*_static workspace (options_.slot_rows > 0)
  std::unique_ptr<geometry::InflationWorkspace> inflation_;
  std::unique_ptr<geometry::LownerJohnSolver<3>> lj_solver_;
  std::vector<Vec3> lj_points_;
};

}  // namespace safeteleop::region
