#pragma once
// Ellipsoid E(q, Q) = { x : (x - q)^T Q^-1 (x - q) <= 1 }, Q symmetric positive semi-definite
// (Q is the *shape* matrix, not its inverse; a degenerate Q describes a flat ellipsoid or a point).
//
// Degenerate shapes. A singular Q is allowed everywhere: E(q, Q) is then the set
// { q + Q^(1/2) s : |s| <= 1 }, flat in the null space of Q (a disc, a segment, the point {q}).
// Every operation below is defined for it and never returns NaN:
//   support, affine_image, project, scaled, semi_extents, bounding_box: exact for any PSD Q;
//   volume: 0 for a singular Q;
//   contains: tolerance semantics documented at the function (a flat ellipsoid has a thin skin);
//   cholesky_factor: regularised so that it is always finite and invertible (documented there);
//   project_inverse_form: needs the inverse shape P = Q^-1, hence a positive-definite P.
// Sizes: fixed N >= 1 (2, 3 and 6 are the ones the project uses); Eigen::Dynamic is not supported.
// Units: whatever the coordinates are (m for positions, m/s for velocities, ...).

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <string>
#include <string_view>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "safeteleop/core/error.hpp"
#include "safeteleop/core/types.hpp"

namespace safeteleop::geometry {

template <int N>
class Ellipsoid {
  static_assert(N >= 1, "Ellipsoid<N> needs a fixed dimension N >= 1");

 public:
  using Vector = Vec<N>;
  using Matrix = Mat<N, N>;
  static constexpr int kDim = N;

  /// Axis-aligned bounding box [lower, upper] (componentwise).
  struct Box {
    Vector lower;
    Vector upper;
  };

  /// The point {0}.
  Ellipsoid() noexcept : q_(Vector::Zero()), Q_(Matrix::Zero()) {}

  /// Throws InvalidArgument naming `field` if q or Q is not finite, Q not symmetric (relative 1e-9)
  /// or not positive semi-definite (smallest eigenvalue < -1e-12 * max(1, max|Q_ij|)).
  /// The stored shape is the symmetric part of Q.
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

  /// Ball of radius r >= 0 about q (throws naming "ball.radius" / "ball.center").
  [[nodiscard]] static Ellipsoid ball(const Vector& q, double r) {
    require(std::isfinite(r) && r >= 0.0, "ball.radius", "must be finite and >= 0", r);
    return Ellipsoid(q, r * r * Matrix::Identity(), "ball");
  }
  /// The single point {q} (zero shape).
  [[nodiscard]] static Ellipsoid point(const Vector& q) { return Ellipsoid(q, Matrix::Zero(), "point"); }

  [[nodiscard]] const Vector& center() const noexcept { return q_; }
  [[nodiscard]] const Matrix& shape() const noexcept { return Q_; }

  /// Support function h(l) = max_{x in E} l^T x = l^T q + sqrt(l^T Q l). Any l (need not be unit).
  [[nodiscard]] double support(const Vector& l) const noexcept {
    return l.dot(q_) + std::sqrt(std::max(0.0, l.dot(Q_ * l)));
  }

  /// A maximiser of l^T x over E: q + Q l / sqrt(l^T Q l) (q itself if l^T Q l = 0).
  [[nodiscard]] Vector support_point(const Vector& l) const noexcept {
    const Vector Ql = Q_ * l;
    const double s = std::sqrt(std::max(0.0, l.dot(Ql)));
    return s > 0.0 ? Vector(q_ + Ql / s) : q_;
  }

  /// Image under x -> M x + c: E(M q + c, M Q M^T) (exact, also for rank-deficient M or Q).
  /// Precondition: M and c finite (not checked: real-time path).
  template <int R>
  [[nodiscard]] Ellipsoid<R> affine_image(const Mat<R, N>& M, const Vec<R>& c) const noexcept {
    Ellipsoid<R> out;
    const Mat<R, R> S = M * Q_ * M.transpose();
    out.set_unchecked(M * q_ + c, 0.5 * (S + S.transpose()));
    return out;
  }

  /// Projection onto the coordinates `idx` (App. C.3): the shadow of E, E(q[idx], Q[idx, idx]).
  /// Exact for degenerate Q. Equals project_inverse_form() below (the thesis' Schur-complement
  /// form) when Q is positive definite. Precondition: distinct indices in [0, N).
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

  /// E(q, alpha^2 Q): the ellipsoid scaled by the linear factor alpha >= 0 about its centre.
  /// Throws InvalidArgument naming "alpha" if alpha is negative or not finite.
  [[nodiscard]] Ellipsoid scaled(double alpha) const {
    require(std::isfinite(alpha) && alpha >= 0.0, "alpha", "must be finite and >= 0", alpha);
    Ellipsoid out;
    out.set_unchecked(q_, (alpha * alpha) * Q_);
    return out;
  }

  /// Half-widths of the bounding box: e_i = h(e_i) - q_i = sqrt(Q_ii) (support in +-e_i).
  [[nodiscard]] Vector semi_extents() const noexcept { return Q_.diagonal().cwiseMax(0.0).cwiseSqrt(); }
  /// Largest coordinate half-width max_i sqrt(Q_ii).
  [[nodiscard]] double max_coordinate_extent() const noexcept { return semi_extents().maxCoeff(); }
  /// Tight axis-aligned box: [q - e, q + e] with e = semi_extents() (every face touches E).
  [[nodiscard]] Box bounding_box() const noexcept {
    const Vector e = semi_extents();
    return {q_ - e, q_ + e};
  }

  /// Volume = unit-ball volume * sqrt(det Q) (0 for a degenerate ellipsoid). sqrt(det Q) is taken
  /// as prod diag(L) of the Cholesky factor, or, for a singular Q, as the product of the square
  /// roots of its eigenvalues clipped at 0: both are accurate relative to each semi-axis, whereas
  /// the cofactor determinant of a flat, anisotropic Q carries an absolute error ~eps |Q|^N that
  /// can exceed its true value by orders of magnitude.
  [[nodiscard]] double volume() const noexcept {
    const double unit = std::pow(std::numbers::pi, N / 2.0) / std::tgamma(N / 2.0 + 1.0);
    const Eigen::LLT<Matrix> llt(Q_);
    if (llt.info() == Eigen::Success) return unit * llt.matrixLLT().diagonal().prod();
    const Eigen::SelfAdjointEigenSolver<Matrix> eig(Q_, Eigen::EigenvaluesOnly);
    return unit * eig.eigenvalues().cwiseMax(0.0).cwiseSqrt().prod();
  }

  /// Lower-triangular L with L L^T = Q (Cholesky). For a singular (or numerically indefinite) Q
  /// it is the factor of Q + reg I with reg = 1e-12 * max(1, max|Q_ij|), and if that still fails
  /// of V max(Lambda, reg) V^T (eigenvalues clipped): always finite and invertible, so that the
  /// map y = L^-1 (x - q) of Algorithm 3 is defined; L L^T then over-approximates Q by <= 2 reg.
  [[nodiscard]] Matrix cholesky_factor() const noexcept {
    Eigen::LLT<Matrix> llt(Q_);
    if (llt.info() == Eigen::Success) return llt.matrixL();
    const double reg = 1e-12 * std::max(1.0, Q_.cwiseAbs().maxCoeff());
    llt.compute(Q_ + reg * Matrix::Identity());
    if (llt.info() == Eigen::Success) return llt.matrixL();
    const Eigen::SelfAdjointEigenSolver<Matrix> eig(Q_);
    const Matrix clipped =
        eig.eigenvectors() * eig.eigenvalues().cwiseMax(reg).asDiagonal() * eig.eigenvectors().transpose();
    llt.compute(0.5 * (clipped + clipped.transpose()) + reg * Matrix::Identity());
    return llt.matrixL();
  }

  /// Membership with tolerance `tol` >= 0 (relative), noexcept and allocation-free:
  ///
  ///   contains(x, tol)  <=>  (x - q)^T (Q + delta^2 I)^-1 (x - q) <= (1 + tol)^2,
  ///   delta = tol * max(1, sqrt(trace Q)),
  ///
  /// i.e. x lies in E(q, (1+tol)^2 (Q + delta^2 I)), a set between (1+tol) E and
  /// (1+tol) (E + delta B) (B the unit ball; sqrt(trace Q) is the root-sum-square of the
  /// semi-axes). So a boundary point is inside for any tol >= 0, a flat ellipsoid has a skin of
  /// thickness ~delta (with the default tol a point 1e-12 off a unit disc is inside, 1e-6 off is
  /// not), and tol = 0 is exact membership: for a singular Q the offset must then lie in range(Q)
  /// (up to 1e-14 of the largest semi-axis, eigenvector round-off) with (x-q)^T Q^+ (x-q) <= 1.
  /// The 1 in max(1, .) is one unit of the coordinates (1 m for positions): tol is relative to
  /// the ellipsoid size but never below tol absolute. A negative or NaN tol is treated as 0; a
  /// non-finite x is never inside.
  /// Numerics: Cholesky of Q + delta^2 I when its pivots are within 1e-10 of each other,
  /// otherwise an eigen-decomposition (fixed size: no heap in either path).
  [[nodiscard]] bool contains(const Vector& x, double tol = 1e-9) const noexcept {
    if (!x.allFinite()) return false;
    if (!(tol > 0.0)) tol = 0.0;
    const Vector d = x - q_;
    const double bound = (1.0 + tol) * (1.0 + tol);
    const double delta = tol * std::max(1.0, std::sqrt(std::max(0.0, Q_.trace())));
    const double delta2 = delta * delta;
    const Eigen::LLT<Matrix> llt(Q_ + delta2 * Matrix::Identity());
    if (llt.info() == Eigen::Success) {
      const auto pivots = llt.matrixLLT().diagonal();
      const double pmin = pivots.minCoeff();
      const double pmax = pivots.maxCoeff();
      if (pmin * pmin > 1e-10 * pmax * pmax) {
        const Vector y = llt.matrixL().solve(d);
        return y.squaredNorm() <= bound;
      }
    }
    const Eigen::SelfAdjointEigenSolver<Matrix> eig(Q_);
    const double lmax = std::max(eig.eigenvalues().maxCoeff(), 0.0);
    double m = 0.0;
    for (int i = 0; i < N; ++i) {
      const double lambda = std::max(eig.eigenvalues()(i), 0.0) + delta2;
      const double di = eig.eigenvectors().col(i).dot(d);
      if (lambda <= 1e-300) {
        // tol == 0 and a null direction: exact membership needs a zero component.
        if (std::abs(di) > 1e-14 * std::sqrt(lmax)) return false;
      } else {
        m += di * di / lambda;
      }
    }
    return m <= bound;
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

using Ellipsoid2 = Ellipsoid<2>;
using Ellipsoid3 = Ellipsoid<3>;
using Ellipsoid6 = Ellipsoid<6>;

/// Outcome of project_inverse_form.
enum class ProjectionStatus {
  kOk,                   ///< projection computed
  kNotPositiveDefinite,  ///< P (or its block P_JJ, or the Schur complement) not positive definite
};

/// (C.8) Projection of E(q, Q) onto the coordinates I = idx given the *inverse* shape P = Q^-1:
/// with J the remaining coordinates, the shadow is E(q_I, S^-1) with the Schur complement
/// S = P_II - P_IJ P_JJ^-1 P_JI (the thesis' U_1 - U_2^T U_3^-1 U_2). Equal to
/// Ellipsoid::project() for a positive-definite Q. noexcept and allocation-free; returns
/// kNotPositiveDefinite (and leaves `out` unchanged) if P_JJ or S is not positive definite
/// (flat ellipsoids have no inverse shape: use project()). Preconditions: P symmetric,
/// finite; distinct indices in [0, N); R < N (R == N is the identity and is also accepted).
template <int N, int R>
[[nodiscard]] ProjectionStatus project_inverse_form(const Vec<N>& q, const Mat<N, N>& P,
                                                    const std::array<int, R>& idx,
                                                    Ellipsoid<R>& out) noexcept {
  static_assert(R >= 1 && R <= N, "projection onto 1..N coordinates");
  std::array<bool, N> in_I{};
  for (int i = 0; i < R; ++i) in_I[idx[i]] = true;
  constexpr int kRest = N - R;
  Vec<R> q_I;
  Mat<R, R> P_II;
  for (int i = 0; i < R; ++i) {
    q_I(i) = q(idx[i]);
    for (int j = 0; j < R; ++j) P_II(i, j) = P(idx[i], idx[j]);
  }
  Mat<R, R> S = P_II;
  if constexpr (kRest > 0) {
    std::array<int, kRest> rest{};
    int r = 0;
    for (int k = 0; k < N; ++k) {
      if (!in_I[k]) rest[r++] = k;
    }
    Mat<kRest, kRest> P_JJ;
    Mat<kRest, R> P_JI;
    for (int a = 0; a < kRest; ++a) {
      for (int b = 0; b < kRest; ++b) P_JJ(a, b) = P(rest[a], rest[b]);
      for (int b = 0; b < R; ++b) P_JI(a, b) = P(rest[a], idx[b]);
    }
    const Eigen::LLT<Mat<kRest, kRest>> llt_JJ(P_JJ);
    if (llt_JJ.info() != Eigen::Success) return ProjectionStatus::kNotPositiveDefinite;
    const Mat<kRest, R> W = llt_JJ.matrixL().solve(P_JI);  // L^-1 P_JI
    S -= W.transpose() * W;                                // P_II - P_IJ P_JJ^-1 P_JI
  }
  S = 0.5 * (S + S.transpose());
  const Eigen::LLT<Mat<R, R>> llt_S(S);
  if (llt_S.info() != Eigen::Success) return ProjectionStatus::kNotPositiveDefinite;
  Mat<R, R> Q_I = llt_S.solve(Mat<R, R>::Identity());
  Q_I = 0.5 * (Q_I + Q_I.transpose());
  if (!Q_I.allFinite()) return ProjectionStatus::kNotPositiveDefinite;
  out.set_unchecked(q_I, Q_I);
  return ProjectionStatus::kOk;
}

/// Throwing convenience form of project_inverse_form (setup code): InvalidArgument naming
/// `field` + ".inverse_shape" if P is not finite or not positive definite.
template <int R, int N>
[[nodiscard]] Ellipsoid<R> project_inverse_form(const Vec<N>& q, const Mat<N, N>& P,
                                                const std::array<int, R>& idx,
                                                std::string_view field = "projection") {
  require_finite(std::string(field) + ".center", q);
  require_finite(std::string(field) + ".inverse_shape", P);
  for (int i = 0; i < R; ++i) {
    require(idx[i] >= 0 && idx[i] < N, std::string(field) + ".indices", "must lie in [0, N)", idx[i]);
    for (int j = 0; j < i; ++j) {
      require(idx[i] != idx[j], std::string(field) + ".indices", "must be distinct", idx[i]);
    }
  }
  Ellipsoid<R> out;
  require(project_inverse_form<N, R>(q, P, idx, out) == ProjectionStatus::kOk,
          std::string(field) + ".inverse_shape", "must be positive definite", P);
  return out;
}

}  // namespace safeteleop::geometry
