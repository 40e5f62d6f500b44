#include "safeteleop/reach/backward.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "safeteleop/core/error.hpp"

namespace safeteleop::reach {
namespace {

using geometry::Ellipsoid3;
using geometry::Ellipsoid6;

constexpr double kMembershipTol = 1e-9;  // on the normalised (squared) distance

template <int N>
void validate_ellipsoid(const std::string& field, const geometry::Ellipsoid<N>& e) {
  require_finite(field + ".center", e.center());
  require_finite(field + ".shape", e.shape());
  const Mat<N, N>& Q = e.shape();
  const double scale = std::max(1.0, Q.cwiseAbs().maxCoeff());
  require((Q - Q.transpose()).cwiseAbs().maxCoeff() <= 1e-9 * scale, field + ".shape", "must be symmetric",
          Q);
  const Eigen::SelfAdjointEigenSolver<Mat<N, N>> eig(Q, Eigen::EigenvaluesOnly);
  require(eig.eigenvalues().minCoeff() >= -1e-12 * scale, field + ".shape", "must be positive semi-definite",
          eig.eigenvalues().transpose());
}

// Index pairs of the packed upper triangle.
struct PackedIndex {
  std::array<int, 21> a{};
  std::array<int, 21> b{};
  constexpr PackedIndex() {
    int n = 0;
    for (int i = 0; i < 6; ++i) {
      for (int j = i; j < 6; ++j) {
        a[n] = i;
        b[n] = j;
        ++n;
      }
    }
  }
};
constexpr PackedIndex kPackedIndex{};

void pack_quadratic_form(const Mat6& P, double* out) noexcept {
  for (int n = 0; n < 21; ++n) {
    const int i = kPackedIndex.a[n];
    const int j = kPackedIndex.b[n];
    out[n] = (i == j) ? P(i, i) : P(i, j) + P(j, i);
  }
}

void monomials(const Vec6& d, double* w) noexcept {
  for (int n = 0; n < 21; ++n) w[n] = d(kPackedIndex.a[n]) * d(kPackedIndex.b[n]);
}

double packed_dot(const double* p, const double* w) noexcept {
  double m = 0.0;
  for (int n = 0; n < 21; ++n) m += p[n] * w[n];
  return m;
}

// Regularised shape Q + reg I (reg = 1e-12 max diag, larger if needed) that has a Cholesky factor;
// E(q, Q + reg I) contains E(q, Q), so testing against it keeps every test external.
Mat6 regularised(const Mat6& Q) noexcept {
  const double scale = std::max(Q.diagonal().maxCoeff(), std::numeric_limits<double>::min());
  double reg = 1e-12 * scale;
  for (int attempt = 0; attempt < 8; ++attempt, reg *= 100.0) {
    const Mat6 R = Q + reg * Mat6::Identity();
    const Eigen::LLT<Mat6> llt(R);
    if (llt.info() == Eigen::Success) return R;
  }
  return Q + std::max(1.0, scale) * Mat6::Identity();
}

Mat6 regularised_inverse(const Mat6& Q) noexcept {
  const Eigen::LLT<Mat6> llt(regularised(Q));
  Mat6 inv = llt.solve(Mat6::Identity());
  return 0.5 * (inv + inv.transpose());
}

// Shift of the centre (B.30)/(4.6): q_z = q_f - [tau^2/2 q_u; tau q_u].
Vec6 input_shift(const Vec3& q_u, double tau) noexcept {
  Vec6 s;
  s << 0.5 * tau * tau * q_u, tau * q_u;
  return s;
}

// Weights p(s) = sqrt(c1 s^2 + c2 s + c3) actually used for direction l (see the header): the exact
// ones, with p^2 += 1e-12 scale, or a constant weight when c1 tau^2 < 1e-4 c3.
struct Weights {
  double c1 = 0.0, c2 = 0.0, c3 = 0.0;
};
Weights integrand_weights(const Mat3& Q_u, const Vec6& l, double tau) noexcept {
  const Vec3 lp = l.head<3>();
  const Vec3 lv = l.tail<3>();
  const Vec3 Qlp = Q_u * lp;
  Weights w;
  w.c1 = std::max(0.0, lp.dot(Qlp));
  w.c2 = 2.0 * lv.dot(Qlp);
  w.c3 = std::max(0.0, lv.dot(Q_u * lv));
  const double scale = w.c1 * tau * tau + std::abs(w.c2) * tau + w.c3;
  const double floor = 1e-12 * std::max(Q_u.trace(), 1e-300) * l.squaredNorm() * (1.0 + tau * tau);
  w.c3 += 1e-12 * scale + floor;
  if (w.c1 * tau * tau < 1e-4 * w.c3) {
    // Cancellation regime of the c1 > 0 closed forms: a constant weight >= the true p on [0, tau]
    // keeps the ellipsoid external (second-order loss of tightness <= ~1e-4).
    w.c3 = w.c3 + w.c1 * tau * tau + std::abs(w.c2) * tau;
    w.c1 = 0.0;
    w.c2 = 0.0;
  }
  return w;
}

struct ShapeParts {
  Mat6 shape = Mat6::Zero();  // Q_z^l
  Mat6 base = Mat6::Zero();   // Q_f / p0 + J (x) Q_u  (Q_z^l = (p0 + h) base)
  double p0 = 0.0;
  double h = 0.0;
};

ShapeParts tight_parts(const Mat6& Q_f, const Mat3& Q_u, const Vec6& l, double tau) noexcept {
  ShapeParts out;
  const double lQl = std::max(0.0, l.dot(Q_f * l));
  out.p0 = std::sqrt(lQl + 1e-12 * std::max(Q_f.trace(), 1e-300) * l.squaredNorm());
  out.base = Q_f / out.p0;
  if (tau > 0.0) {
    const Weights w = integrand_weights(Q_u, l, tau);
    const auto I = root_quadratic_integrals(w.c1, w.c2, w.c3, tau);
    // The weights are positive on [0, tau] by construction, so I always exists.
    const RootQuadraticIntegrals r = I.value_or(RootQuadraticIntegrals{});
    out.h = r.h;
    out.base.topLeftCorner<3, 3>() += r.J11 * Q_u;  // (C.4) H = J (x) Q_u
    out.base.topRightCorner<3, 3>() += r.J12 * Q_u;
    out.base.bottomLeftCorner<3, 3>() += r.J12 * Q_u;
    out.base.bottomRightCorner<3, 3>() += r.J22 * Q_u;
  }
  out.shape = (out.p0 + out.h) * out.base;  // (B.31)
  out.shape = 0.5 * (out.shape + out.shape.transpose());
  return out;
}

// Reference shape of step k for whitening the directions.
Mat6 reference_shape(const Mat6& Q_f, const Mat3& Q_u, double tau) noexcept {
  Mat6 M = Q_f;
  const double t2 = tau * tau;
  M.topLeftCorner<3, 3>() += tau * (t2 * tau / 3.0) * Q_u;
  M.topRightCorner<3, 3>() += tau * (t2 / 2.0) * Q_u;
  M.bottomLeftCorner<3, 3>() += tau * (t2 / 2.0) * Q_u;
  M.bottomRightCorner<3, 3>() += tau * tau * Q_u;
  const double reg = 1e-9 * std::max(M.diagonal().maxCoeff(), 1e-300);
  return M + reg * Mat6::Identity();
}

Mat6 whitening_matrix(const Mat6& M) noexcept {
  // l = L^-T u maps unit u to the normals of E(0, M) that are uniform in whitened coordinates.
  const Eigen::LLT<Mat6> llt(M);
  const Mat6 L = llt.matrixL();
  return L.transpose().triangularView<Eigen::Upper>().solve(Mat6::Identity());
}

void validate_common(const Ellipsoid6& target, const Ellipsoid3& input, const BackwardReachOptions& options) {
  validate_ellipsoid("target", target);
  validate_ellipsoid("input", input);
  options.validate();
}

}  // namespace

std::optional<RootQuadraticIntegrals> root_quadratic_integrals(double c1, double c2, double c3,
                                                               double T) noexcept {
  if (!std::isfinite(c1) || !std::isfinite(c2) || !std::isfinite(c3) || !std::isfinite(T))
    return std::nullopt;
  if (c1 < 0.0 || T < 0.0) return std::nullopt;
  if (T == 0.0) return RootQuadraticIntegrals{};
  const auto quad = [&](double s) { return (c1 * s + c2) * s + c3; };
  RootQuadraticIntegrals r;
  if (c1 > 0.0) {
    const double D = 4.0 * c1 * c3 - c2 * c2;  // >= 0 iff the quadratic is >= 0 everywhere
    const double s_min = -c2 / (2.0 * c1);     // vertex of the parabola
    const double q_min = (s_min > 0.0 && s_min < T) ? quad(s_min) : std::min(quad(0.0), quad(T));
    if (q_min < -1e-14 * std::max({std::abs(c3), c1 * T * T, std::abs(c2) * T})) return std::nullopt;
    const double sc1 = std::sqrt(c1);
    const double R0 = std::sqrt(std::max(0.0, quad(0.0)));
    const double RT = std::sqrt(std::max(0.0, quad(T)));
    double I0 = 0.0;  // J22 = int ds / R
    if (D > 0.0) {
      // ln(2 sqrt(c1) R + u), u = 2 c1 s + c2, evaluated without cancellation for u < 0.
      const auto log_arg = [&](double s, double R) {
        const double u = 2.0 * c1 * s + c2;
        return u >= 0.0 ? std::log(2.0 * sc1 * R + u) : std::log(D) - std::log(2.0 * sc1 * R - u);
      };
      I0 = (log_arg(T, RT) - log_arg(0.0, R0)) / sc1;
    } else {
      // Perfect square: R = sqrt(c1) |s - s*|; diverges if the root is in [0, T].
      if (s_min >= 0.0 && s_min <= T) return std::nullopt;
      I0 = std::abs(std::log(std::abs(T - s_min)) - std::log(std::abs(s_min))) / sc1;
    }
    const double Dp = std::max(D, 0.0);
    r.h = ((2.0 * c1 * T + c2) * RT - c2 * R0) / (4.0 * c1) + Dp / (8.0 * c1) * I0;
    r.J22 = I0;
    r.J12 = (RT - R0) / c1 - c2 / (2.0 * c1) * I0;
    r.J11 = ((2.0 * c1 * T - 3.0 * c2) * RT + 3.0 * c2 * R0) / (4.0 * c1 * c1) +
            (3.0 * c2 * c2 - 4.0 * c1 * c3) / (8.0 * c1 * c1) * I0;
    return r;
  }
  if (c2 != 0.0) {
    // c1 = 0: R2 = sqrt(c2 s + c3) (integrable even if it vanishes at an end point).
    if (c3 < 0.0 || c2 * T + c3 < 0.0) return std::nullopt;
    if (c3 == 0.0 && c2 * T + c3 == 0.0) return std::nullopt;
    const double R0 = std::sqrt(c3);
    const double RT = std::sqrt(c2 * T + c3);
    const auto J12_at = [&](double s, double R) { return 2.0 / (3.0 * c2) * (s * R - 2.0 * c3 * R / c2); };
    const auto J11_at = [&](double s, double R) {
      return 2.0 / (5.0 * c2) * (s * s * R - 2.0 * c3 * J12_at(s, R));
    };
    r.h = 2.0 * (RT * RT * RT - R0 * R0 * R0) / (3.0 * c2);
    r.J22 = 2.0 * (RT - R0) / c2;
    r.J12 = J12_at(T, RT) - J12_at(0.0, R0);
    r.J11 = J11_at(T, RT) - J11_at(0.0, R0);
    return r;
  }
  if (c3 <= 0.0) return std::nullopt;  // integrand 1/0
  const double sc3 = std::sqrt(c3);
  r.h = sc3 * T;
  r.J11 = T * T * T / (3.0 * sc3);
  r.J12 = T * T / (2.0 * sc3);
  r.J22 = T / sc3;
  return r;
}

TightShape tight_external_shape(const Mat6& target_shape, const Mat3& input_shape, const Vec6& l,
                                double time_to_go) noexcept {
  const ShapeParts parts = tight_parts(target_shape, input_shape, l, std::max(0.0, time_to_go));
  TightShape out;
  out.shape = parts.shape;
  const double n = l.norm();
  out.support = n > 0.0 ? std::sqrt(std::max(0.0, l.dot(parts.shape * l))) / n : 0.0;
  return out;
}

void BackwardReachOptions::validate() const {
  require(std::isfinite(horizon) && horizon > 0.0, "horizon", "must be finite and > 0 s", horizon);
  require(steps >= 1 && steps <= 100000, "steps", "must be in [1, 100000]", steps);
  require(direction_count >= 1 && direction_count <= 1000000, "direction_count", "must be in [1, 1000000]",
          direction_count);
}

std::vector<Vec6> unit_sphere_directions(int count, std::uint64_t seed) {
  require(count >= 1, "direction_count", "must be >= 1", count);
  std::vector<Vec6> out;
  out.reserve(static_cast<std::size_t>(count));
  for (int i = 0; i < 6 && static_cast<int>(out.size()) < count; ++i) {
    out.push_back(Vec6::Unit(i));
    if (static_cast<int>(out.size()) < count) out.push_back(-Vec6::Unit(i));
  }
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  while (static_cast<int>(out.size()) < count) {
    Vec6 g;
    for (int i = 0; i < 6; ++i) g(i) = normal(rng);
    const double n = g.norm();
    if (n > 1e-6) out.push_back(g / n);
  }
  return out;
}

// ------------------------------------------------------------------------------------------------
BackwardReach::BackwardReach(const Ellipsoid6& target, const Ellipsoid3& input,
                             const BackwardReachOptions& options)
    : target_(target), input_(input) {
  validate_common(target, input, options);
  horizon_ = options.horizon;
  steps_ = options.steps;
  direction_count_ = options.direction_count;
  base_directions_ = unit_sphere_directions(direction_count_, options.direction_seed);

  const Mat6& Q_f = target_.shape();
  const Mat3& Q_u = input_.shape();
  const Mat6 P_f = regularised_inverse(Q_f);
  pack_quadratic_form(P_f, target_inverse_.data());

  whitening_.assign(static_cast<std::size_t>(steps_) + 1, Mat6::Identity());
  inverse_shapes_.assign(static_cast<std::size_t>(steps_) * direction_count_ * kPacked, 0.0);
  box_half_widths_.assign(static_cast<std::size_t>(steps_) + 1, Vec6::Zero());
  box_half_widths_[0] = regularised(Q_f).diagonal().cwiseMax(0.0).cwiseSqrt() * (1.0 + 1e-9);

  for (int k = 1; k <= steps_; ++k) {
    const double tau = time_to_go(k);
    if (options.whiten_directions) whitening_[k] = whitening_matrix(reference_shape(Q_f, Q_u, tau));
    // G = Phi(t, t_f) = [I, -tau I; 0, I] maps z to state coordinates (B.29).
    Mat6 G = Mat6::Identity();
    G.topRightCorner<3, 3>() = -tau * Mat3::Identity();
    Vec6 half = Vec6::Constant(std::numeric_limits<double>::infinity());
    double* table = inverse_shapes_.data() + static_cast<std::size_t>(k - 1) * direction_count_ * kPacked;
    for (int j = 0; j < direction_count_; ++j) {
      const Vec6 l = direction(k, j);
      const ShapeParts parts = tight_parts(Q_f, Q_u, l, tau);
      const Mat6 Q_used = regularised(parts.shape);
      const Mat6 P = Eigen::LLT<Mat6>(Q_used).solve(Mat6::Identity());
      pack_quadratic_form(0.5 * (P + P.transpose()), table + static_cast<std::size_t>(j) * kPacked);
      const Mat6 Q_w = G * Q_used * G.transpose();
      half = half.cwiseMin(Q_w.diagonal().cwiseMax(0.0).cwiseSqrt());
    }
    box_half_widths_[k] = half * (1.0 + 1e-9);  // sqrt(1 + kMembershipTol) < 1 + 1e-9
  }
}

Vec6 BackwardReach::direction(int k, int j) const noexcept {
  if (k < 1 || k > steps_ || j < 0 || j >= direction_count_) return Vec6::Zero();
  const Vec6 l = whitening_[k] * base_directions_[j];
  return l / l.norm();
}

Vec6 BackwardReach::center(int k, const Vec6& target_center) const noexcept {
  const double tau = time_to_go(std::clamp(k, 0, steps_));
  const Vec3& q_u = input_.center();
  Vec6 q;  // (4.6)
  q << 0.5 * q_u * tau * tau - target_center.tail<3>() * tau + target_center.head<3>(),
      -q_u * tau + target_center.tail<3>();
  return q;
}

geometry::Ellipsoid6 BackwardReach::tight_ellipsoid(int k, int j) const {
  require(k >= 0 && k <= steps_, "k", "must be in [0, steps]", k);
  if (k == 0) return target_;
  require(j >= 0 && j < direction_count_, "j", "must be in [0, direction_count)", j);
  const double tau = time_to_go(k);
  const ShapeParts parts = tight_parts(target_.shape(), input_.shape(), direction(k, j), tau);
  Mat6 G = Mat6::Identity();
  G.topRightCorner<3, 3>() = -tau * Mat3::Identity();
  Mat6 Q_w = G * parts.shape * G.transpose();
  Q_w = 0.5 * (Q_w + Q_w.transpose());
  geometry::Ellipsoid6 out;
  out.set_unchecked(center(k), Q_w);
  return out;
}

Vec6 BackwardReach::offset_z(int k, const Vec6& x, const Vec6& target_center) const noexcept {
  const double tau = time_to_go(k);
  Vec6 y;  // y = Phi(t_f, t) x = [p + tau v; v]
  y << x.head<3>() + tau * x.tail<3>(), x.tail<3>();
  return y - target_center + input_shift(input_.center(), tau);
}

bool BackwardReach::contains(int k, const Vec6& x, const Vec6& target_center) const noexcept {
  if (k < 0 || k > steps_) return false;
  if (!x.allFinite()) return true;
  // Bounding-box prefilter in state coordinates (exact: the box contains the intersection).
  const Vec6 dx = x - center(k, target_center);
  if ((dx.cwiseAbs().array() > box_half_widths_[k].array()).any()) return false;
  double w[kPacked];
  monomials(offset_z(k, x, target_center), w);
  if (k == 0) return packed_dot(target_inverse_.data(), w) <= 1.0 + kMembershipTol;
  const double* table = step_table(k);
  for (int j = 0; j < direction_count_; ++j) {
    if (packed_dot(table + static_cast<std::size_t>(j) * kPacked, w) > 1.0 + kMembershipTol) return false;
  }
  return true;
}

int BackwardReach::first_reaching_step(const Vec6& x, const Vec6& target_center) const noexcept {
  if (!x.allFinite()) return 0;
  for (int k = 0; k <= steps_; ++k) {
    if (contains(k, x, target_center)) return k;
  }
  return -1;
}

void BackwardReach::tube_bounds(const Vec6& target_center, Vec6& lo, Vec6& hi) const noexcept {
  lo = Vec6::Constant(std::numeric_limits<double>::infinity());
  hi = -lo;
  for (int k = 0; k <= steps_; ++k) {
    const Vec6 c = center(k, target_center);
    lo = lo.cwiseMin(c - box_half_widths_[k]);
    hi = hi.cwiseMax(c + box_half_widths_[k]);
  }
}

double BackwardReach::max_normalized_distance(int k, const Vec6& x,
                                              const Vec6& target_center) const noexcept {
  if (k < 0 || k > steps_ || !x.allFinite()) return std::numeric_limits<double>::infinity();
  double w[kPacked];
  monomials(offset_z(k, x, target_center), w);
  if (k == 0) return packed_dot(target_inverse_.data(), w);
  const double* table = step_table(k);
  double m = 0.0;
  for (int j = 0; j < direction_count_; ++j) {
    m = std::max(m, packed_dot(table + static_cast<std::size_t>(j) * kPacked, w));
  }
  return m;
}

// ------------------------------------------------------------------------------------------------
ExactBackwardCheck::ExactBackwardCheck(const Ellipsoid6& target, const Ellipsoid3& input,
                                       const BackwardReachOptions& options)
    : target_(target), input_(input) {
  validate_common(target, input, options);
  horizon_ = options.horizon;
  steps_ = options.steps;
  target_inverse_ = regularised_inverse(target_.shape());
}

GaugeResult ExactBackwardCheck::gauge(int k, const Vec6& x, const Vec6& target_center, bool stop_at_verdict,
                                      double rel_tol, int max_iterations) const noexcept {
  GaugeResult out;
  out.gauge_upper = std::numeric_limits<double>::infinity();
  if (k < 0 || k > steps_ || !x.allFinite() || !target_center.allFinite()) return out;
  const double tau = time_to_go(k);
  Vec6 y;
  y << x.head<3>() + tau * x.tail<3>(), x.tail<3>();
  const Vec6 d = y - target_center + input_shift(input_.center(), tau);
  const auto decide = [&](GaugeResult& r) {
    if (r.gauge_lower > 1.0 + kMembershipTol) {
      r.verdict = ReachVerdict::kUnreachable;
    } else if (r.gauge_upper <= 1.0) {
      r.verdict = ReachVerdict::kReachable;
    } else {
      r.verdict = ReachVerdict::kUndecided;
    }
  };
  const double target_gauge = std::sqrt(std::max(0.0, d.dot(target_inverse_ * d)));
  if (tau == 0.0 || d.squaredNorm() == 0.0) {
    // Z = X_f (or d = 0): the gauge of an ellipsoid is explicit.
    out.gauge_lower = out.gauge_upper = target_gauge;
    out.direction = target_inverse_ * d;
    decide(out);
    return out;
  }
  const Mat6& Q_f = target_.shape();
  const Mat3& Q_u = input_.shape();
  out.gauge_upper = target_gauge;  // E(0, Q_f) is inside Z - q_z
  Vec6 l = (regularised_inverse(reference_shape(Q_f, Q_u, tau)) * d).normalized();
  for (int it = 0; it < max_iterations; ++it) {
    out.iterations = it + 1;
    const ShapeParts parts = tight_parts(Q_f, Q_u, l, tau);
    // Lower bound: gauge of the external ellipsoid E_l (contains Z) at d.
    Eigen::LLT<Mat6> llt(parts.shape);
    if (llt.info() != Eigen::Success) break;
    const Vec6 Pd = llt.solve(d);
    const double lower = std::sqrt(std::max(0.0, d.dot(Pd)));
    if (lower > out.gauge_lower) {
      out.gauge_lower = lower;
      out.direction = l;
    }
    // Upper bound: admissible witness z_w = Q_f l / p0 + int [s; 1] (x) Q_u b(s) / p_w(s) ds with
    // p_w >= sqrt(b^T Q_u b) (inputs inside E(0, Q_u), target point inside E(0, Q_f)); d = t z_w + r
    // and r in gauge_{E(0,Q_f)}(r) (Z - q_z), so gamma <= t + gauge(r).
    {
      const Vec3 lp = l.head<3>();
      const Vec3 lv = l.tail<3>();
      const double c1 = std::max(0.0, lp.dot(Q_u * lp));
      const double c2 = 2.0 * lv.dot(Q_u * lp);
      const double c3 = std::max(0.0, lv.dot(Q_u * lv));
      const double p0 = std::sqrt(std::max(0.0, l.dot(Q_f * l)));
      Mat6 base = Mat6::Zero();
      if (p0 > 0.0) base = Q_f / p0;
      const double scale = c1 * tau * tau + std::abs(c2) * tau + c3;
      std::optional<RootQuadraticIntegrals> I;
      if (scale > 0.0 && c1 * tau * tau >= 1e-4 * c3) {
        I = root_quadratic_integrals(c1, c2, c3 + 1e-12 * scale, tau);
      }
      if (!I && scale > 0.0) {  // constant weight = max of the true p on [0, tau]
        I = root_quadratic_integrals(0.0, 0.0, scale, tau);
      }
      if (I) {
        base.topLeftCorner<3, 3>() += I->J11 * Q_u;
        base.topRightCorner<3, 3>() += I->J12 * Q_u;
        base.bottomLeftCorner<3, 3>() += I->J12 * Q_u;
        base.bottomRightCorner<3, 3>() += I->J22 * Q_u;
      }
      const Vec6 z_w = base * l;
      const double zz = z_w.squaredNorm();
      if (zz > 0.0) {
        const double t = d.dot(z_w) / zz;
        if (t >= 0.0) {
          const Vec6 r = d - t * z_w;
          // (1 + 1e-9): target_inverse_ is of the slightly larger Q_f + reg I.
          const double upper = t + (1.0 + 1e-9) * std::sqrt(std::max(0.0, r.dot(target_inverse_ * r)));
          out.gauge_upper = std::min(out.gauge_upper, upper);
        }
      }
    }
    decide(out);
    if (stop_at_verdict && out.verdict != ReachVerdict::kUndecided) return out;
    if (out.gauge_upper - out.gauge_lower <= rel_tol * std::max(1.0, out.gauge_lower)) break;
    const double n = Pd.norm();
    if (!(n > 0.0) || !std::isfinite(n)) break;
    l = Pd / n;  // fixed point l <- (Q_z^l)^-1 d: at the optimum z(l) is parallel to d
  }
  decide(out);
  return out;
}

int ExactBackwardCheck::first_reaching_step(const Vec6& x, const Vec6& target_center) const noexcept {
  if (!x.allFinite()) return 0;
  for (int k = 0; k <= steps_; ++k) {
    if (gauge(k, x, target_center).verdict != ReachVerdict::kUnreachable) return k;
  }
  return -1;
}

}  // namespace safeteleop::reach
