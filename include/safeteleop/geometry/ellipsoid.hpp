#pragma once
// Ellipsoid E(q, Q) = { x : (x - q)^T Q^-1 (x - q) <= 1 }, Q symmetric positive semi-definite
// (Q is the *shape* matrix, not its inverse; a degenerate Q describes a flat ellipsoid or a point).

#include <array>
#include <cmath>
#include <numbers>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "safeteleop/core/error.hpp"
#include "safeteleop/core/types.hpp"

namespace safeteleop::geometry {

template <int N>
class Ellipsoid {
 public:
  using Vector = Vec<N>;
  using Matrix = Mat<N, N>;
  static constexpr int kDim = N;

  /// The point {0}.
  Ellipsoid() noexcept : q_(Vector::Zero()), Q_(Matrix::Zero()) {}

  /// Throws InvalidArgument naming `field` if q or Q is not finite, Q not symmetric (relative 1e-9)
  /// or not positive semi-definite (smallest eigenvalue < -1e-12 * largest).
  Ellipsoid(const Vector& q, const Matrix& Q, std::string_view field = "ellipsoid") : q_(q), Q_(Q) {
    require_finite(std::string(field) + ".center", q);
    require_finite(std::string(field) + ".shape", Q);
    const double scale = std::max(1.0, Q.cwiseAbs().maxCoeff());
    require((Q - Q.transpose()).cwiseAbs().maxCoeff() <= 1e-9 * scale, std::string(field) + ".shape",
            "must be symmetric", Q);
    Q_ = 0.5 * (Q + Q.transpose());
    const Eigen::SelfAdjointEigenSolver<Matrix> eig(Q_, Eigen::EigenvaluesOnly);
    require(eig.eigenvalues().minCoeff() >= -1e-12 * scale, std::string(field) + ".shape",
            "must be positive semi-definite", eig.eigenvalues().transpose());
  }

  /// Ball of radius r about q.
  [[nodiscard]] static Ellipsoid ball(const Vector& q, double r) {
    require(std::isfinite(r) && r >= 0.0, "ball.radius", "must be finite and >= 0", r);
    return Ellipsoid(q, r * r * Matrix::Identity());
  }
  /// The single point {q} (zero shape).
  [[nodiscard]] static Ellipsoid point(const Vector& q) { return Ellipsoid(q, Matrix::Zero()); }

  [[nodiscard]] const Vector& center() const noexcept { return q_; }
  [[nodiscard]] const Matrix& shape() const noexcept { return Q_; }

  /// Support function h(l) = l^T q + sqrt(l^T Q l).
  [[nodiscard]] double support(const Vector& l) const noexcept {
    return l.dot(q_) + std::sqrt(std::max(0.0, l.dot(Q_ * l)));
  }

  /// Image under x -> M x + c: E(M q + c, M Q M^T).
  template <int R>
  [[nodiscard]] Ellipsoid<R> affine_image(const Mat<R, N>& M, const Vec<R>& c) const {
    Ellipsoid<R> out;
    out.set_unchecked(M * q_ + c, M * Q_ * M.transpose());
    return out;
  }

  /// Projection onto the coordinates `idx` (App. C.3): the shadow of E, E(q[idx], Q[idx, idx]).
  /// (Equivalently the Schur complement of the inverse shape; see geometry/ellipsoid_ops.hpp.)
  template <int R>
  [[nodiscard]] Ellipsoid<R> project(const std::array<int, R>& idx) const noexcept {
    Vec<R> q;
    Mat<R, R> Q;
    for (int i = 0; i < R; ++i) {
      q(i) = q_(idx[i]);
      for (int j = 0; j < R; ++j) Q(i, j) = Q_(idx[i], idx[j]);
    }
    Ellipsoid<R> out;
    out.set_unchecked(q, Q);
    return out;
  }

  /// Volume = unit-ball volume * sqrt(det Q) (0 for a degenerate ellipsoid).
  [[nodiscard]] double volume() const noexcept {
    const double unit = std::pow(std::numbers::pi, N / 2.0) / std::tgamma(N / 2.0 + 1.0);
    return unit * std::sqrt(std::max(0.0, Q_.determinant()));
  }

  /// Lower-triangular L with L L^T = Q (Cholesky); for a singular Q, L of Q + reg I with
  /// reg = 1e-12 * max(1, |Q|) so that it is always finite.
  [[nodiscard]] Matrix cholesky_factor() const noexcept {
    Eigen::LLT<Matrix> llt(Q_);
    if (llt.info() == Eigen::Success) return llt.matrixL();
    const double reg = 1e-12 * std::max(1.0, Q_.cwiseAbs().maxCoeff());
    llt.compute(Q_ + reg * Matrix::Identity());
    return llt.matrixL();
  }

  /// Membership with relative tolerance: (x - q)^T Q^-1 (x - q) <= 1 + tol, evaluated through the
  /// support function in direction Q^+ (x - q) so that flat ellipsoids are handled.
  [[nodiscard]] bool contains(const Vector& x, double tol = 1e-9) const noexcept {
    const Vector d = x - q_;
    const Eigen::SelfAdjointEigenSolver<Matrix> eig(Q_);
    const double lmax = std::max(eig.eigenvalues().maxCoeff(), 0.0);
    double m = 0.0;
    for (int i = 0; i < N; ++i) {
      const double lambda = eig.eigenvalues()(i);
      const double di = eig.eigenvectors().col(i).dot(d);
      if (lambda <= 1e-14 * std::max(1.0, lmax)) {
        if (std::abs(di) > tol * std::max(1.0, std::sqrt(lmax))) return false;
      } else {
        m += di * di / lambda;
      }
    }
    return m <= 1.0 + tol;
  }

  /// Sets center and shape without validation (caller guarantees symmetric PSD, finite).
  void set_unchecked(const Vector& q, const Matrix& Q) noexcept {
    q_ = q;
    Q_ = Q;
  }

 private:
  Vector q_;
  Matrix Q_;
};

using Ellipsoid3 = Ellipsoid<3>;
using Ellipsoid6 = Ellipsoid<6>;

}  // namespace safeteleop::geometry
