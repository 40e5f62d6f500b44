#pragma once
// Inflation of polytopes by a ball or an ellipsoid and the inner approximation of the Pontryagin
// difference with an ellipsoid.
//
// With h_E(a) = a^T q + |L^T a| the support function of E(q, Q), Q = L L^T:
//   (4.5)        sphere:  b_i + R |a_i|                  outer approximation of P (+) B(0, R),
//                                                        exact on the faces (supporting planes);
//   (6.38)       Prop. 1: b_i + a_i^T q + |L^T a_i|      outer approximation of P (+) E (the thesis
//                                                        writes "- A q"; with y in E added, (+q));
//   (6.37)/(6.44) Prop. 2: b_i - a_i^T q - |L^T a_i|     inner approximation of P (-) E; for an
//                                                        H-form P it is EXACT: {z : z + E in P};
//   (7.27)       Prop. 3: b - A K q - |A K L|_row        the same for a polytope of ANY dimension
//                                                        tightened by the mapped ellipsoid K E
//                                                        (K = I: state constraints; K = feedback
//                                                        gain: input constraints of tube MPC).
// |.|_row is the vector of row-wise Euclidean norms (6.39), (7.28).
//
// Setup functions return a Polytope (both forms): the vertex set of an inflated polytope is the
// vertex enumeration of the inflated H-form (what the separating-plane QP (4.24), (5.8) needs), not
// the vertices of the exact (rounded) Minkowski sum. Real-time functions only shift the offsets,
// write into caller storage, are noexcept and allocation-free; follow them with enumerate_vertices()
// (polytope.hpp) into a preallocated buffer if the vertices are needed online.

#include <optional>
#include <vector>

#include "safeteleop/geometry/ellipsoid.hpp"
#include "safeteleop/geometry/polytope.hpp"

namespace safeteleop::geometry {

enum class InflationStatus {
  kOk,
  kSizeMismatch,  ///< inconsistent dimensions; b_out untouched
  kInvalidInput,  ///< negative/non-finite radius or a non-finite result; b_out untouched
};

// ---- setup (allocating, throwing) ----

/// (4.5) P inflated by a ball of radius R >= 0 ("radius" named in the error).
[[nodiscard]] Polytope inflate(const Polytope& P, double radius);
/// (6.38) Outer polytope of P (+) E: same normals, b_i + a_i^T q + |L^T a_i|.
[[nodiscard]] Polytope inflate(const Polytope& P, const Ellipsoid3& E);
/// (6.44) Inner approximation (exact in H-form) of P (-) E; std::nullopt when it is empty or
/// degenerates to a segment or a point.
[[nodiscard]] std::optional<Polytope> pontryagin_difference(const Polytope& P, const Ellipsoid3& E);

// ---- real time (noexcept, allocation-free) ----

/// (4.5) b_out_i = b_i + R |a_i| for any rows (A: m x 3, b, b_out: m).
InflationStatus inflate_offsets(const Eigen::Ref<const HalfspaceMatrix>& A, const Eigen::Ref<const VecX>& b,
                                double radius, Eigen::Ref<VecX> b_out) noexcept;
/// (6.38) b_out_i = b_i + a_i^T q + |L^T a_i|, L any factor with L L^T = Q.
InflationStatus inflate_offsets(const Eigen::Ref<const HalfspaceMatrix>& A, const Eigen::Ref<const VecX>& b,
                                const Vec3& q, const Mat3& L, Eigen::Ref<VecX> b_out) noexcept;
/// Same with E's Cholesky factor.
InflationStatus inflate_offsets(const Eigen::Ref<const HalfspaceMatrix>& A, const Eigen::Ref<const VecX>& b,
                                const Ellipsoid3& E, Eigen::Ref<VecX> b_out) noexcept;
/// (6.44) b_out_i = b_i - a_i^T q - |L^T a_i|.
InflationStatus pontryagin_offsets(const Eigen::Ref<const HalfspaceMatrix>& A,
                                   const Eigen::Ref<const VecX>& b, const Vec3& q, const Mat3& L,
                                   Eigen::Ref<VecX> b_out) noexcept;
InflationStatus pontryagin_offsets(const Eigen::Ref<const HalfspaceMatrix>& A,
                                   const Eigen::Ref<const VecX>& b, const Ellipsoid3& E,
                                   Eigen::Ref<VecX> b_out) noexcept;

/// (7.27) Any dimension: b_out = b - A K q - |A K L|_row, so that every z with A z <= b_out
/// satisfies A (z + K y) <= b for all y in E(q, L L^T), i.e. P(A, b_out) = P(A, b) (-) K E
/// (exact in H-form). A: m x p, K: p x n, q: n, L: n x n, b, b_out: m.
InflationStatus tighten_offsets(const Eigen::Ref<const MatX>& A, const Eigen::Ref<const VecX>& b,
                                const Eigen::Ref<const MatX>& K, const Eigen::Ref<const VecX>& q,
                                const Eigen::Ref<const MatX>& L, Eigen::Ref<VecX> b_out) noexcept;
/// (7.27) with K = I (A: m x n).
InflationStatus tighten_offsets(const Eigen::Ref<const MatX>& A, const Eigen::Ref<const VecX>& b,
                                const Eigen::Ref<const VecX>& q, const Eigen::Ref<const MatX>& L,
                                Eigen::Ref<VecX> b_out) noexcept;

/// Workspace of inflate_into (setup: allocates for polytopes of up to `max_rows` rows; the vertex
/// enumeration needs C(max_rows, 3) candidate columns). The result of the last inflate_into() is read
/// through A(), b(), V().
class InflationWorkspace {
 public:
  /// Throws InvalidArgument naming "max_rows" (must be in [4, 512]).
  explicit InflationWorkspace(int max_rows);
  [[nodiscard]] int max_rows() const noexcept { return max_rows_; }
  [[nodiscard]] Eigen::Map<const HalfspaceMatrix> A() const noexcept { return {A_out_.data(), rows_, 3}; }
  [[nodiscard]] Eigen::Map<const VecX> b() const noexcept { return {b_out_.data(), rows_}; }
  [[nodiscard]] Eigen::Map<const VertexMatrix> V() const noexcept { return {V_.data(), 3, vertices_}; }

 private:
  friend InflationStatus inflate_into(const Polytope& P, double radius, InflationWorkspace& ws) noexcept;
  friend InflationStatus halfspaces_into(const Eigen::Ref<const HalfspaceMatrix>& A,
                                         const Eigen::Ref<const VecX>& b, InflationWorkspace& ws) noexcept;
  /// Polytope::from_halfspaces(A, b) computed into `ws` the same way (no boundedness check: for rows of a
  /// bounded polytope with any offsets that leave it non-empty the recession cone is {0}); the statuses
  /// of inflate_into. Used for the inflations (6.38) then (4.5) of a moving obstacle's step sets.
  InflationStatus halfspaces_into(const Eigen::Ref<const HalfspaceMatrix>& A, const Eigen::Ref<const VecX>& b,
                                  InflationWorkspace& ws) noexcept;
  int max_rows_ = 0;
  Eigen::Index rows_ = 0, vertices_ = 0;
  std::vector<double> A_, b_, A_out_, b_out_;  // m x 3 col-major (normalised H-form), its facet rows
  std::vector<double> V_, on_, diff_;          // 3 x C(m, 3) candidates; vertices on a facet; rank work
};

/// (4.5) the polytope inflate(P, radius) returns (radius > 0; P itself for radius 0), computed into `ws`
/// without allocating: the same arithmetic (row normalisation, enumerate_vertices of the inflated H-form
/// with the same tolerance, the same facet filter), so the same numbers; the boundedness check of
/// Polytope::from_halfspaces is not repeated (the inflated H-form of a polytope has its recession cone,
/// {0}). kSizeMismatch: more rows than ws.max_rows(); kInvalidInput: a bad radius, an empty or
/// lower-dimensional result, or a flat one (the hull inflate() would call allocates). noexcept.
InflationStatus inflate_into(const Polytope& P, double radius, InflationWorkspace& ws) noexcept;
/// Polytope::from_halfspaces(A, b) computed into `ws` the same way (no boundedness check: for rows of a
/// bounded polytope with any offsets that leave it non-empty the recession cone is {0}); the statuses
/// of inflate_into. Used for the inflations (6.38) then (4.5) of a moving obstacle's step sets.
InflationStatus halfspaces_into(const Eigen::Ref<const HalfspaceMatrix>& A, const Eigen::Ref<const VecX>& b,
                                InflationWorkspace& ws) noexcept;

/// Convenience for fixed-size ellipsoids (L = E.cholesky_factor()); noexcept, allocation-free.
template <int N>
InflationStatus tighten_offsets(const Eigen::Ref<const MatX>& A, const Eigen::Ref<const VecX>& b,
                                const Eigen::Ref<const MatX>& K, const Ellipsoid<N>& E,
                                Eigen::Ref<VecX> b_out) noexcept {
  const Mat<N, N> L = E.cholesky_factor();
  return tighten_offsets(A, b, K, E.center(), L, b_out);
}
template <int N>
InflationStatus tighten_offsets(const Eigen::Ref<const MatX>& A, const Eigen::Ref<const VecX>& b,
                                const Ellipsoid<N>& E, Eigen::Ref<VecX> b_out) noexcept {
  const Mat<N, N> L = E.cholesky_factor();
  return tighten_offsets(A, b, E.center(), L, b_out);
}

}  // namespace safeteleop::geometry
