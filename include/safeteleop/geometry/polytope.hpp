#pragma once
// Convex polytope in R^3 (obstacles (4.2), safe regions, inflated obstacles (4.5), (6.38)),
// held in BOTH forms and kept consistent:
//   H-form  P(A, b) = { x : A x <= b },  A in R^{m x 3} with unit-norm rows, no redundant rows;
//   V-form  P = conv{ v_1, ..., v_n },   the v_j are exactly the vertices (extreme points).
//
// Full-dimensional polytopes have one row per facet (a box: 6 rows, 8 vertices).
// Flat polytopes (coplanar point sets, e.g. a zero-thickness wall) are SUPPORTED: the V-form is the
// planar convex polygon; the H-form is the two-sided plane (rows n and -n) plus one in-plane edge
// plane per polygon edge, so the H-form describes the same (zero-volume) set. `is_flat()` tells.
// Segments and single points are rejected (fewer than 3 affinely independent points).
//
// Setup (factories) allocates and throws InvalidArgument naming the field and value; the queries are
// noexcept and allocation-free. Units: metres, world frame W.

#include <span>
#include <vector>

#include <Eigen/Core>

#include "safeteleop/core/error.hpp"
#include "safeteleop/core/types.hpp"

namespace safeteleop::geometry {

/// m x 3 matrix of half-space normals (one per row).
using HalfspaceMatrix = Eigen::Matrix<double, Eigen::Dynamic, 3>;
/// 3 x n matrix of points (one per column).
using VertexMatrix = Eigen::Matrix<double, 3, Eigen::Dynamic>;

class Polytope {
 public:
  /// Axis-aligned box [lo, hi] (6 rows A = [I; -I], b = [hi; -lo], 8 vertices). Requires lo <= hi
  /// componentwise; a box with exactly one zero extent is a flat rectangle (see class comment),
  /// two or three zero extents are rejected.
  [[nodiscard]] static Polytope box(const Vec3& lo, const Vec3& hi);

  /// Convex hull of `points` (geometry/hull.hpp): duplicates (closer than a relative 1e-9 of the
  /// cloud's size) are merged, coplanar facets merged, the vertices are input points.
  /// Throws for NaN/Inf ("points[i]") and for fewer than 3 affinely independent points.
  [[nodiscard]] static Polytope from_vertices(std::span<const Vec3> points);
  [[nodiscard]] static Polytope from_vertices(const VertexMatrix& points);

  /// Polytope {x : A x <= b}. Rows are normalised (a_i/|a_i|, b_i/|a_i|); zero rows with b_i >= 0
  /// and redundant or duplicate rows are dropped; the vertices are enumerated. Throws for NaN/Inf
  /// ("A(i, j)", "b[i]"), size mismatch, a zero row with b_i < 0, an unbounded set (recession
  /// direction reported), an empty set, or a set that is a segment or a point.
  [[nodiscard]] static Polytope from_halfspaces(const HalfspaceMatrix& A, const VecX& b);

  [[nodiscard]] const HalfspaceMatrix& A() const noexcept { return A_; }
  [[nodiscard]] const VecX& b() const noexcept { return b_; }
  /// Vertices, one per column (3 x num_vertices()).
  [[nodiscard]] const VertexMatrix& vertices() const noexcept { return V_; }
  [[nodiscard]] int num_halfspaces() const noexcept { return static_cast<int>(A_.rows()); }
  [[nodiscard]] int num_vertices() const noexcept { return static_cast<int>(V_.cols()); }
  /// True for a planar polygon (zero volume); then plane_normal() is the unit normal n with the
  /// first two rows of the H-form being n and -n.
  [[nodiscard]] bool is_flat() const noexcept { return flat_; }
  [[nodiscard]] const Vec3& plane_normal() const noexcept { return plane_normal_; }

  /// max_i (a_i^T p - b_i): the signed distance to the nearest facet plane (exact signed distance
  /// for p inside; a lower bound of the distance for p outside). noexcept, allocation-free.
  [[nodiscard]] double max_violation(const Vec3& p_W) const noexcept;
  /// max_violation(p) <= tol  [m].
  [[nodiscard]] bool contains(const Vec3& p_W, double tol = 1e-9) const noexcept;

  /// P + d (both forms shifted; b_i += a_i^T d).
  [[nodiscard]] Polytope translated(const Vec3& d_W) const;
  /// Mean of the vertices (an interior point of P, or of the polygon if flat; not the centre of mass).
  [[nodiscard]] Vec3 centroid() const noexcept;

  /// Builds a polytope from already-consistent data (used by the factories; no checks beyond sizes).
  static Polytope from_consistent(HalfspaceMatrix A, VecX b, VertexMatrix V, bool flat,
                                  const Vec3& plane_normal = Vec3::Zero());
  /// Real time: overwrites this polytope in place with already-consistent data (the contract of
  /// from_consistent: unit rows, no redundant row, V exactly the vertices; not checked) of exactly its
  /// current sizes (A: num_halfspaces() x 3, b: num_halfspaces(), V: 3 x num_vertices()), so its storage
  /// is reused. noexcept, allocation-free; returns false and leaves the polytope unchanged when a size
  /// differs. Used by region::SensorObstacles (a fixed face structure rewritten every sensor frame).
  bool assign_consistent(const HalfspaceMatrix& A, const VecX& b, const VertexMatrix& V, bool flat,
                         const Vec3& plane_normal = Vec3::Zero()) noexcept;

 private:
  Polytope() = default;
  HalfspaceMatrix A_;
  VecX b_;
  VertexMatrix V_;
  bool flat_ = false;
  Vec3 plane_normal_ = Vec3::Zero();
};

/// Status of the real-time vertex enumeration.
enum class VertexEnumerationStatus {
  kOk,                ///< all vertices written
  kCapacityExceeded,  ///< more vertices than out.cols(); the first out.cols() were written
  kInvalidInput,      ///< size mismatch or non-finite data; nothing written
};

struct VertexEnumerationResult {
  int count = 0;
  VertexEnumerationStatus status = VertexEnumerationStatus::kOk;
};

/// Vertices of {x : A x <= b} (rows of A must be unit norm) by brute force over row triples:
/// every non-singular triple (|det| > 1e-12) whose intersection point satisfies all rows within
/// `tol` [m] is a vertex; points closer than `tol` are merged. O(m^4): meant for small m (<= ~30).
/// Writes into the preallocated columns of `out` (capacity = out.cols()). noexcept, allocation-free.
/// It does not check boundedness (from_halfspaces does).
VertexEnumerationResult enumerate_vertices(const Eigen::Ref<const HalfspaceMatrix>& A,
                                           const Eigen::Ref<const VecX>& b, double tol,
                                           Eigen::Ref<VertexMatrix> out) noexcept;

}  // namespace safeteleop::geometry
