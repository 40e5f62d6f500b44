// Goldfarb–Idnani dual active set for min ½‖a − a0‖² s.t. G a ≤ h in fixed dimension D.
// Internally rows are written in the GI convention n_iᵀa ≥ b_i with n_i = −g_i, b_i = −h_i.

#include "safeteleop/qp/min_norm.hpp"

#include <cmath>
#include <limits>

namespace safeteleop::qp {

const char* to_string(MinNormStatus status) noexcept {
  switch (status) {
    case MinNormStatus::kSolved:
      return "solved";
    case MinNormStatus::kInfeasible:
      return "infeasible";
    case MinNormStatus::kMaxIterations:
      return "max_iterations";
    case MinNormStatus::kInvalidInput:
      return "invalid_input";
  }
  return "unknown";
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Row accessors: count() rows, row(i, n, b) writes the GI row n_iᵀa ≥ b_i.
template <int D>
struct DenseRows {
  const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, D>>& G;
  const Eigen::Ref<const VecX>& h;
  [[nodiscard]] int count() const noexcept { return static_cast<int>(G.rows()); }
  void row(int i, Vec<D>& n, double& b) const noexcept {
    n = -G.row(i).transpose();
    b = -h(i);
  }
};

// (4.24) after eliminating η: aᵀ(p − v_j) ≥ 1.
template <int D>
struct SvmRows {
  const Vec<D>& p;
  const Eigen::Ref<const Eigen::Matrix<double, D, Eigen::Dynamic>>& V;
  [[nodiscard]] int count() const noexcept { return static_cast<int>(V.cols()); }
  void row(int i, Vec<D>& n, double& b) const noexcept {
    n = p - V.col(i);
    b = 1.0;
  }
};

// (5.8): row 0 is aᵀy_t ≥ −1, rows 1..n are −aᵀv_j ≥ 1.
template <int D>
struct ReachRows {
  const Vec<D>& y_t;
  const Eigen::Ref<const Eigen::Matrix<double, D, Eigen::Dynamic>>& V;
  [[nodiscard]] int count() const noexcept { return static_cast<int>(V.cols()) + 1; }
  void row(int i, Vec<D>& n, double& b) const noexcept {
    if (i == 0) {
      n = y_t;
      b = -1.0;
    } else {
      n = -V.col(i - 1);
      b = 1.0;
    }
  }
};

// Givens rotation [c s; -s c] with [c s; -s c] [x; y] = [r; 0].
inline void givens(double x, double y, double& c, double& s, double& r) noexcept {
  if (y == 0.0) {
    c = 1.0;
    s = 0.0;
    r = x;
    return;
  }
  r = std::hypot(x, y);
  c = x / r;
  s = y / r;
}

template <int D>
inline void rotate_columns(Mat<D>& J, int j, double c, double s) noexcept {
  for (int i = 0; i < D; ++i) {
    const double a = J(i, j);
    const double b = J(i, j + 1);
    J(i, j) = c * a + s * b;
    J(i, j + 1) = -s * a + c * b;
  }
}

template <int D, class Rows>
MinNormResult<D> solve_core(const Rows& rows, const Vec<D>& a0, const MinNormOptions& options) noexcept {
  MinNormResult<D> result;
  const int m = rows.count();
  if (!a0.allFinite() || !(options.tolerance >= 0.0) || options.max_iterations < 0) return result;

  Mat<D> J = Mat<D>::Identity();  // orthogonal; first q columns span the active normals
  Mat<D> R = Mat<D>::Zero();      // upper triangular q×q: N_active = J[:, :q] R
  Vec<D> u = Vec<D>::Zero();      // multipliers of the active rows
  std::array<int, D> active{};
  int q = 0;
  Vec<D> x = a0;
  Vec<D> n_p;
  double b_p = 0.0;
  Vec<D> d;
  Vec<D> z;
  Vec<D> r;
  int iterations = 0;

  auto is_active = [&](int i) noexcept {
    for (int j = 0; j < q; ++j) {
      if (active[j] == i) return true;
    }
    return false;
  };

  auto drop = [&](int k) noexcept {
    // Remove column k of R; restore the triangle with Givens rotations on rows k..q-1.
    for (int j = k; j + 1 < q; ++j) {
      R.col(j) = R.col(j + 1);
      active[j] = active[j + 1];
      u(j) = u(j + 1);
    }
    R.col(q - 1).setZero();
    u(q - 1) = 0.0;
    for (int j = k; j + 1 < q; ++j) {
      double c = 1.0;
      double s = 0.0;
      double rho = 0.0;
      givens(R(j, j), R(j + 1, j), c, s, rho);
      for (int col = j; col + 1 < q; ++col) {
        const double a = R(j, col);
        const double b = R(j + 1, col);
        R(j, col) = c * a + s * b;
        R(j + 1, col) = -s * a + c * b;
      }
      R(j + 1, j) = 0.0;
      rotate_columns<D>(J, j, c, s);
    }
    --q;
    for (int j = q; j < D; ++j) R.row(j).setZero();
  };

  while (true) {
    // Step 1: most violated row (normalised violation).
    int p = -1;
    double worst = 0.0;
    for (int i = 0; i < m; ++i) {
      Vec<D> n_i;
      double b_i = 0.0;
      rows.row(i, n_i, b_i);
      if (!n_i.allFinite() || !std::isfinite(b_i)) {
        result = MinNormResult<D>{};
        return result;
      }
      const double norm = n_i.norm();
      if (norm <= std::numeric_limits<double>::min()) {
        if (b_i > options.tolerance) {  // 0 ≥ b_i violated: row alone is a certificate
          result.status = MinNormStatus::kInfeasible;
          result.iterations = iterations;
          result.active_count = 1;
          result.active[0] = i;
          result.multipliers[0] = 1.0;
          return result;
        }
        continue;
      }
      const double violation = (b_i - n_i.dot(x)) / norm;
      if (violation > options.tolerance * (1.0 + std::abs(b_i) / norm) && violation > worst &&
          !is_active(i)) {
        worst = violation;
        p = i;
      }
    }
    if (p < 0) {
      result.status = MinNormStatus::kSolved;
      break;
    }
    rows.row(p, n_p, b_p);
    double u_plus = 0.0;

    // Step 2: move until row p is active (full step) or an active row must go (partial step).
    while (true) {
      if (iterations >= options.max_iterations) {
        result.status = MinNormStatus::kMaxIterations;
        goto done;
      }
      d.noalias() = J.transpose() * n_p;
      z.setZero();
      for (int j = q; j < D; ++j) z += d(j) * J.col(j);
      // r = R⁻¹ d[0:q] (back substitution)
      for (int i = q - 1; i >= 0; --i) {
        double s = d(i);
        for (int j = i + 1; j < q; ++j) s -= R(i, j) * r(j);
        r(i) = s / R(i, i);
      }
      double t1 = kInf;
      int k = -1;
      for (int j = 0; j < q; ++j) {
        if (r(j) > 0.0) {
          const double t = u(j) / r(j);
          if (t < t1) {
            t1 = t;
            k = j;
          }
        }
      }
      const double zn = z.dot(n_p);
      const double s_p = n_p.dot(x) - b_p;  // < 0 while violated
      const double t2 = (z.norm() <= 1e-13 * n_p.norm()) || zn <= 0.0 ? kInf : std::max(0.0, -s_p / zn);
      if (t1 == kInf && t2 == kInf) {
        // n_p = N r with r ≤ 0: y = [−r; 1] is a Farkas certificate.
        result.status = MinNormStatus::kInfeasible;
        result.active_count = q + 1;
        for (int j = 0; j < q; ++j) {
          result.active[j] = active[j];
          result.multipliers[j] = std::max(0.0, -r(j));
        }
        result.active[q] = p;
        result.multipliers[q] = 1.0;
        result.iterations = iterations;
        return result;
      }
      ++iterations;
      if (t2 == kInf) {  // dual step only
        for (int j = 0; j < q; ++j) u(j) -= t1 * r(j);
        u_plus += t1;
        u(k) = 0.0;
        drop(k);
        continue;
      }
      const double t = std::min(t1, t2);
      x += t * z;
      for (int j = 0; j < q; ++j) u(j) -= t * r(j);
      u_plus += t;
      if (t2 <= t1) {
        // Add row p: rotate d[q+1..D) into d[q].
        for (int j = D - 1; j > q; --j) {
          double c = 1.0;
          double s = 0.0;
          double rho = 0.0;
          givens(d(j - 1), d(j), c, s, rho);
          d(j - 1) = rho;
          d(j) = 0.0;
          rotate_columns<D>(J, j - 1, c, s);
        }
        for (int i = 0; i <= q; ++i) R(i, q) = d(i);
        active[q] = p;
        u(q) = u_plus;
        ++q;
        break;
      }
      u(k) = 0.0;
      drop(k);
    }
  }
done:
  result.a = x;
  result.iterations = iterations;
  result.active_count = q;
  for (int j = 0; j < q; ++j) {
    result.active[j] = active[j];
    result.multipliers[j] = std::max(0.0, u(j));
  }
  return result;
}

}  // namespace

template <int D>
MinNormResult<D> solve_min_norm(const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, D>>& G,
                                const Eigen::Ref<const VecX>& h, const Vec<D>& a0,
                                const MinNormOptions& options) noexcept {
  if (G.rows() != h.size()) return MinNormResult<D>{};
  return solve_core<D>(DenseRows<D>{G, h}, a0, options);
}

template <int D>
SeparatingPlane<D> svm_separating_plane(
    const Vec<D>& point, const Eigen::Ref<const Eigen::Matrix<double, D, Eigen::Dynamic>>& vertices,
    const MinNormOptions& options) noexcept {
  SeparatingPlane<D> plane;
  if (!point.allFinite()) return plane;
  const MinNormResult<D> res = solve_core<D>(SvmRows<D>{point, vertices}, Vec<D>::Zero(), options);
  plane.status = res.status;
  plane.iterations = res.iterations;
  if (res.status != MinNormStatus::kSolved) return plane;
  plane.a = res.a;
  double max_v = -kInf;
  for (Eigen::Index j = 0; j < vertices.cols(); ++j) max_v = std::max(max_v, res.a.dot(vertices.col(j)));
  plane.eta = vertices.cols() > 0 ? -max_v : 1.0 - res.a.dot(point);
  return plane;
}

template <int D>
SeparatingPlane<D> reach_separating_plane(
    const Vec<D>& target, const Eigen::Ref<const Eigen::Matrix<double, D, Eigen::Dynamic>>& vertices,
    const MinNormOptions& options) noexcept {
  SeparatingPlane<D> plane;
  if (!target.allFinite()) return plane;
  const MinNormResult<D> res = solve_core<D>(ReachRows<D>{target, vertices}, Vec<D>::Zero(), options);
  plane.status = res.status;
  plane.iterations = res.iterations;
  if (res.status != MinNormStatus::kSolved) return plane;
  plane.a = res.a;
  plane.eta = 1.0;
  return plane;
}

#define SAFETELEOP_INSTANTIATE_MIN_NORM(D)                                                              \
  template MinNormResult<D> solve_min_norm<D>(                                                          \
      const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, D>>&, const Eigen::Ref<const VecX>&, \
      const Vec<D>&, const MinNormOptions&) noexcept;                                                   \
  template SeparatingPlane<D> svm_separating_plane<D>(                                                  \
      const Vec<D>&, const Eigen::Ref<const Eigen::Matrix<double, D, Eigen::Dynamic>>&,                 \
      const MinNormOptions&) noexcept;                                                                  \
  template SeparatingPlane<D> reach_separating_plane<D>(                                                \
      const Vec<D>&, const Eigen::Ref<const Eigen::Matrix<double, D, Eigen::Dynamic>>&,                 \
      const MinNormOptions&) noexcept;

SAFETELEOP_INSTANTIATE_MIN_NORM(2)
SAFETELEOP_INSTANTIATE_MIN_NORM(3)
SAFETELEOP_INSTANTIATE_MIN_NORM(6)
#undef SAFETELEOP_INSTANTIATE_MIN_NORM

}  // namespace safeteleop::qp
