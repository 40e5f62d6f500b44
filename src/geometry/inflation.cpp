#include "safeteleop/geometry/inflation.hpp"

#include <cmath>

namespace safeteleop::geometry {
namespace {

// Row i of A (m x 3) times L (3 x 3), Euclidean norm: |L^T a_i| (6.39).
double row_norm(const Eigen::Ref<const HalfspaceMatrix>& A, Eigen::Index i, const Mat3& L) noexcept {
  const Eigen::Matrix<double, 1, 3> r = A.row(i) * L;
  return r.norm();
}

}  // namespace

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
