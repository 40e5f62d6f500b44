#include "safeteleop/geometry/minkowski.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

namespace safeteleop::geometry {

void MinkowskiOptions::validate() const {
  require(std::isfinite(tolerance) && tolerance > 0.0, "minkowski.tolerance", "must be finite and > 0",
          tolerance);
  require(max_iterations >= 1, "minkowski.max_iterations", "must be >= 1", max_iterations);
  require(std::isfinite(regularisation) && regularisation >= 0.0, "minkowski.regularisation",
          "must be finite and >= 0", regularisation);
}

namespace {

template <int N>
bool all_finite(const Mat<N, N>& m) noexcept {
  return m.allFinite();
}

/// Generalised eigenvalues mu_i in [0, 1] of (Q1, Q1 + Q2) restricted to the range of S = Q1 + Q2.
/// Returns the number r of valid entries (the rank of S); mu(0..r-1) holds them.
template <int N>
int generalised_eigenvalues(const Mat<N, N>& Q1, const Mat<N, N>& Q2, Vec<N>& mu) noexcept {
  using Matrix = Mat<N, N>;
  const Matrix S = Q1 + Q2;
  const double scale = S.diagonal().maxCoeff();
  Eigen::LLT<Matrix> llt(S);
  bool ok = llt.info() == Eigen::Success;
  if (ok) {
    const double min_pivot = llt.matrixLLT().diagonal().minCoeff();
    ok = min_pivot * min_pivot > 1e-13 * scale;
  }
  if (ok) {
    // M1 = L^-1 Q1 L^-T has eigenvalues mu_i; L^-1 Q2 L^-T = I - M1.
    const Matrix X = llt.matrixL().solve(Q1);
    Matrix M1 = llt.matrixL().solve(X.transpose());
    M1 = 0.5 * (M1 + M1.transpose());
    const Eigen::SelfAdjointEigenSolver<Matrix> eig(M1, Eigen::EigenvaluesOnly);
    mu = eig.eigenvalues().cwiseMax(0.0).cwiseMin(1.0);
    return N;
  }
  // Singular S: work on its range. W = U diag(sigma^-1/2) on the range, 0 on the null space; the null
  // directions get eigenvalue 2 so that they separate from the mu_i in [0, 1].
  const Eigen::SelfAdjointEigenSolver<Matrix> es(S);
  const double sigma_max = std::max(es.eigenvalues().maxCoeff(), 0.0);
  Matrix W = Matrix::Zero();
  Vec<N> null_marker = Vec<N>::Zero();
  for (int i = 0; i < N; ++i) {
    const double s = es.eigenvalues()(i);
    if (s > 1e-12 * sigma_max && s > 0.0) {
      W.col(i) = es.eigenvectors().col(i) / std::sqrt(s);
    } else {
      null_marker(i) = 2.0;
    }
  }
  Matrix M1 = W.transpose() * Q1 * W;
  M1 = 0.5 * (M1 + M1.transpose());
  M1.diagonal() += null_marker;
  const Eigen::SelfAdjointEigenSolver<Matrix> eig(M1, Eigen::EigenvaluesOnly);
  int r = 0;
  for (int i = 0; i < N; ++i) {
    const double m = eig.eigenvalues()(i);
    if (m < 1.5) mu(r++) = std::clamp(m, 0.0, 1.0);
  }
  return r;
}

/// Volume-optimal beta: root of g(t) = d/dt log det Q(e^t) / 1, t = log beta, on the generalised
/// eigenvalues mu (the fixed point (6.27) with lambda_i = (1 - mu_i) / mu_i). Safeguarded Newton.
template <int N>
double volume_optimal_beta(const Vec<N>& mu, int r, const MinkowskiOptions& options, int& iterations,
                           bool& converged) noexcept {
  double sum_mu = 0.0, sum_rest = 0.0;
  for (int i = 0; i < r; ++i) {
    sum_mu += mu(i);
    sum_rest += 1.0 - mu(i);
  }
  constexpr double kTMax = 600.0;
  double t = 0.5 * std::log(std::max(sum_mu, 1e-300) / std::max(sum_rest, 1e-300));
  t = std::clamp(t, -kTMax, kTMax);
  double lo = -kTMax, hi = kTMax;
  const double step_tol = std::max(options.tolerance, 1e-15);
  converged = false;
  iterations = 0;
  for (int it = 0; it < options.max_iterations; ++it) {
    ++iterations;
    const double beta = std::exp(t);
    double g = -static_cast<double>(r) / (1.0 + beta);
    double gp = static_cast<double>(r) * beta / ((1.0 + beta) * (1.0 + beta));
    for (int i = 0; i < r; ++i) {
      const double a = mu(i), b = 1.0 - mu(i);
      const double d = a + beta * b;
      g += beta * b / d;
      gp += beta * a * b / (d * d);
    }
    if (g > 0.0) {
      hi = t;
    } else {
      lo = t;
    }
    double t_next = (gp > 0.0) ? t - g / gp : 0.5 * (lo + hi);
    if (!(t_next > lo && t_next < hi)) t_next = 0.5 * (lo + hi);
    if (std::abs(t_next - t) < step_tol || hi - lo < step_tol) {
      t = t_next;
      converged = true;
      break;
    }
    t = t_next;
  }
  return std::exp(std::clamp(t, -kTMax, kTMax));
}

template <int N>
void symmetrise(Mat<N, N>& m) noexcept {
  m = 0.5 * (m + m.transpose());
}

template <int N>
MinkowskiInfo two_sum_shape(const Mat<N, N>& Q1_in, const Mat<N, N>& Q2_in, const MinkowskiOptions& options,
                            Mat<N, N>& out) noexcept {
  using Matrix = Mat<N, N>;
  MinkowskiInfo info;
  if (!all_finite<N>(Q1_in) || !all_finite<N>(Q2_in)) {
    out.setZero();
    info.status = MinkowskiStatus::kNonFiniteInput;
    return info;
  }
  const bool point1 = !(Q1_in.trace() > 0.0);
  const bool point2 = !(Q2_in.trace() > 0.0);
  const double eps2 = options.regularisation * options.regularisation;
  Matrix Q1 = Q1_in, Q2 = Q2_in;
  if (!point1) Q1.diagonal().array() += eps2;
  if (!point2) Q2.diagonal().array() += eps2;
  if (point1 || point2) {  // a point summand is an exact shift
    out = point1 ? (point2 ? Matrix::Zero().eval() : Q2) : Q1;
    info.status = MinkowskiStatus::kExact;
    return info;
  }
  double beta = 1.0;
  if (options.criterion == MinkowskiCriterion::kTrace) {
    beta = std::sqrt(Q1.trace() / Q2.trace());
    info.status = MinkowskiStatus::kConverged;
    info.rank = N;
  } else {
    Vec<N> mu;
    const int r = generalised_eigenvalues<N>(Q1, Q2, mu);
    info.rank = r;
    bool converged = false;
    beta = volume_optimal_beta<N>(mu, r, options, info.iterations, converged);
    info.status = converged ? MinkowskiStatus::kConverged : MinkowskiStatus::kMaxIterations;
  }
  info.beta = beta;
  out = minkowski_shape<N>(Q1, Q2, beta);  // (6.24)
  symmetrise<N>(out);
  return info;
}

/// log det (or pseudo log det on the range) and (pseudo-)inverse of a PSD matrix.
template <int N>
double inverse_and_logdet(const Mat<N, N>& Q, Mat<N, N>& P, int& rank) noexcept {
  using Matrix = Mat<N, N>;
  Eigen::LLT<Matrix> llt(Q);
  if (llt.info() == Eigen::Success) {
    const double min_pivot = llt.matrixLLT().diagonal().minCoeff();
    if (min_pivot * min_pivot > 1e-13 * Q.diagonal().maxCoeff()) {
      P = llt.solve(Matrix::Identity());
      symmetrise<N>(P);
      rank = N;
      return 2.0 * llt.matrixLLT().diagonal().array().log().sum();
    }
  }
  const Eigen::SelfAdjointEigenSolver<Matrix> es(Q);
  const double smax = std::max(es.eigenvalues().maxCoeff(), 0.0);
  Vec<N> inv = Vec<N>::Zero();
  double logdet = 0.0;
  rank = 0;
  for (int i = 0; i < N; ++i) {
    const double s = es.eigenvalues()(i);
    if (s > 1e-12 * smax && s > 0.0) {
      inv(i) = 1.0 / s;
      logdet += std::log(s);
      ++rank;
    }
  }
  P = es.eigenvectors() * inv.asDiagonal() * es.eigenvectors().transpose();
  return logdet;
}

/// (B.22) fixed point over the summands shape(i), i < count.
template <int N, typename ShapeAt>
MinkowskiInfo many_sum_shape(std::size_t count, ShapeAt&& shape_at, const MinkowskiOptions& options,
                             Mat<N, N>& out) noexcept {
  using Matrix = Mat<N, N>;
  MinkowskiInfo info;
  const double eps2 = options.regularisation * options.regularisation;
  std::size_t nonzero = 0;
  std::size_t last = 0;
  for (std::size_t i = 0; i < count; ++i) {
    const Matrix& Qi = shape_at(i);
    if (!Qi.allFinite()) {
      out.setZero();
      info.status = MinkowskiStatus::kNonFiniteInput;
      return info;
    }
    if (Qi.trace() > 0.0) {
      ++nonzero;
      last = i;
    }
  }
  auto summand = [&](std::size_t i) -> Matrix {
    Matrix Qi = shape_at(i);
    Qi.diagonal().array() += eps2;
    return Qi;
  };
  if (nonzero == 0) {
    out.setZero();
    info.status = MinkowskiStatus::kExact;
    return info;
  }
  if (nonzero == 1) {
    out = summand(last);
    info.status = MinkowskiStatus::kExact;
    return info;
  }
  // Q(p) = (sum p_i)(sum Q_i / p_i); start from the trace-optimal p_i = sqrt(tr Q_i).
  auto assemble = [&](auto&& weight) {
    double sum_p = 0.0;
    Matrix sum_q = Matrix::Zero();
    for (std::size_t i = 0; i < count; ++i) {
      const Matrix& Qi_raw = shape_at(i);
      if (!(Qi_raw.trace() > 0.0)) continue;
      const Matrix Qi = summand(i);
      const double p = std::max(weight(Qi), 1e-150);
      sum_p += p;
      sum_q += Qi / p;
    }
    Matrix Q = sum_p * sum_q;
    symmetrise<N>(Q);
    return Q;
  };
  Matrix Q = assemble([](const Matrix& Qi) { return std::sqrt(Qi.trace()); });
  if (options.criterion == MinkowskiCriterion::kTrace) {
    out = Q;
    info.status = MinkowskiStatus::kConverged;
    info.rank = N;
    return info;
  }
  Matrix best = Q;
  double best_logdet = std::numeric_limits<double>::infinity();
  int best_rank = 0;
  double previous_logdet = std::numeric_limits<double>::quiet_NaN();
  int previous_rank = -1;
  info.status = MinkowskiStatus::kMaxIterations;
  Matrix P;
  for (int it = 0; it < options.max_iterations; ++it) {
    int rank = 0;
    const double logdet = inverse_and_logdet<N>(Q, P, rank);
    // Higher rank always wins over a lower one (the pseudo-volume of a flatter set is not comparable).
    if (rank > best_rank || (rank == best_rank && logdet < best_logdet)) {
      best = Q;
      best_logdet = logdet;
      best_rank = rank;
    }
    info.iterations = it + 1;
    if (rank == previous_rank) {
      // Algorithm 2's rule: relative change of the volume, |det^{1/2}_{n+1} - det^{1/2}_n| / det^{1/2}_n.
      const double change = std::abs(std::expm1(0.5 * (logdet - previous_logdet)));
      if (change < options.tolerance) {
        info.status = MinkowskiStatus::kConverged;
        break;
      }
    }
    previous_logdet = logdet;
    previous_rank = rank;
    // (B.22): p_i = sqrt(<P, Q_i>).
    Q = assemble([&](const Matrix& Qi) { return std::sqrt(std::max(P.cwiseProduct(Qi).sum(), 0.0)); });
  }
  out = best;
  info.rank = best_rank;
  return info;
}

}  // namespace

template <int N>
MinkowskiResult<N> minkowski_sum(const Ellipsoid<N>& e1, const Ellipsoid<N>& e2,
                                 const MinkowskiOptions& options) noexcept {
  MinkowskiResult<N> result;
  const Vec<N> q = e1.center() + e2.center();  // (6.23)
  Mat<N, N> Q;
  result.info = two_sum_shape<N>(e1.shape(), e2.shape(), options, Q);
  if (!q.allFinite()) {
    result.info.status = MinkowskiStatus::kNonFiniteInput;
    return result;
  }
  if (result.info.status != MinkowskiStatus::kNonFiniteInput) result.ellipsoid.set_unchecked(q, Q);
  return result;
}

template <int N>
MinkowskiResult<N> minkowski_sum(std::span<const Ellipsoid<N>> summands,
                                 const MinkowskiOptions& options) noexcept {
  MinkowskiResult<N> result;
  Vec<N> q = Vec<N>::Zero();
  for (const auto& e : summands) q += e.center();
  if (!q.allFinite()) {
    result.info.status = MinkowskiStatus::kNonFiniteInput;
    return result;
  }
  Mat<N, N> Q;
  if (summands.size() == 2) {
    result.info = two_sum_shape<N>(summands[0].shape(), summands[1].shape(), options, Q);
  } else {
    result.info = many_sum_shape<N>(
        summands.size(), [&](std::size_t i) -> const Mat<N, N>& { return summands[i].shape(); }, options, Q);
  }
  if (result.info.status != MinkowskiStatus::kNonFiniteInput) result.ellipsoid.set_unchecked(q, Q);
  return result;
}

template <int N>
MinkowskiInfo minkowski_sum_shape(std::span<const Mat<N, N>> shapes, const MinkowskiOptions& options,
                                  Mat<N, N>& shape_out) noexcept {
  if (shapes.size() == 2) return two_sum_shape<N>(shapes[0], shapes[1], options, shape_out);
  return many_sum_shape<N>(
      shapes.size(), [&](std::size_t i) -> const Mat<N, N>& { return shapes[i]; }, options, shape_out);
}

template MinkowskiResult<2> minkowski_sum<2>(const Ellipsoid<2>&, const Ellipsoid<2>&,
                                             const MinkowskiOptions&) noexcept;
template MinkowskiResult<3> minkowski_sum<3>(const Ellipsoid<3>&, const Ellipsoid<3>&,
                                             const MinkowskiOptions&) noexcept;
template MinkowskiResult<6> minkowski_sum<6>(const Ellipsoid<6>&, const Ellipsoid<6>&,
                                             const MinkowskiOptions&) noexcept;
template MinkowskiResult<2> minkowski_sum<2>(std::span<const Ellipsoid<2>>, const MinkowskiOptions&) noexcept;
template MinkowskiResult<3> minkowski_sum<3>(std::span<const Ellipsoid<3>>, const MinkowskiOptions&) noexcept;
template MinkowskiResult<6> minkowski_sum<6>(std::span<const Ellipsoid<6>>, const MinkowskiOptions&) noexcept;
template MinkowskiInfo minkowski_sum_shape<2>(std::span<const Mat<2, 2>>, const MinkowskiOptions&,
                                              Mat<2, 2>&) noexcept;
template MinkowskiInfo minkowski_sum_shape<3>(std::span<const Mat<3, 3>>, const MinkowskiOptions&,
                                              Mat<3, 3>&) noexcept;
template MinkowskiInfo minkowski_sum_shape<6>(std::span<const Mat<6, 6>>, const MinkowskiOptions&,
                                              Mat<6, 6>&) noexcept;

}  // namespace safeteleop::geometry
