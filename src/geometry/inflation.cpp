#include "safeteleop/geometry/inflation.hpp"

#include <algorithm>
#include <cmath>

namespace safeteleop::geometry {
namespace {

// Row i of A (m x 3) times L (3 x 3), Euclidean norm: |L^T a_i| (6.39).
double row_norm(const Eigen::Ref<const HalfspaceMatrix>& A, Eigen::Index i, const Mat3& L) noexcept {
  const Eigen::Matrix<double, 1, 3> r = A.row(i) * L;
  return r.norm();
}

// Rank of the n columns of the 3 x n matrix D (col-major in d, overwritten) with the threshold
// Polytope::from_halfspaces's affine_dimension gives ColPivHouseholderQR: |R_ii| > t |R_00|,
// t = max(tol / max|D|, 1e-12). Column pivoting by the largest remaining norm (what the QR pivots on).
int rank_3xn(double* d, Eigen::Index n, double tol) noexcept {
  if (n <= 0) return 0;
  double scale = 0.0;
  for (Eigen::Index j = 0; j < 3 * n; ++j) scale = std::max(scale, std::abs(d[j]));
  scale = std::max(scale, 1e-300);
  const double t = std::max(tol / scale, 1e-12);
  double r00 = 0.0;
  int rank = 0;
  for (Eigen::Index i = 0; i < 3 && i < n; ++i) {
    Eigen::Index best = -1;
    double best_norm = 0.0;
    for (Eigen::Index j = i; j < n; ++j) {
      const double nj = Eigen::Map<const Vec3>(d + 3 * j).norm();
      if (nj > best_norm) {
        best_norm = nj;
        best = j;
      }
    }
    if (best < 0) break;  // the rest is exactly zero
    if (best != i) {
      for (int r = 0; r < 3; ++r) std::swap(d[3 * i + r], d[3 * best + r]);
    }
    if (i == 0) r00 = best_norm;
    if (best_norm > t * r00) ++rank;
    const Vec3 q = Eigen::Map<const Vec3>(d + 3 * i) / best_norm;
    for (Eigen::Index j = i + 1; j < n; ++j) {
      Eigen::Map<Vec3> c(d + 3 * j);
      c -= q.dot(c) * q;
    }
  }
  return rank;
}

// affine_dimension of Polytope::from_halfspaces on the n columns of V (3 x n, col-major), using `work`.
int affine_dimension_into(const double* V, Eigen::Index n, double tol, double* work) noexcept {
  if (n <= 1) return 0;
  for (Eigen::Index j = 1; j < n; ++j) {
    for (int r = 0; r < 3; ++r) work[3 * (j - 1) + r] = V[3 * j + r] - V[r];
  }
  return rank_3xn(work, n - 1, tol);
}

}  // namespace

InflationWorkspace::InflationWorkspace(int max_rows) : max_rows_(max_rows) {
  require(max_rows >= 4 && max_rows <= 512, "max_rows", "must be in [4, 512]", max_rows);
  const auto m = static_cast<std::size_t>(max_rows);
  const std::size_t triples = m * (m - 1) * (m - 2) / 6;
  A_.assign(3 * m, 0.0);
  b_.assign(m, 0.0);
  A_out_.assign(3 * m, 0.0);
  b_out_.assign(m, 0.0);
  V_.assign(3 * triples, 0.0);
  on_.assign(3 * triples, 0.0);
  diff_.assign(3 * triples, 0.0);
}

InflationStatus inflate_into(const Polytope& P, double radius, InflationWorkspace& ws) noexcept {
  ws.rows_ = 0;
  ws.vertices_ = 0;
  const Eigen::Index m_in = P.A().rows();
  if (m_in > ws.max_rows_ || P.num_vertices() > static_cast<int>(ws.V_.size() / 3))
    return InflationStatus::kSizeMismatch;
  if (!std::isfinite(radius) || radius < 0.0) return InflationStatus::kInvalidInput;
  if (!(radius > 0.0)) {  // inflate() is not called for radius 0: the polytope itself
    Eigen::Map<HalfspaceMatrix>(ws.A_out_.data(), m_in, 3) = P.A();
    Eigen::Map<VecX>(ws.b_out_.data(), m_in) = P.b();
    Eigen::Map<VertexMatrix>(ws.V_.data(), 3, P.num_vertices()) = P.vertices();
    ws.rows_ = m_in;
    ws.vertices_ = P.num_vertices();
    return InflationStatus::kOk;
  }
  // inflate(P, radius): b_i + R |a_i| (4.5), then Polytope::from_halfspaces(P.A(), b)
  Eigen::Map<VecX> b_in(ws.b_out_.data(), m_in);  // scratch: halfspaces_into reads it before writing b_out_
  if (inflate_offsets(P.A(), P.b(), radius, b_in) != InflationStatus::kOk)
    return InflationStatus::kInvalidInput;
  return halfspaces_into(P.A(), b_in, ws);
}

InflationStatus halfspaces_into(const Eigen::Ref<const HalfspaceMatrix>& A_in,
                                const Eigen::Ref<const VecX>& b_in, InflationWorkspace& ws) noexcept {
  ws.rows_ = 0;
  ws.vertices_ = 0;
  const Eigen::Index m_in = A_in.rows();
  if (m_in > ws.max_rows_) return InflationStatus::kSizeMismatch;
  if (b_in.size() != m_in || m_in < 1) return InflationStatus::kInvalidInput;
  // Polytope::from_halfspaces(A_in, b_in): normalise rows, drop zero rows that are trivially satisfied
  if (!A_in.allFinite() || !b_in.allFinite()) return InflationStatus::kInvalidInput;
  const double a_scale = A_in.cwiseAbs().maxCoeff();
  Eigen::Index m = 0;
  for (Eigen::Index i = 0; i < m_in; ++i) {
    const double nrm = A_in.row(i).norm();
    if (nrm <= 1e-12 * a_scale || nrm == 0.0) {
      if (b_in(i) < 0.0) return InflationStatus::kInvalidInput;
      continue;
    }
    ++m;
  }
  if (m < 1) return InflationStatus::kInvalidInput;
  Eigen::Map<HalfspaceMatrix> A(ws.A_.data(), m, 3);
  Eigen::Map<VecX> b(ws.b_.data(), m);
  Eigen::Index row = 0;
  for (Eigen::Index i = 0; i < m_in; ++i) {
    const double nrm = A_in.row(i).norm();
    if (nrm <= 1e-12 * a_scale || nrm == 0.0) continue;
    A.row(row) = A_in.row(i) / nrm;
    b(row) = b_in(i) / nrm;
    ++row;
  }
  // vertex enumeration (the boundedness check is not repeated: the recession cone of P is {0})
  const double tol = 1e-9 * (1.0 + b.cwiseAbs().maxCoeff());
  const Eigen::Index triples = std::max<Eigen::Index>(m * (m - 1) * (m - 2) / 6, 1);
  if (3 * static_cast<std::size_t>(triples) > ws.V_.size()) return InflationStatus::kSizeMismatch;
  Eigen::Map<VertexMatrix> candidates(ws.V_.data(), 3, triples);
  const VertexEnumerationResult r = enumerate_vertices(A, b, tol, candidates);
  if (r.status != VertexEnumerationStatus::kOk || r.count <= 0) return InflationStatus::kInvalidInput;
  const Eigen::Index n = r.count;
  if (affine_dimension_into(ws.V_.data(), n, tol, ws.diff_.data()) < 3)
    return InflationStatus::kInvalidInput;  // a segment or a point; flat: inflate() builds a hull
                                            // (allocating)
  // the facet rows: active at >= 3 affinely independent vertices; no duplicates
  const Eigen::Map<const VertexMatrix> V(ws.V_.data(), 3, n);
  Eigen::Map<HalfspaceMatrix> A_out(ws.A_out_.data(), m, 3);  // rows written in order: A_out(k) = A(i)
  Eigen::Index k = 0;
  for (Eigen::Index i = 0; i < m; ++i) {
    Eigen::Index cnt = 0;
    for (Eigen::Index j = 0; j < n; ++j) {
      if (std::abs(A.row(i).dot(V.col(j)) - b(i)) <= 10.0 * tol) {
        for (int c = 0; c < 3; ++c) ws.on_[static_cast<std::size_t>(3 * cnt + c)] = V(c, j);
        ++cnt;
      }
    }
    if (cnt < 3) continue;
    if (affine_dimension_into(ws.on_.data(), cnt, tol, ws.diff_.data()) < 2) continue;
    bool duplicate = false;
    for (Eigen::Index r2 = 0; r2 < k; ++r2) {
      if ((A_out.row(r2) - A.row(i)).norm() <= 1e-9) duplicate = true;
    }
    if (duplicate) continue;
    A_out.row(k) = A.row(i);
    ws.b_out_[static_cast<std::size_t>(k)] = b(i);
    ++k;
  }
  // A_out holds k rows in an m-row column-major layout: compact it to k x 3
  if (k < m) {
    for (int c = 1; c < 3; ++c)
      for (Eigen::Index i = 0; i < k; ++i)
        ws.A_out_[static_cast<std::size_t>(c * k + i)] = ws.A_out_[static_cast<std::size_t>(c * m + i)];
  }
  ws.rows_ = k;
  ws.vertices_ = n;
  return InflationStatus::kOk;
}

Polytope inflate(const Polytope& P, double radius) {
  require(std::isfinite(radius) && radius >= 0.0, "radius", "must be finite and >= 0", radius);
  VecX b(P.b().size());
  const InflationStatus s = inflate_offsets(P.A(), P.b(), radius, b);
  require(s == InflationStatus::kOk, "radius", "inflation failed", radius);
  return Polytope::from_halfspaces(P.A(), b);
}

Polytope inflate(const Polytope& P, const Ellipsoid3& E) {
  require_finite("ellipsoid.center", E.center());
  require_finite("ellipsoid.shape", E.shape());
  VecX b(P.b().size());
  const InflationStatus s = inflate_offsets(P.A(), P.b(), E, b);
  require(s == InflationStatus::kOk, "ellipsoid", "inflation failed", E.shape());
  return Polytope::from_halfspaces(P.A(), b);
}

std::optional<Polytope> pontryagin_difference(const Polytope& P, const Ellipsoid3& E) {
  require_finite("ellipsoid.center", E.center());
  require_finite("ellipsoid.shape", E.shape());
  VecX b(P.b().size());
  const InflationStatus s = pontryagin_offsets(P.A(), P.b(), E, b);
  require(s == InflationStatus::kOk, "ellipsoid", "Pontryagin difference failed", E.shape());
  try {
    return Polytope::from_halfspaces(P.A(), b);
  } catch (const InvalidArgument&) {
    return std::nullopt;  // empty, or a segment / point
  }
}

InflationStatus inflate_offsets(const Eigen::Ref<const HalfspaceMatrix>& A, const Eigen::Ref<const VecX>& b,
                                double radius, Eigen::Ref<VecX> b_out) noexcept {
  if (b.size() != A.rows() || b_out.size() != A.rows()) return InflationStatus::kSizeMismatch;
  if (!std::isfinite(radius) || radius < 0.0) return InflationStatus::kInvalidInput;
  for (Eigen::Index i = 0; i < A.rows(); ++i) {
    const double v = b(i) + radius * A.row(i).norm();  // (4.5)
    if (!std::isfinite(v)) return InflationStatus::kInvalidInput;
  }
  for (Eigen::Index i = 0; i < A.rows(); ++i) b_out(i) = b(i) + radius * A.row(i).norm();
  return InflationStatus::kOk;
}

InflationStatus inflate_offsets(const Eigen::Ref<const HalfspaceMatrix>& A, const Eigen::Ref<const VecX>& b,
                                const Vec3& q, const Mat3& L, Eigen::Ref<VecX> b_out) noexcept {
  if (b.size() != A.rows() || b_out.size() != A.rows()) return InflationStatus::kSizeMismatch;
  for (Eigen::Index i = 0; i < A.rows(); ++i) {
    const double v = b(i) + A.row(i).dot(q) + row_norm(A, i, L);  // (6.38) with y = q + L w
    if (!std::isfinite(v)) return InflationStatus::kInvalidInput;
  }
  for (Eigen::Index i = 0; i < A.rows(); ++i) b_out(i) = b(i) + A.row(i).dot(q) + row_norm(A, i, L);
  return InflationStatus::kOk;
}

InflationStatus inflate_offsets(const Eigen::Ref<const HalfspaceMatrix>& A, const Eigen::Ref<const VecX>& b,
                                const Ellipsoid3& E, Eigen::Ref<VecX> b_out) noexcept {
  return inflate_offsets(A, b, E.center(), E.cholesky_factor(), b_out);
}

InflationStatus pontryagin_offsets(const Eigen::Ref<const HalfspaceMatrix>& A,
                                   const Eigen::Ref<const VecX>& b, const Vec3& q, const Mat3& L,
                                   Eigen::Ref<VecX> b_out) noexcept {
  if (b.size() != A.rows() || b_out.size() != A.rows()) return InflationStatus::kSizeMismatch;
  for (Eigen::Index i = 0; i < A.rows(); ++i) {
    const double v = b(i) - A.row(i).dot(q) - row_norm(A, i, L);  // (6.44)
    if (!std::isfinite(v)) return InflationStatus::kInvalidInput;
  }
  for (Eigen::Index i = 0; i < A.rows(); ++i) b_out(i) = b(i) - A.row(i).dot(q) - row_norm(A, i, L);
  return InflationStatus::kOk;
}

InflationStatus pontryagin_offsets(const Eigen::Ref<const HalfspaceMatrix>& A,
                                   const Eigen::Ref<const VecX>& b, const Ellipsoid3& E,
                                   Eigen::Ref<VecX> b_out) noexcept {
  return pontryagin_offsets(A, b, E.center(), E.cholesky_factor(), b_out);
}

InflationStatus tighten_offsets(const Eigen::Ref<const MatX>& A, const Eigen::Ref<const VecX>& b,
                                const Eigen::Ref<const MatX>& K, const Eigen::Ref<const VecX>& q,
                                const Eigen::Ref<const MatX>& L, Eigen::Ref<VecX> b_out) noexcept {
  const Eigen::Index m = A.rows();
  const Eigen::Index p = A.cols();
  const Eigen::Index n = q.size();
  if (b.size() != m || b_out.size() != m || K.rows() != p || K.cols() != n || L.rows() != n ||
      L.cols() != n) {
    return InflationStatus::kSizeMismatch;
  }
  // (7.27): b_out_i = b_i - (A K)_i q - |(A K)_i L|. Explicit loops: no dynamic temporaries.
  for (int pass = 0; pass < 2; ++pass) {
    for (Eigen::Index i = 0; i < m; ++i) {
      double shift = 0.0;
      double norm2 = 0.0;
      for (Eigen::Index c = 0; c < n; ++c) {  // column c of L and entry c of q
        double akl = 0.0;                     // ((A K)_i L)_c
        for (Eigen::Index r = 0; r < n; ++r) {
          double ak = 0.0;  // (A K)_{i r}
          for (Eigen::Index s = 0; s < p; ++s) ak += A(i, s) * K(s, r);
          akl += ak * L(r, c);
          if (c == 0) shift += ak * q(r);
        }
        norm2 += akl * akl;
      }
      const double v = b(i) - shift - std::sqrt(norm2);
      if (pass == 0 && !std::isfinite(v)) return InflationStatus::kInvalidInput;
      if (pass == 1) b_out(i) = v;
    }
  }
  return InflationStatus::kOk;
}

InflationStatus tighten_offsets(const Eigen::Ref<const MatX>& A, const Eigen::Ref<const VecX>& b,
                                const Eigen::Ref<const VecX>& q, const Eigen::Ref<const MatX>& L,
                                Eigen::Ref<VecX> b_out) noexcept {
  const Eigen::Index m = A.rows();
  const Eigen::Index n = A.cols();
  if (b.size() != m || b_out.size() != m || q.size() != n || L.rows() != n || L.cols() != n) {
    return InflationStatus::kSizeMismatch;
  }
  for (int pass = 0; pass < 2; ++pass) {
    for (Eigen::Index i = 0; i < m; ++i) {
      double norm2 = 0.0;
      for (Eigen::Index c = 0; c < n; ++c) {
        double al = 0.0;
        for (Eigen::Index r = 0; r < n; ++r) al += A(i, r) * L(r, c);
        norm2 += al * al;
      }
      const double v = b(i) - A.row(i).dot(q) - std::sqrt(norm2);  // (7.27), K = I
      if (pass == 0 && !std::isfinite(v)) return InflationStatus::kInvalidInput;
      if (pass == 1) b_out(i) = v;
    }
  }
  return InflationStatus::kOk;
}

}  // namespace safeteleop::geometry
