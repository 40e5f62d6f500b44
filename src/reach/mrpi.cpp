#include "safeteleop/reach/mrpi.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/core/error.hpp"

namespace safeteleop::reach {

void MrpiOptions::validate() const {
  require(std::isfinite(Ts) && Ts > 0.0, "Ts", "must be finite and > 0", Ts);
  require(k_epsilon >= 1, "k_epsilon", "must be >= 1", k_epsilon);
  require(std::isfinite(growth_tolerance) && growth_tolerance >= 0.0, "growth_tolerance",
          "must be finite and >= 0", growth_tolerance);
  require(std::isfinite(lambda) && lambda >= 0.0 && lambda < 1.0, "lambda", "must be in [0, 1)", lambda);
  minkowski.validate();
}

double closed_loop_spectral_radius(const FeedbackGain& K, double Ts) noexcept {
  const Mat6 A_K = DoubleIntegrator::A_d(Ts) - DoubleIntegrator::B_d(Ts) * K;
  const Eigen::EigenSolver<Mat6> es(A_K, false);
  return es.eigenvalues().cwiseAbs().maxCoeff();
}

namespace {

double lambda_max_normalised(const Mat6& L_inv, const Mat6& X) {
  const Mat6 Y = L_inv * X * L_inv.transpose();
  const Eigen::SelfAdjointEigenSolver<Mat6> es(0.5 * (Y + Y.transpose()), Eigen::EigenvaluesOnly);
  return es.eigenvalues().maxCoeff();
}

/// min over b > 0 of lambda_max((1 + 1/b) An + (1 + b) Wn), by golden section in log b (the function is
/// convex in b, hence unimodal in log b).
double certificate_margin(const Mat6& An, const Mat6& Wn) {
  auto f = [&](double t) {
    const double b = std::exp(t);
    const Mat6 X = (1.0 + 1.0 / b) * An + (1.0 + b) * Wn;
    const Eigen::SelfAdjointEigenSolver<Mat6> es(0.5 * (X + X.transpose()), Eigen::EigenvaluesOnly);
    return es.eigenvalues().maxCoeff();
  };
  const double phi = 0.5 * (std::sqrt(5.0) - 1.0);
  double lo = -60.0, hi = 60.0;
  double x1 = hi - phi * (hi - lo), x2 = lo + phi * (hi - lo);
  double f1 = f(x1), f2 = f(x2);
  for (int it = 0; it < 200 && hi - lo > 1e-10; ++it) {
    if (f1 < f2) {
      hi = x2;
      x2 = x1;
      f2 = f1;
      x1 = hi - phi * (hi - lo);
      f1 = f(x1);
    } else {
      lo = x1;
      x1 = x2;
      f1 = f2;
      x2 = lo + phi * (hi - lo);
      f2 = f(x2);
    }
  }
  return std::min(f1, f2);
}

}  // namespace

MrpiResult mrpi_outer_ellipsoid(const FeedbackGain& K, const geometry::Ellipsoid3& disturbance,
                                const MrpiOptions& options) {
  options.validate();
  require_finite("K", K);
  const geometry::Ellipsoid3 w(disturbance.center(), disturbance.shape(), "disturbance");
  require(w.shape().trace() > 0.0, "disturbance.shape", "must be non-zero", w.shape());

  MrpiResult r;
  const Mat6 A_d = DoubleIntegrator::A_d(options.Ts);
  const Mat63 D_d = DoubleIntegrator::B_d(options.Ts);
  r.A_K = A_d - D_d * K;  // B_d = D_d
  r.spectral_radius = closed_loop_spectral_radius(K, options.Ts);
  require(r.spectral_radius < 1.0, "K",
          "A_K = A_d - B_d K must be Schur stable (spectral radius < 1; feedback u = u_bar - K e)",
          r.spectral_radius);
  const double lambda0 = options.lambda > 0.0 ? options.lambda : 0.5 * (1.0 + r.spectral_radius);
  require(lambda0 > r.spectral_radius, "lambda", "must exceed the spectral radius of A_K", lambda0);

  const Mat6 Q_W = D_d * w.shape() * D_d.transpose();  // shape of W_d - c
  // Contractive ellipsoid: Q_L = At Q_L At^T + M, At = A_K / lambda0 (Stein equation by doubling).
  const Mat6 M = Q_W + 1e-6 * Q_W.trace() / 6.0 * Mat6::Identity();
  Mat6 Q_L = M;
  Mat6 At = r.A_K / lambda0;
  for (int it = 0; it < 64; ++it) {
    Q_L += At * Q_L * At.transpose();
    At = At * At;
    if (At.cwiseAbs().maxCoeff() < 1e-18) break;
  }
  Q_L = 0.5 * (Q_L + Q_L.transpose());
  r.Q_L = Q_L;
  const Eigen::LLT<Mat6> llt_L(Q_L);
  const Mat6 L_inv = llt_L.matrixL().solve(Mat6::Identity());
  r.lambda = std::sqrt(std::max(0.0, lambda_max_normalised(L_inv, r.A_K * Q_L * r.A_K.transpose())));
  r.mu = std::sqrt(std::max(0.0, lambda_max_normalised(L_inv, Q_W)));  // (7.13)

  // Reach ellipsoids of the centred error system (7.16)-(7.20) by the two-sum recursion (7.23)-(7.25).
  // Early stop (growth_tolerance > 0): the outer-MVE recursion is not monotone in volume near
  // convergence, so a small volume growth alone does not mean E[k] has converged. Stop only when both
  //  (a) E[k] has stopped changing in every direction: all eigenvalues of Q[k-1]^-1/2 Q[k] Q[k-1]^-1/2
  //      are within tol of 1, and
  //  (b) the tail lambda^k (1-lambda)^-1 mu E_L of (7.26) is negligible relative to E[k]:
  //      tail_factor * sqrt(lambda_max(Q[k]^-1/2 Q_L Q[k]^-1/2)) < tol (E_tail in t E[k]).
  Mat6 Q = Mat6::Zero();
  Mat6 previous_L_inv = Mat6::Zero();
  bool previous_full = false;
  int k = 0;
  while (k < options.k_epsilon) {
    const std::array<Mat6, 2> summands{r.A_K * Q * r.A_K.transpose(), Q_W};
    Mat6 Q_next;
    (void)geometry::minkowski_sum_shape<6>(summands, options.minkowski, Q_next);
    Q = Q_next;
    ++k;
    if (options.growth_tolerance > 0.0) {
      const Eigen::LLT<Mat6> llt(Q);
      const bool full = llt.info() == Eigen::Success && llt.matrixLLT().diagonal().minCoeff() > 0.0;
      if (full) {
        const Mat6 L_inv = llt.matrixL().solve(Mat6::Identity());
        if (previous_full) {
          const Mat6 Y = previous_L_inv * Q * previous_L_inv.transpose();
          const Eigen::SelfAdjointEigenSolver<Mat6> es(0.5 * (Y + Y.transpose()), Eigen::EigenvaluesOnly);
          const double change =
              std::max(es.eigenvalues().maxCoeff() - 1.0, 1.0 - es.eigenvalues().minCoeff());
          const double tail = std::pow(r.lambda, k) / (1.0 - r.lambda) * r.mu *
                              std::sqrt(std::max(0.0, lambda_max_normalised(L_inv, Q_L)));
          if (change < options.growth_tolerance && tail < options.growth_tolerance) break;
        }
        previous_L_inv = L_inv;
      }
      previous_full = full;
    }
  }
  r.steps = k;
  // Tail (7.12)/(7.21): lambda^k (1 - lambda)^-1 mu E_L, then the sum (7.26).
  r.tail_factor = std::pow(r.lambda, k) / (1.0 - r.lambda) * r.mu;
  {
    const std::array<Mat6, 2> summands{Q, r.tail_factor * r.tail_factor * Q_L};
    Mat6 Q_s;
    (void)geometry::minkowski_sum_shape<6>(summands, options.minkowski, Q_s);
    Q = 0.5 * (Q_s + Q_s.transpose());
  }

  // Certificate of robust invariance (sufficient): (1 + 1/b) A Q A^T + (1 + b) Q_W <= alpha^2 Q.
  const Eigen::LLT<Mat6> llt_s(Q);
  const Mat6 S_inv = llt_s.matrixL().solve(Mat6::Identity());
  const Mat6 An = S_inv * r.A_K * Q * r.A_K.transpose() * S_inv.transpose();
  const Mat6 Wn = S_inv * Q_W * S_inv.transpose();
  auto margin_at = [&](double alpha) { return certificate_margin(An, Wn / (alpha * alpha)); };
  double alpha = 1.0;
  double margin = margin_at(alpha);
  if (margin > 1.0) {
    double lo = 1.0, hi = 1.0;
    do {
      lo = hi;
      hi *= 1.5;
      margin = margin_at(hi);
    } while (margin > 1.0 && hi < 1e6);
    for (int it = 0; it < 60; ++it) {
      const double mid = 0.5 * (lo + hi);
      if (margin_at(mid) > 1.0) {
        lo = mid;
      } else {
        hi = mid;
      }
    }
    alpha = hi;
    margin = margin_at(alpha);
  }
  r.invariance_scale = alpha;
  r.invariance_margin = margin;
  const Vec6 center = (Mat6::Identity() - r.A_K).partialPivLu().solve(D_d * w.center());
  r.set.set_unchecked(center, alpha * alpha * Q);
  return r;
}

}  // namespace safeteleop::reach
