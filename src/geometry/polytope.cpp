#include "safeteleop/geometry/polytope.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/LU>
#include <Eigen/QR>

#include "safeteleop/geometry/hull.hpp"

namespace safeteleop::geometry {
namespace {

std::vector<Vec3> columns(const VertexMatrix& V) {
  std::vector<Vec3> pts(static_cast<std::size_t>(V.cols()));
  for (Eigen::Index j = 0; j < V.cols(); ++j) pts[static_cast<std::size_t>(j)] = V.col(j);
  return pts;
}

// Affine dimension of a point set (numerical, relative to its size).
int affine_dimension(const VertexMatrix& V, double tol) {
  if (V.cols() <= 1) return 0;
  MatX D(3, V.cols() - 1);
  for (Eigen::Index j = 1; j < V.cols(); ++j) D.col(j - 1) = V.col(j) - V.col(0);
  Eigen::ColPivHouseholderQR<MatX> qr(D);
  const double scale = std::max(D.cwiseAbs().maxCoeff(), 1e-300);
  qr.setThreshold(std::max(tol / scale, 1e-12));
  return static_cast<int>(qr.rank());
}

}  // namespace

Polytope Polytope::from_consistent(HalfspaceMatrix A, VecX b, VertexMatrix V, bool flat,
                                   const Vec3& plane_normal) {
  require(A.rows() == b.size(), "b", "size must equal the number of rows of A", b.size());
  Polytope P;
  P.A_ = std::move(A);
  P.b_ = std::move(b);
  P.V_ = std::move(V);
  P.flat_ = flat;
  P.plane_normal_ = plane_normal;
  return P;
}

bool Polytope::assign_consistent(const HalfspaceMatrix& A, const VecX& b, const VertexMatrix& V, bool flat,
                                 const Vec3& plane_normal) noexcept {
  if (A.rows() != A_.rows() || b.size() != b_.size() || V.cols() != V_.cols()) return false;
  A_ = A;  // same sizes: Eigen copies into the existing storage
  b_ = b;
  V_ = V;
  flat_ = flat;
  plane_normal_ = plane_normal;
  return true;
}

Polytope Polytope::box(const Vec3& lo, const Vec3& hi) {
  require_finite("lo", lo);
  require_finite("hi", hi);
  for (int i = 0; i < 3; ++i) {
    require(lo(i) <= hi(i), "hi", "must be >= lo componentwise", hi);
  }
  const int zero_extents = (lo.array() == hi.array()).count();
  require(zero_extents <= 1, "hi", "box with two or three zero extents (a segment or a point)", hi);
  VertexMatrix V(3, 8);
  for (int k = 0; k < 8; ++k) {
    V.col(k) = Vec3((k & 1) ? hi.x() : lo.x(), (k & 2) ? hi.y() : lo.y(), (k & 4) ? hi.z() : lo.z());
  }
  if (zero_extents == 1) return from_vertices(V);
  HalfspaceMatrix A(6, 3);
  A.topRows<3>().setIdentity();
  A.bottomRows<3>() = -Mat3::Identity();
  VecX b(6);
  b << hi, -lo;
  return from_consistent(std::move(A), std::move(b), std::move(V), false);
}

Polytope Polytope::from_vertices(std::span<const Vec3> points) {
  const ConvexHull hull = convex_hull(points);
  VertexMatrix V(3, static_cast<Eigen::Index>(hull.vertex_indices.size()));
  for (std::size_t j = 0; j < hull.vertex_indices.size(); ++j) {
    V.col(static_cast<Eigen::Index>(j)) = points[static_cast<std::size_t>(hull.vertex_indices[j])];
  }
  return from_consistent(hull.A, hull.b, std::move(V), hull.flat, hull.plane_normal);
}

Polytope Polytope::from_vertices(const VertexMatrix& points) {
  const std::vector<Vec3> pts = columns(points);
  return from_vertices(std::span<const Vec3>(pts));
}

Polytope Polytope::from_halfspaces(const HalfspaceMatrix& A_in, const VecX& b_in) {
  require(A_in.rows() == b_in.size(), "b", "size must equal the number of rows of A", b_in.size());
  require(A_in.rows() >= 1, "A", "needs at least one row", A_in.rows());
  require_finite("A", A_in);
  require_finite("b", b_in);

  // Normalise rows; drop zero rows that are trivially satisfied.
  const double a_scale = A_in.cwiseAbs().maxCoeff();
  HalfspaceMatrix A(A_in.rows(), 3);
  VecX b(b_in.size());
  Eigen::Index m = 0;
  for (Eigen::Index i = 0; i < A_in.rows(); ++i) {
    const double nrm = A_in.row(i).norm();
    if (nrm <= 1e-12 * a_scale || nrm == 0.0) {
      require(b_in(i) >= 0.0, "b[" + std::to_string(i) + "]",
              "row " + std::to_string(i) + " of A is zero and b is negative: the set is empty", b_in(i));
      continue;
    }
    A.row(m) = A_in.row(i) / nrm;
    b(m) = b_in(i) / nrm;
    ++m;
  }
  require(m >= 1, "A", "all rows are zero: the set is unbounded", A_in);
  A.conservativeResize(m, 3);
  b.conservativeResize(m);

  // Boundedness: the recession cone {d : A d <= 0} must be {0}; its intersection with the unit box
  // is a polytope whose vertices are all 0 iff the cone is trivial.
  {
    HalfspaceMatrix C(m + 6, 3);
    C.topRows(m) = A;
    C.middleRows(m, 3).setIdentity();
    C.bottomRows(3) = -Mat3::Identity();
    VecX c = VecX::Zero(m + 6);
    c.tail(6).setOnes();
    const Eigen::Index rows = m + 6;
    VertexMatrix cone_vertices(3, rows * (rows - 1) * (rows - 2) / 6);
    const VertexEnumerationResult r = enumerate_vertices(C, c, 1e-10, cone_vertices);
    for (int j = 0; j < r.count; ++j) {
      require(cone_vertices.col(j).cwiseAbs().maxCoeff() <= 1e-7, "A",
              "the half-space set is unbounded (recession direction given)",
              cone_vertices.col(j).transpose().eval());
    }
  }

  // Vertex enumeration.
  const double tol = 1e-9 * (1.0 + b.cwiseAbs().maxCoeff());
  const Eigen::Index triples = m * (m - 1) * (m - 2) / 6;
  VertexMatrix V(3, std::max<Eigen::Index>(triples, 1));
  const VertexEnumerationResult r = enumerate_vertices(A, b, tol, V);
  require(r.count > 0, "b", "the half-space set is empty", b.transpose().eval());
  V.conservativeResize(3, r.count);

  const int dim = affine_dimension(V, tol);
  require(dim >= 2, "b", "the half-space set is a segment or a point (not a polytope obstacle)",
          b.transpose().eval());
  if (dim == 2) return from_vertices(V);  // flat: canonical two-sided plane + edge planes

  // Keep the facet rows: active at >= 3 affinely independent vertices; drop duplicates.
  HalfspaceMatrix A_out(m, 3);
  VecX b_out(m);
  Eigen::Index k = 0;
  for (Eigen::Index i = 0; i < m; ++i) {
    VertexMatrix on(3, V.cols());
    Eigen::Index cnt = 0;
    for (Eigen::Index j = 0; j < V.cols(); ++j) {
      if (std::abs(A.row(i).dot(V.col(j)) - b(i)) <= 10.0 * tol) on.col(cnt++) = V.col(j);
    }
    if (cnt < 3) continue;
    on.conservativeResize(3, cnt);
    if (affine_dimension(on, tol) < 2) continue;
    bool duplicate = false;
    for (Eigen::Index r2 = 0; r2 < k; ++r2) {
      if ((A_out.row(r2) - A.row(i)).norm() <= 1e-9) duplicate = true;
    }
    if (duplicate) continue;
    A_out.row(k) = A.row(i);
    b_out(k) = b(i);
    ++k;
  }
  A_out.conservativeResize(k, 3);
  b_out.conservativeResize(k);
  return from_consistent(std::move(A_out), std::move(b_out), std::move(V), false);
}

double Polytope::max_violation(const Vec3& p_W) const noexcept {
  double worst = -INFINITY;
  for (Eigen::Index i = 0; i < A_.rows(); ++i) {
    worst = std::max(worst, A_(i, 0) * p_W.x() + A_(i, 1) * p_W.y() + A_(i, 2) * p_W.z() - b_(i));
  }
  return worst;
}

bool Polytope::contains(const Vec3& p_W, double tol) const noexcept { return max_violation(p_W) <= tol; }

Polytope Polytope::translated(const Vec3& d_W) const {
  require_finite("d", d_W);
  Polytope P = *this;
  P.b_ += A_ * d_W;
  P.V_.colwise() += d_W;
  return P;
}

Vec3 Polytope::centroid() const noexcept {
  if (V_.cols() == 0) return Vec3::Zero();
  return V_.rowwise().mean();
}

VertexEnumerationResult enumerate_vertices(const Eigen::Ref<const HalfspaceMatrix>& A,
                                           const Eigen::Ref<const VecX>& b, double tol,
                                           Eigen::Ref<VertexMatrix> out) noexcept {
  VertexEnumerationResult res;
  const Eigen::Index m = A.rows();
  if (b.size() != m || !std::isfinite(tol) || tol < 0.0) {
    res.status = VertexEnumerationStatus::kInvalidInput;
    return res;
  }
  for (Eigen::Index i = 0; i < m; ++i) {
    if (!std::isfinite(b(i)) || !A.row(i).allFinite()) {
      res.status = VertexEnumerationStatus::kInvalidInput;
      return res;
    }
  }
  const Eigen::Index capacity = out.cols();
  for (Eigen::Index i = 0; i < m; ++i) {
    for (Eigen::Index j = i + 1; j < m; ++j) {
      for (Eigen::Index k = j + 1; k < m; ++k) {
        Mat3 M;
        M.row(0) = A.row(i);
        M.row(1) = A.row(j);
        M.row(2) = A.row(k);
        const double det = M.determinant();
        if (!(std::abs(det) > 1e-12)) continue;
        const Vec3 x = M.partialPivLu().solve(Vec3(b(i), b(j), b(k)));
        bool feasible = true;
        for (Eigen::Index r = 0; r < m && feasible; ++r) feasible = A.row(r).dot(x) <= b(r) + tol;
        if (!feasible) continue;
        bool known = false;
        for (int c = 0; c < res.count && !known; ++c) known = (out.col(c) - x).norm() <= tol;
        if (known) continue;
        if (res.count >= capacity) {
          res.status = VertexEnumerationStatus::kCapacityExceeded;
          return res;
        }
        out.col(res.count++) = x;
      }
    }
  }
  return res;
}

}  // namespace safeteleop::geometry
