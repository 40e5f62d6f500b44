// Löwner-John ellipsoid by the Todd-Yildirim / Wolfe-Atwood method with away steps; see the
// header for the contract and docs/geometry-ellipsoid.md for the derivation of the certificate.

#include "safeteleop/geometry/lowner_john.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace safeteleop::geometry {

namespace {
// Bound on the ulp bumps of the final containment check (4 eps * 2^40 ~ 5e-4 relative at most;
// in practice one or two bumps of a few ulps).
constexpr int kMaxContainmentBumps = 40;
}  // namespace

void LownerJohnOptions::validate() const {
  require(std::isfinite(tolerance) && tolerance > 0.0, "tolerance", "must be finite and > 0", tolerance);
  require(max_iterations > 0, "max_iterations", "must be > 0", max_iterations);
  require(refresh_interval > 0, "refresh_interval", "must be > 0", refresh_interval);
  require(std::isfinite(affine_rank_tolerance) && affine_rank_tolerance > 0.0 && affine_rank_tolerance < 1.0,
          "affine_rank_tolerance", "must lie in (0, 1)", affine_rank_tolerance);
}

template <int N>
LownerJohnSolver<N>::LownerJohnSolver(int capacity, const LownerJohnOptions& options)
    : options_(options), capacity_(capacity) {
  require(capacity >= 1, "capacity", "must be >= 1", capacity);
  options_.validate();
  x_.setZero(N, capacity);
  z_.setZero(N + 1, capacity);
  u_.setZero(capacity);
  omega_.setZero(capacity);
  g_.setZero(capacity);
  M_inv_.setIdentity();
  active_.setZero();
  mean_.setZero();
  basis_.setZero();
  rotation_.setIdentity();
  thickness_.setZero();
}

template <int N>
LownerJohnStatus LownerJohnSolver<N>::solve(std::span<const Vector> points,
                                            LownerJohnResult<N>& result) noexcept {
  const auto m = static_cast<std::ptrdiff_t>(points.size());
  if (m < 1 || m > capacity_) {
    result = LownerJohnResult<N>{};
    return result.status;
  }
  for (std::ptrdiff_t i = 0; i < m; ++i) x_.col(i) = points[static_cast<std::size_t>(i)];
  return solve_loaded(static_cast<int>(m), result);
}

template <int N>
LownerJohnStatus LownerJohnSolver<N>::solve(const Points& points, LownerJohnResult<N>& result) noexcept {
  const Eigen::Index m = points.cols();
  if (m < 1 || m > capacity_) {
    result = LownerJohnResult<N>{};
    return result.status;
  }
  for (Eigen::Index i = 0; i < m; ++i) x_.col(i) = points.col(i);
  return solve_loaded(static_cast<int>(m), result);
}

template <int N>
void LownerJohnSolver<N>::refresh(int m) noexcept {
  // M(u) = sum u_l z_l z_l^T, plus the identity on dropped coordinates (z is zero there).
  LiftedMatrix M = LiftedMatrix::Zero();
  for (int l = 0; l < m; ++l) {
    if (u_(l) > 0.0) M.noalias() += u_(l) * z_.col(l) * z_.col(l).transpose();
  }
  for (int a = 0; a <= N; ++a) {
    if (active_(a) == 0.0) M(a, a) = 1.0;
  }
  Eigen::LLT<LiftedMatrix> llt(M);
  if (llt.info() != Eigen::Success) {
    llt.compute(M + 1e-14 * std::max(1.0, M.trace()) * LiftedMatrix::Identity());
  }
  M_inv_ = llt.solve(LiftedMatrix::Identity());
  M_inv_ = 0.5 * (M_inv_ + M_inv_.transpose());
  for (int l = 0; l < m; ++l) omega_(l) = z_.col(l).dot(M_inv_ * z_.col(l));
}

template <int N>
LownerJohnStatus LownerJohnSolver<N>::solve_loaded(int m, LownerJohnResult<N>& result) noexcept {
  count_ = 0;
  if (!x_.leftCols(m).allFinite()) {
    result = LownerJohnResult<N>{};
    return result.status;
  }
  // Centre and whiten by the scatter matrix (uniform weights).
  mean_.setZero();
  for (int i = 0; i < m; ++i) mean_ += x_.col(i);
  mean_ /= static_cast<double>(m);
  Mat<N, N> scatter = Mat<N, N>::Zero();
  for (int i = 0; i < m; ++i) {
    const Vector r = x_.col(i) - mean_;
    scatter.noalias() += r * r.transpose();
  }
  scatter /= static_cast<double>(m);
  const Eigen::SelfAdjointEigenSolver<Mat<N, N>> eig(scatter);
  rotation_ = eig.eigenvectors();
  // Standard deviations along the eigenvectors from the projected points themselves: the
  // eigenvalues carry an absolute error ~eps lambda_max, i.e. sqrt(eps) in the standard deviation,
  // which is above affine_rank_tolerance and would hide collinear/planar sets.
  Vector sigma = Vector::Zero();
  for (int i = 0; i < m; ++i) sigma += (rotation_.transpose() * (x_.col(i) - mean_)).cwiseAbs2();
  sigma = (sigma / static_cast<double>(m)).cwiseSqrt();
  const double sigma_max = sigma.maxCoeff();
  k_ = 0;
  active_.setZero();
  active_(N) = 1.0;
  basis_.setZero();
  for (int a = 0; a < N; ++a) {
    if (sigma_max > 0.0 && sigma(a) > options_.affine_rank_tolerance * sigma_max) {
      active_(a) = 1.0;
      basis_.col(a) = rotation_.col(a) * sigma(a);
      ++k_;
    }
  }
  thickness_.setZero();
  for (int i = 0; i < m; ++i) {
    const Vector r = rotation_.transpose() * (x_.col(i) - mean_);
    for (int a = 0; a < N; ++a) {
      if (active_(a) != 0.0) {
        z_(a, i) = r(a) / sigma(a);
      } else {
        z_(a, i) = 0.0;
        thickness_(a) = std::max(thickness_(a), std::abs(r(a)));
      }
    }
    z_(N, i) = 1.0;
  }
  count_ = m;
  u_.head(m).setConstant(1.0 / static_cast<double>(m));
  if (k_ == 0) {  // every point coincides with the mean (up to thickness)
    finish(m, 0, 0, LownerJohnStatus::kConverged, result);
    return result.status;
  }

  const double d = static_cast<double>(k_ + 1);
  const double tol = options_.tolerance;
  refresh(m);
  int iterations = 0;
  int away_steps = 0;
  int since_refresh = 0;
  LownerJohnStatus status = LownerJohnStatus::kMaxIterations;
  Lifted h;
  while (true) {
    int j = 0;
    for (int l = 1; l < m; ++l) {
      if (omega_(l) > omega_(j)) j = l;
    }
    const double eps_plus = omega_(j) / d - 1.0;
    if (eps_plus <= tol) {
      if (since_refresh > 0) {  // confirm with exact omega before declaring convergence
        refresh(m);
        since_refresh = 0;
        continue;
      }
      status = LownerJohnStatus::kConverged;
      break;
    }
    if (iterations >= options_.max_iterations) break;

    bool away = false;
    int i = -1;
    if (options_.use_away_steps) {
      for (int l = 0; l < m; ++l) {
        if (u_(l) > 0.0 && (i < 0 || omega_(l) < omega_(i))) i = l;
      }
      away = i >= 0 && u_(i) < 1.0 && (1.0 - omega_(i) / d) > eps_plus;
    }
    if (away) {
      // Decrease u_i: u <- (1 + alpha) u - alpha e_i, M <- (1 + alpha) M - alpha z_i z_i^T.
      const double alpha_max = u_(i) / (1.0 - u_(i));
      const double w = omega_(i);
      double alpha = w > 1.0 + 1e-12 ? (d - w) / (d * (w - 1.0)) : alpha_max;
      const bool drop = alpha >= alpha_max;
      if (drop) alpha = alpha_max;
      const double mu = alpha / (1.0 + alpha);
      const double denom = 1.0 - mu * w;
      if (denom > 1e-12) {
        h.noalias() = M_inv_ * z_.col(i);
        for (int l = 0; l < m; ++l) {
          const double gl = z_.col(l).dot(h);
          omega_(l) = (omega_(l) + mu * gl * gl / denom) / (1.0 + alpha);
        }
        M_inv_ = (M_inv_ + (mu / denom) * h * h.transpose()) / (1.0 + alpha);
        u_.head(m) *= 1.0 + alpha;
        u_(i) = drop ? 0.0 : u_(i) - alpha;
        if (u_(i) < 0.0) u_(i) = 0.0;
        ++away_steps;
      } else {
        away = false;  // numerically degenerate away step: take the toward step instead
      }
    }
    if (!away) {
      // Increase u_j: u <- (1 - lambda) u + lambda e_j, exact line search.
      const double w = omega_(j);
      const double lambda = (w - d) / (d * (w - 1.0));
      const double nu = lambda / (1.0 - lambda);
      const double denom = 1.0 + nu * w;
      h.noalias() = M_inv_ * z_.col(j);
      for (int l = 0; l < m; ++l) {
        const double gl = z_.col(l).dot(h);
        omega_(l) = (omega_(l) - nu * gl * gl / denom) / (1.0 - lambda);
      }
      M_inv_ = (M_inv_ - (nu / denom) * h * h.transpose()) / (1.0 - lambda);
      u_.head(m) *= 1.0 - lambda;
      u_(j) += lambda;
    }
    for (int a = 0; a < N; ++a) {
      if (active_(a) == 0.0) M_inv_(a, a) = 1.0;  // keep the dummy block the identity
    }
    ++iterations;
    if (++since_refresh >= options_.refresh_interval) {
      refresh(m);
      since_refresh = 0;
    }
  }
  finish(m, iterations, away_steps, status, result);
  return result.status;
}

template <int N>
void LownerJohnSolver<N>::finish(int m, int iterations, int away_steps, LownerJohnStatus status,
                                 LownerJohnResult<N>& result) noexcept {
  result.status = status;
  result.iterations = iterations;
  result.away_steps = away_steps;
  result.affine_dimension = k_;
  const double k = static_cast<double>(k_);

  // Certificate in whitened coordinates: c_u, S_u, kappa = max_i (y_i - c_u)^T S_u^-1 (y_i - c_u).
  Vector c_y = Vector::Zero();
  Mat<N, N> Q_y = Mat<N, N>::Zero();
  double kappa = 0.0;
  if (k_ > 0) {
    double total = 0.0;
    for (int l = 0; l < m; ++l) total += u_(l);
    u_.head(m) /= total;  // remove the drift of the weights' sum
    for (int l = 0; l < m; ++l) c_y += u_(l) * z_.col(l).template head<N>();
    Mat<N, N> S = Mat<N, N>::Zero();
    for (int l = 0; l < m; ++l) {
      if (u_(l) <= 0.0) continue;
      const Vector r = z_.col(l).template head<N>() - c_y;
      S.noalias() += u_(l) * r * r.transpose();
    }
    for (int a = 0; a < N; ++a) {
      if (active_(a) == 0.0) S(a, a) = 1.0;
    }
    Eigen::LLT<Mat<N, N>> llt(S);
    if (llt.info() != Eigen::Success) {
      llt.compute(S + 1e-14 * std::max(1.0, S.trace()) * Mat<N, N>::Identity());
    }
    for (int l = 0; l < m; ++l) {
      const Vector r = z_.col(l).template head<N>() - c_y;
      kappa = std::max(kappa, llt.matrixL().solve(r).squaredNorm());
    }
    kappa = std::max(kappa, k) * (1.0 + 16.0 * std::numeric_limits<double>::epsilon());
    for (int a = 0; a < N; ++a) {
      if (active_(a) == 0.0) S(a, a) = 0.0;
    }
    Q_y = kappa * S;
  }

  // Back to the input coordinates.
  Vector c_x = mean_ + basis_ * c_y;
  Mat<N, N> Q_x = basis_ * Q_y * basis_.transpose();
  double inflation = 1.0;  // (1 - t)^-1 of the residual-thickness cover
  const double h_max = thickness_.maxCoeff();
  if (h_max > 0.0) {
    const int dropped = N - k_;
    double t = 1.0;
    if (k_ > 0) {
      const double extent = std::sqrt(std::max(Q_x.trace(), std::numeric_limits<double>::min()));
      t = std::min(0.5, std::sqrt(h_max / extent));
      inflation = 1.0 / (1.0 - t);
      Q_x *= inflation;
    }
    for (int a = 0; a < N; ++a) {
      if (active_(a) == 0.0 && thickness_(a) > 0.0) {
        Q_x.noalias() +=
            (dropped * thickness_(a) * thickness_(a) / t) * rotation_.col(a) * rotation_.col(a).transpose();
      }
    }
  }
  Q_x = 0.5 * (Q_x + Q_x.transpose());
  if (k_ < N) {
    // Flat result: round-off can leave eigenvalues of order -eps|Q| across the affine hull; clamp
    // them so the shape is positive semi-definite (support functions never take sqrt of < 0).
    const Eigen::SelfAdjointEigenSolver<Mat<N, N>> eig(Q_x);
    Q_x = eig.eigenvectors() * eig.eigenvalues().cwiseMax(0.0).asDiagonal() * eig.eigenvectors().transpose();
    Q_x = 0.5 * (Q_x + Q_x.transpose());
  }

  double scale = k_ > 0 ? kappa / k : 1.0;
  double extra = 1.0;
  if (k_ == N) {
    // Scale so that the worst point sits on the boundary, evaluating the quadratic form along
    // the same path Ellipsoid::contains(p, 0) takes on a full-rank shape (Cholesky of Q).
    const Eigen::LLT<Mat<N, N>> llt(Q_x);
    if (llt.info() == Eigen::Success) {
      double worst = 0.0;
      for (int l = 0; l < m; ++l) {
        worst = std::max(worst, llt.matrixL().solve(Vector(x_.col(l) - c_x)).squaredNorm());
      }
      if (worst > 1.0) {
        extra = worst;
        Q_x *= extra;
      }
    }
  }
  result.ellipsoid.set_unchecked(c_x, Q_x);
  // The factor of (extra Q) is not exactly sqrt(extra) L, so verify with contains(p, 0) itself on
  // the returned shape and bump by a few ulps (doubling, bounded) until every point passes.
  // (A flat shape whose points are off its range by round-off cannot be fixed by scaling: then
  // the unbumped shape is kept.)
  if (k_ > 0 && c_x.allFinite() && Q_x.allFinite()) {
    const Mat<N, N> Q_unbumped = Q_x;
    const double extra_unbumped = extra;
    double bump = 4.0 * std::numeric_limits<double>::epsilon();
    bool all_inside = false;
    for (int attempt = 0; attempt <= kMaxContainmentBumps; ++attempt) {
      all_inside = true;
      for (int l = 0; l < m && all_inside; ++l) all_inside = result.ellipsoid.contains(x_.col(l), 0.0);
      if (all_inside || attempt == kMaxContainmentBumps) break;
      Q_x *= 1.0 + bump;
      extra *= 1.0 + bump;
      bump *= 2.0;
      result.ellipsoid.set_unchecked(c_x, Q_x);
    }
    if (!all_inside) {
      Q_x = Q_unbumped;
      extra = extra_unbumped;
    }
  }
  if (!c_x.allFinite() || !Q_x.allFinite()) {
    // Should not happen (inputs are finite and whitened); fall back to the box's ellipsoid.
    Vector lo = x_.col(0), hi = x_.col(0);
    for (int l = 1; l < m; ++l) {
      lo = lo.cwiseMin(x_.col(l));
      hi = hi.cwiseMax(x_.col(l));
    }
    c_x = 0.5 * (lo + hi);
    const Vector half = 0.5 * (hi - lo);
    Q_x = (static_cast<double>(N) * half.cwiseProduct(half)).asDiagonal();
    result.ellipsoid.set_unchecked(c_x, Q_x);
    result.epsilon = std::numeric_limits<double>::max();
    result.volume_gap = std::numeric_limits<double>::max();
    result.containment_scale = 1.0;
    return;
  }
  result.ellipsoid.set_unchecked(c_x, Q_x);
  scale *= extra;
  result.containment_scale = scale;
  result.epsilon = k_ > 0 ? (kappa * extra + 1.0) / (k + 1.0) - 1.0 : 0.0;
  result.volume_gap = k_ > 0 ? std::pow(scale * inflation, 0.5 * k) - 1.0 : 0.0;
}

template <int N>
LownerJohnResult<N> lowner_john_ellipsoid(std::span<const Vec<N>> points, const LownerJohnOptions& options) {
  require(!points.empty(), "points", "must not be empty", points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    require_finite("points[" + std::to_string(i) + "]", points[i]);
  }
  LownerJohnSolver<N> solver(static_cast<int>(points.size()), options);
  LownerJohnResult<N> result;
  solver.solve(points, result);
  return result;
}

template class LownerJohnSolver<2>;
template class LownerJohnSolver<3>;
template class LownerJohnSolver<6>;
template LownerJohnResult<2> lowner_john_ellipsoid<2>(std::span<const Vec<2>>, const LownerJohnOptions&);
template LownerJohnResult<3> lowner_john_ellipsoid<3>(std::span<const Vec<3>>, const LownerJohnOptions&);
template LownerJohnResult<6> lowner_john_ellipsoid<6>(std::span<const Vec<6>>, const LownerJohnOptions&);

}  // namespace safeteleop::geometry
