#include "safeteleop/qp/dense_solver.hpp"

#include <algorithm>
#include <cmath>

#include "dual_active_set.hpp"
#include "safeteleop/core/clock.hpp"
#include "safeteleop/core/error.hpp"

namespace safeteleop::qp {
namespace {

// Rows: [0, m_eq) equalities, [m_eq, m_eq + m) general rows, [m_eq + m, m_eq + m + n) bounds.
class DenseOracle final : public detail::RowOracle {
 public:
  DenseOracle(int n_cap, int rows_cap)
      : chol_(MatX::Zero(n_cap, n_cap)),
        hinv_diag_(VecX::Zero(n_cap)),
        tmp_(VecX::Zero(n_cap)),
        norms_(VecX::Zero(rows_cap)) {}

  /// Factorises H (or detects a diagonal one). Returns false if H is not positive definite.
  bool setup(const DenseProblem& p, bool refactor) noexcept {
    p_ = &p;
    n_ = static_cast<int>(p.H.rows());
    me_ = static_cast<int>(p.A_eq.rows());
    m_ = static_cast<int>(p.A.rows());
    if (!refactor) return true;
    diagonal_ = true;
    for (int j = 0; j < n_ && diagonal_; ++j)
      for (int i = 0; i < n_; ++i)
        if (i != j && p.H(i, j) != 0.0) {
          diagonal_ = false;
          break;
        }
    if (diagonal_) {
      for (int i = 0; i < n_; ++i) {
        if (!(p.H(i, i) > 0.0)) return false;
        hinv_diag_[i] = 1.0 / p.H(i, i);
      }
    } else {
      // Cholesky H = G Gᵀ (lower G) in the preallocated block; symmetric part of H is used.
      for (int j = 0; j < n_; ++j) {
        double d = p.H(j, j);
        for (int k = 0; k < j; ++k) d -= chol_(j, k) * chol_(j, k);
        if (!(d > 1e-300)) return false;
        const double g = std::sqrt(d);
        chol_(j, j) = g;
        for (int i = j + 1; i < n_; ++i) {
          double s = 0.5 * (p.H(i, j) + p.H(j, i));
          for (int k = 0; k < j; ++k) s -= chol_(i, k) * chol_(j, k);
          chol_(i, j) = s / g;
        }
      }
    }
    for (int i = 0; i < me_; ++i) norms_[i] = p.A_eq.row(i).norm();
    for (int i = 0; i < m_; ++i) norms_[me_ + i] = p.A.row(i).norm();
    for (int i = 0; i < n_; ++i) norms_[me_ + m_ + i] = 1.0;
    return true;
  }

  void h_inv(double* v) const noexcept {
    if (diagonal_) {
      for (int i = 0; i < n_; ++i) v[i] *= hinv_diag_[i];
      return;
    }
    for (int i = 0; i < n_; ++i) {  // G z = v
      double s = v[i];
      for (int k = 0; k < i; ++k) s -= chol_(i, k) * v[k];
      v[i] = s / chol_(i, i);
    }
    for (int i = n_ - 1; i >= 0; --i) {  // Gᵀ x = z
      double s = v[i];
      for (int k = i + 1; k < n_; ++k) s -= chol_(k, i) * v[k];
      v[i] = s / chol_(i, i);
    }
  }

  void unconstrained(double* x_u) noexcept override {
    for (int i = 0; i < n_; ++i) x_u[i] = -p_->f[i];
    h_inv(x_u);
  }

  void values(const double* x, double* v) noexcept override {
    Eigen::Map<const VecX> xm(x, n_);
    if (me_ > 0) Eigen::Map<VecX>(v, me_).noalias() = p_->A_eq * xm;
    if (m_ > 0) Eigen::Map<VecX>(v + me_, m_).noalias() = p_->A * xm;
    for (int i = 0; i < n_; ++i) v[me_ + m_ + i] = x[i];
  }

  double row_norm(int r) noexcept override { return norms_[r]; }

  double row_dot(int r, const double* w) const noexcept {
    if (r < me_) return p_->A_eq.row(r).dot(Eigen::Map<const VecX>(w, n_).transpose());
    if (r < me_ + m_) return p_->A.row(r - me_).dot(Eigen::Map<const VecX>(w, n_).transpose());
    return w[r - me_ - m_];
  }

  void m_column(int r, const int* W, int w, double* out, double* m_rr) noexcept override {
    const int nb0 = me_ + m_;
    if (diagonal_ && r >= nb0) {  // H⁻¹ e_k = e_k / h_k: O(1) per working row
      const int k = r - nb0;
      const double hk = hinv_diag_[k];
      for (int i = 0; i < w; ++i) {
        const int q = W[i];
        if (q < me_)
          out[i] = p_->A_eq(q, k) * hk;
        else if (q < nb0)
          out[i] = p_->A(q - me_, k) * hk;
        else
          out[i] = (q - nb0 == k) ? hk : 0.0;
      }
      *m_rr = hk;
      return;
    }
    double* t = tmp_.data();
    if (r < me_) {
      for (int i = 0; i < n_; ++i) t[i] = p_->A_eq(r, i);
    } else if (r < nb0) {
      for (int i = 0; i < n_; ++i) t[i] = p_->A(r - me_, i);
    } else {
      for (int i = 0; i < n_; ++i) t[i] = 0.0;
      t[r - nb0] = 1.0;
    }
    h_inv(t);
    *m_rr = row_dot(r, t);
    for (int i = 0; i < w; ++i) out[i] = row_dot(W[i], t);
  }

  void primal(const double* x_u, const int* W, const double* coef, int w, double* x) noexcept override {
    double* g = tmp_.data();
    adjoint(W, coef, w, g);
    h_inv(g);
    for (int i = 0; i < n_; ++i) x[i] = x_u[i] - g[i];
  }

  void adjoint(const int* W, const double* coef, int w, double* g) noexcept override {
    for (int i = 0; i < n_; ++i) g[i] = 0.0;
    const int nb0 = me_ + m_;
    for (int i = 0; i < w; ++i) {
      const int q = W[i];
      const double c = coef[i];
      if (q < me_)
        for (int k = 0; k < n_; ++k) g[k] += c * p_->A_eq(q, k);
      else if (q < nb0)
        for (int k = 0; k < n_; ++k) g[k] += c * p_->A(q - me_, k);
      else
        g[q - nb0] += c;
    }
  }

  double gradient_scale() noexcept override {
    double s = 0.0;
    for (int i = 0; i < n_; ++i) s = std::max(s, std::abs(p_->H(i, i)));
    return s;
  }

 private:
  const DenseProblem* p_ = nullptr;
  int n_ = 0, me_ = 0, m_ = 0;
  bool diagonal_ = true;
  MatX chol_;
  VecX hinv_diag_, tmp_, norms_;
};

template <typename Derived>
bool finite(const Eigen::DenseBase<Derived>& m) noexcept {
  for (Eigen::Index j = 0; j < m.cols(); ++j)
    for (Eigen::Index i = 0; i < m.rows(); ++i)
      if (!std::isfinite(m(i, j))) return false;
  return true;
}

double clamp_bound(double v) noexcept {
  if (v >= kInfinity) return kInfinity;
  if (v <= -kInfinity) return -kInfinity;
  return v;
}

}  // namespace

struct DenseSolver::Impl {
  Impl(int n, int me, int m, const Settings& s)
      : n_cap(n),
        me_cap(me),
        m_cap(m),
        settings(s),
        core(n, me + m + n),
        oracle(n, me + m + n),
        x(VecX::Zero(n)),
        y_eq(VecX::Zero(me)),
        y(VecX::Zero(m)),
        y_b(VecX::Zero(n)),
        f_eq(VecX::Zero(me)),
        f_y(VecX::Zero(m)),
        f_b(VecX::Zero(n)) {}
  int n_cap, me_cap, m_cap;
  Settings settings;
  detail::DualActiveSet core;
  DenseOracle oracle;
  VecX x, y_eq, y, y_b, f_eq, f_y, f_b;
  int n = 0, me = 0, m = 0;
  Info info;

  Status fail(Status s, std::int64_t t0) noexcept {
    info = Info{};
    info.status = s;
    info.solve_us = 1e-3 * static_cast<double>(monotonic_ns() - t0);
    return s;
  }

  Status solve(const DenseProblem& p, WarmStart warm) noexcept {
    const std::int64_t t0 = monotonic_ns();
    const auto nn = p.H.rows();
    const auto pm = p.A.rows();
    const auto pme = p.A_eq.rows();
    const bool has_bounds = p.lb.size() > 0 || p.ub.size() > 0;
    if (nn <= 0 || nn > n_cap || p.H.cols() != nn || p.f.size() != nn || pm > m_cap || pme > me_cap ||
        (pm > 0 && p.A.cols() != nn) || p.l.size() != pm || p.u.size() != pm ||
        (pme > 0 && p.A_eq.cols() != nn) || p.b_eq.size() != pme ||
        (has_bounds && (p.lb.size() != nn || p.ub.size() != nn)))
      return fail(Status::invalid_input, t0);
    if (!finite(p.H) || !finite(p.f) || !finite(p.A) || !finite(p.A_eq) || !finite(p.b_eq))
      return fail(Status::invalid_input, t0);
    n = static_cast<int>(nn);
    m = static_cast<int>(pm);
    me = static_cast<int>(pme);
    const int rows = me + m + n;
    core.set_sizes(n, rows);
    double* lo = core.lo();
    double* up = core.up();
    for (int i = 0; i < me; ++i) lo[i] = up[i] = p.b_eq[i];
    for (int i = 0; i < m; ++i) {
      if (std::isnan(p.l[i]) || std::isnan(p.u[i]) || p.l[i] > p.u[i]) return fail(Status::invalid_input, t0);
      lo[me + i] = clamp_bound(p.l[i]);
      up[me + i] = clamp_bound(p.u[i]);
    }
    for (int i = 0; i < n; ++i) {
      const double l = has_bounds ? p.lb[i] : -kInfinity;
      const double u = has_bounds ? p.ub[i] : kInfinity;
      if (std::isnan(l) || std::isnan(u) || l > u) return fail(Status::invalid_input, t0);
      lo[me + m + i] = clamp_bound(l);
      up[me + m + i] = clamp_bound(u);
    }
    const bool refactor = warm != WarmStart::keep;
    if (!oracle.setup(p, refactor)) return fail(Status::invalid_input, t0);

    const Status s = core.run(oracle, settings, warm);
    const double* xs = core.x();
    const double* ys = core.y();
    const double* ray = core.farkas();
    for (int i = 0; i < n; ++i) x[i] = xs[i];
    for (int i = 0; i < me; ++i) {
      y_eq[i] = ys[i];
      f_eq[i] = ray[i];
    }
    for (int i = 0; i < m; ++i) {
      y[i] = ys[me + i];
      f_y[i] = ray[me + i];
    }
    for (int i = 0; i < n; ++i) {
      y_b[i] = ys[me + m + i];
      f_b[i] = ray[me + m + i];
    }
    info.status = s;
    info.iterations = core.iterations();
    info.active_constraints = core.working_set_size();
    double obj = 0.0;
    for (int j = 0; j < n; ++j) {
      double hx = 0.0;
      for (int i = 0; i < n; ++i) hx += p.H(i, j) * x[i];
      obj += x[j] * (0.5 * hx + p.f[j]);
    }
    info.objective = obj;
    info.solve_us = 1e-3 * static_cast<double>(monotonic_ns() - t0);
    return s;
  }
};

DenseSolver::DenseSolver(int n_capacity, int m_eq_capacity, int m_capacity, const Settings& settings) {
  require(n_capacity > 0, "n_capacity", "must be positive", n_capacity);
  require(m_eq_capacity >= 0, "m_eq_capacity", "must be >= 0", m_eq_capacity);
  require(m_capacity >= 0, "m_capacity", "must be >= 0", m_capacity);
  settings.validate();
  impl_ = std::make_unique<Impl>(n_capacity, m_eq_capacity, m_capacity, settings);
}
DenseSolver::~DenseSolver() = default;
DenseSolver::DenseSolver(DenseSolver&&) noexcept = default;
DenseSolver& DenseSolver::operator=(DenseSolver&&) noexcept = default;

Status DenseSolver::solve(const DenseProblem& problem, WarmStart warm_start) noexcept {
  return impl_->solve(problem, warm_start);
}
Eigen::Ref<const VecX> DenseSolver::x() const noexcept { return impl_->x.head(impl_->n); }
Eigen::Ref<const VecX> DenseSolver::y_eq() const noexcept { return impl_->y_eq.head(impl_->me); }
Eigen::Ref<const VecX> DenseSolver::y() const noexcept { return impl_->y.head(impl_->m); }
Eigen::Ref<const VecX> DenseSolver::y_bounds() const noexcept { return impl_->y_b.head(impl_->n); }
Eigen::Ref<const VecX> DenseSolver::farkas_y_eq() const noexcept { return impl_->f_eq.head(impl_->me); }
Eigen::Ref<const VecX> DenseSolver::farkas_y() const noexcept { return impl_->f_y.head(impl_->m); }
Eigen::Ref<const VecX> DenseSolver::farkas_y_bounds() const noexcept { return impl_->f_b.head(impl_->n); }
const Info& DenseSolver::info() const noexcept { return impl_->info; }
const Settings& DenseSolver::settings() const noexcept { return impl_->settings; }
void DenseSolver::set_settings(const Settings& settings) {
  settings.validate();
  impl_->settings = settings;
}

}  // namespace safeteleop::qp
