#include "safeteleop/qp/dense_solver.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "dual_active_set.hpp"
#include "safeteleop/core/clock.hpp"
#include "safeteleop/core/error.hpp"

namespace safeteleop::qp {
namespace {

using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Rows: [0, m_eq) equalities, [m_eq, m_eq + m) general rows, [m_eq + m, m_eq + m + n) bounds.
//
// The oracle owns a copy of the matrices, made by load() (the only pass that reads H, A_eq, A of the
// caller): H column-major (for the objective of non-solved answers and the Cholesky), [A_eq; A]
// row-major (every product the method does is by rows: a row's values, a column of M, Σ cᵢaᵢ), each
// row with its Euclidean norm and its nonzero span [first, last] (condensed MPC rows are zero beyond
// their stage: the products touch the span only). Validation, the diagonal test, the Cholesky
// factor and the per-row "changed" flags (for keep_working_set) come out of the same pass.
class DenseOracle final : public detail::RowOracle {
 public:
  DenseOracle(int n_cap, int rows_cap)
      : hc_(MatX::Zero(n_cap, n_cap)),
        chol_(RowMat::Zero(n_cap, n_cap)),
        hinv_diag_(VecX::Zero(n_cap)),
        tmp_(VecX::Zero(n_cap)),
        a_(RowMat::Zero(std::max(rows_cap, 1), n_cap)),
        norms_(VecX::Ones(std::max(rows_cap, 1))),
        first_(Eigen::VectorXi::Zero(rows_cap)),
        len_(Eigen::VectorXi::Zero(rows_cap)),
        changed_(Eigen::Matrix<std::uint8_t, Eigen::Dynamic, 1>::Ones(rows_cap)) {}

  int n() const noexcept { return n_; }
  int me() const noexcept { return me_; }
  int m() const noexcept { return m_; }
  bool loaded() const noexcept { return loaded_; }

  /// Copies H (unless `keep_hessian`) and [A_eq; A], checks finiteness, detects a diagonal H, factorises
  /// it (skipped when it equals the previous copy), computes row norms and spans and marks the rows
  /// that differ from the previous copy. False (and the copy is marked unusable) for non-finite
  /// entries or H not positive definite.
  bool load(const DenseProblem& p, bool keep_hessian) noexcept {
    const int n = static_cast<int>(p.H.rows());
    const int me = static_cast<int>(p.A_eq.rows());
    const int m = static_cast<int>(p.A.rows());
    const bool comparable = loaded_ && n == n_;
    loaded_ = false;
    if (!(keep_hessian && comparable)) {
      hessian_same_ = comparable && factor_valid_;
      if (!load_hessian(p.H, n)) {
        factor_valid_ = false;
        return false;
      }
    } else {
      hessian_same_ = factor_valid_;
    }
    n_ = n;
    const bool rows_comparable = comparable && hessian_same_;
    if (!copy_rows(p.A_eq, 0, rows_comparable && me == me_) ||
        !copy_rows(p.A, me, rows_comparable && me == me_ && m == m_)) {
      factor_valid_ = false;
      return false;
    }
    me_ = me;
    m_ = m;
    if (!hessian_same_ && !factorise()) {
      factor_valid_ = false;
      return false;
    }
    factor_valid_ = true;
    loaded_ = true;
    return true;
  }

  /// The matrices are those of the previous load (Changes::vectors): every row keeps its factorisation.
  void keep_matrices() noexcept {
    hessian_same_ = true;
    for (int r = 0; r < me_ + m_; ++r) changed_[r] = 0;
  }

  void set_linear(const VecX& f) noexcept { f_ = f.data(); }

  void h_inv(double* v) const noexcept {
    if (diagonal_) {
      for (int i = 0; i < n_; ++i) v[i] *= hinv_diag_[i];
      return;
    }
    for (int i = 0; i < n_; ++i) {  // G z = v, G lower, row i contiguous
      const double* Gi = chol_.row(i).data();
      double s = v[i];
      for (int k = 0; k < i; ++k) s -= Gi[k] * v[k];
      v[i] = s / Gi[i];
    }
    for (int i = n_ - 1; i >= 0; --i) {  // Gᵀ x = z, column-oriented (row i of G)
      const double* Gi = chol_.row(i).data();
      const double xi = v[i] / Gi[i];
      v[i] = xi;
      for (int k = 0; k < i; ++k) v[k] -= Gi[k] * xi;
    }
  }

  void unconstrained(double* x_u) noexcept override {
    for (int i = 0; i < n_; ++i) x_u[i] = -f_[i];
    h_inv(x_u);
  }

  void values(const double* x, double* v) noexcept override {
    const int rows = me_ + m_;
    for (int r = 0; r < rows; ++r) v[r] = span_dot(r, x);
    for (int i = 0; i < n_; ++i) v[rows + i] = x[i];
  }

  double row_norm(int r) noexcept override { return r < me_ + m_ ? norms_[r] : 1.0; }

  bool row_unchanged(int r) noexcept override {
    if (!hessian_same_) return false;
    return r >= me_ + m_ || changed_[r] == 0;
  }

  void m_column(int r, const int* W, int w, double* out, double* m_rr) noexcept override {
    const int nb0 = me_ + m_;
    if (diagonal_ && r >= nb0) {  // H⁻¹ e_k = e_k / h_k: O(1) per working row
      const int k = r - nb0;
      const double hk = hinv_diag_[k];
      for (int i = 0; i < w; ++i) {
        const int q = W[i];
        out[i] = q < nb0 ? a_(q, k) * hk : ((q - nb0 == k) ? hk : 0.0);
      }
      *m_rr = hk;
      return;
    }
    double* t = tmp_.data();
    if (diagonal_) {  // t = H⁻¹ a_r on the span of row r; entries of M by the intersection of spans
      const int f0 = first_[r], len = len_[r];
      const double* ar = a_.row(r).data();
      double mrr = 0.0;
      for (int k = f0; k < f0 + len; ++k) {
        t[k] = ar[k] * hinv_diag_[k];
        mrr += ar[k] * t[k];
      }
      *m_rr = mrr;
      for (int i = 0; i < w; ++i) {
        const int q = W[i];
        if (q >= nb0) {
          const int k = q - nb0;
          out[i] = (k >= f0 && k < f0 + len) ? t[k] : 0.0;
          continue;
        }
        const int lo = std::max(f0, first_[q]);
        const int hi = std::min(f0 + len, first_[q] + len_[q]);
        out[i] = hi > lo ? Eigen::Map<const VecX>(a_.row(q).data() + lo, hi - lo)
                               .dot(Eigen::Map<const VecX>(t + lo, hi - lo))
                         : 0.0;
      }
      return;
    }
    if (r < nb0) {
      for (int i = 0; i < n_; ++i) t[i] = a_(r, i);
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
      if (q < nb0) {
        const int f0 = first_[q], len = len_[q];
        Eigen::Map<VecX>(g + f0, len) += c * Eigen::Map<const VecX>(a_.row(q).data() + f0, len);
      } else {
        g[q - nb0] += c;
      }
    }
  }

  double gradient_scale() noexcept override { return h_scale_; }

  /// ½xᵀHx + fᵀx from the copy of H (O(n) for a diagonal H).
  double objective(const double* x) const noexcept {
    double obj = 0.0;
    if (diagonal_) {
      for (int i = 0; i < n_; ++i) obj += x[i] * (0.5 * hc_(i, i) * x[i] + f_[i]);
      return obj;
    }
    for (int j = 0; j < n_; ++j) {
      const double hx = Eigen::Map<const VecX>(hc_.col(j).data(), n_).dot(Eigen::Map<const VecX>(x, n_));
      obj += x[j] * (0.5 * hx + f_[j]);
    }
    return obj;
  }

 private:
  double span_dot(int r, const double* x) const noexcept {
    const int f0 = first_[r], len = len_[r];
    return Eigen::Map<const VecX>(a_.row(r).data() + f0, len).dot(Eigen::Map<const VecX>(x + f0, len));
  }

  double row_dot(int r, const double* w) const noexcept {
    if (r < me_ + m_) return span_dot(r, w);
    return w[r - me_ - m_];
  }

  // One pass over H: copy, finiteness, diagonal test, comparison with the previous copy.
  bool load_hessian(const MatX& H, int n) noexcept {
    double bad = 0.0;  // v − v is NaN for ±∞ and NaN
    bool offdiag = false;
    bool same = hessian_same_;
    double scale = 0.0;
    for (int j = 0; j < n; ++j) {
      const double* src = H.col(j).data();
      double* dst = hc_.col(j).data();
      for (int i = 0; i < n; ++i) {
        const double v = src[i];
        bad += v - v;
        same = same && dst[i] == v;
        offdiag = offdiag || (v != 0.0 && i != j);
        dst[i] = v;
      }
      scale = std::max(scale, std::abs(src[j]));
    }
    hessian_same_ = same && !std::isnan(bad);
    diagonal_next_ = !offdiag;
    h_scale_ = scale;
    return !std::isnan(bad);
  }

  bool factorise() noexcept {
    diagonal_ = diagonal_next_;
    if (diagonal_) {
      for (int i = 0; i < n_; ++i) {
        if (!(hc_(i, i) > 0.0)) return false;
        hinv_diag_[i] = 1.0 / hc_(i, i);
      }
      return true;
    }
    // Cholesky H = G Gᵀ (lower G, row-major: the inner products run along rows); symmetric part of H.
    for (int j = 0; j < n_; ++j) {
      double* Gj = chol_.row(j).data();
      double d = hc_(j, j);
      for (int k = 0; k < j; ++k) d -= Gj[k] * Gj[k];
      if (!(d > 1e-300)) return false;
      const double g = std::sqrt(d);
      Gj[j] = g;
      for (int i = j + 1; i < n_; ++i) {
        double* Gi = chol_.row(i).data();
        double s = 0.5 * (hc_(i, j) + hc_(j, i));
        for (int k = 0; k < j; ++k) s -= Gi[k] * Gj[k];
        Gi[j] = s / g;
      }
    }
    return true;
  }

  // Copies the rows of S into a_ from row `off`, eight rows at a time (each column of S read as one
  // contiguous run), with norms, spans, finiteness and the comparison with the previous copy.
  bool copy_rows(const MatX& S, int off, bool comparable) noexcept {
    const int rs = static_cast<int>(S.rows());
    const int n = n_;
    const Eigen::Index ld = S.rows();
    double bad = 0.0;
    constexpr int kBlock = 8;
    for (int i0 = 0; i0 < rs; i0 += kBlock) {
      const int bi = std::min(kBlock, rs - i0);
      double nrm[kBlock] = {};
      int first[kBlock], last[kBlock];
      bool diff[kBlock];
      for (int b = 0; b < kBlock; ++b) {
        first[b] = n;
        last[b] = -1;
        diff[b] = !comparable;
      }
      const double* src = S.data() + i0;
      for (int j = 0; j < n; ++j, src += ld) {
        for (int b = 0; b < bi; ++b) {
          const double v = src[b];
          double& dst = a_(off + i0 + b, j);
          bad += v - v;
          diff[b] = diff[b] || dst != v;
          dst = v;
          nrm[b] += v * v;
          if (v != 0.0) {
            first[b] = std::min(first[b], j);
            last[b] = j;
          }
        }
      }
      for (int b = 0; b < bi; ++b) {
        const int r = off + i0 + b;
        norms_[r] = std::sqrt(nrm[b]);
        first_[r] = last[b] >= 0 ? first[b] : 0;
        len_[r] = last[b] >= 0 ? last[b] - first[b] + 1 : 0;
        changed_[r] = diff[b] ? 1 : 0;
      }
    }
    return !std::isnan(bad);
  }

  MatX hc_;      // copy of H
  RowMat chol_;  // lower Cholesky factor of H (general H)
  VecX hinv_diag_, tmp_;
  RowMat a_;                                                // [A_eq; A], row-major
  VecX norms_;                                              // row norms (bounds: 1)
  Eigen::VectorXi first_, len_;                             // nonzero span of each row
  Eigen::Matrix<std::uint8_t, Eigen::Dynamic, 1> changed_;  // row differs from the previous copy
  const double* f_ = nullptr;
  int n_ = 0, me_ = 0, m_ = 0;
  double h_scale_ = 0.0;
  bool diagonal_ = true, diagonal_next_ = true;
  bool hessian_same_ = false;  // H (and its factor) equal to the previous solve's
  bool factor_valid_ = false;  // hinv_diag_ / chol_ factorise hc_
  bool loaded_ = false;        // the copy is complete and valid (a later Changes::vectors may use it)
};

template <typename Derived>
bool finite(const Eigen::DenseBase<Derived>& m) noexcept {
  double bad = 0.0;  // v − v is NaN for ±∞ and NaN; no early exit, so the loop vectorises
  const auto* d = m.derived().data();
  for (Eigen::Index i = 0; i < m.size(); ++i) bad += d[i] - d[i];
  return !std::isnan(bad);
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
        oracle(n, me + m),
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

  Status solve(const DenseProblem& p, WarmStart warm, DenseChanges changes) noexcept {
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
    if (!finite(p.f) || !finite(p.b_eq)) return fail(Status::invalid_input, t0);
    const int n_new = static_cast<int>(nn);
    const int m_new = static_cast<int>(pm);
    const int me_new = static_cast<int>(pme);
    // The vectors: O(n + m) per solve.
    double* lo = core.lo();
    double* up = core.up();
    for (int i = 0; i < me_new; ++i) lo[i] = up[i] = p.b_eq[i];
    for (int i = 0; i < m_new; ++i) {
      if (std::isnan(p.l[i]) || std::isnan(p.u[i]) || p.l[i] > p.u[i]) return fail(Status::invalid_input, t0);
      lo[me_new + i] = clamp_bound(p.l[i]);
      up[me_new + i] = clamp_bound(p.u[i]);
    }
    for (int i = 0; i < n_new; ++i) {
      const double l = has_bounds ? p.lb[i] : -kInfinity;
      const double u = has_bounds ? p.ub[i] : kInfinity;
      if (std::isnan(l) || std::isnan(u) || l > u) return fail(Status::invalid_input, t0);
      lo[me_new + m_new + i] = clamp_bound(l);
      up[me_new + m_new + i] = clamp_bound(u);
    }
    // The matrices: one pass over what may have changed, nothing when the caller says nothing did.
    bool reuse = changes == DenseChanges::vectors || warm == WarmStart::keep;
    if (reuse && !(oracle.loaded() && oracle.n() == n_new && oracle.me() == me_new && oracle.m() == m_new))
      reuse = false;
    if (reuse)
      oracle.keep_matrices();
    else if (!oracle.load(p, changes == DenseChanges::no_hessian))
      return fail(Status::invalid_input, t0);
    oracle.set_linear(p.f);
    n = n_new;
    m = m_new;
    me = me_new;
    const int rows = me + m + n;
    core.set_sizes(n, rows);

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
    if (s == Status::solved) {
      // Stationarity Hx = −f − Σ y_r a_r gives ½xᵀHx + fᵀx = ½(fᵀx − Σ y_r a_rᵀx), with a_rᵀx the row
      // values the method already holds: O(n + rows) instead of O(n²).
      const double* v = core.values();
      double fx = 0.0, yv = 0.0;
      for (int i = 0; i < n; ++i) fx += p.f[i] * xs[i];
      for (int r = 0; r < rows; ++r) yv += ys[r] * v[r];
      info.objective = 0.5 * (fx - yv);
    } else {
      info.objective = oracle.objective(xs);
    }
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

Status DenseSolver::solve(const DenseProblem& problem, WarmStart warm_start, DenseChanges changes) noexcept {
  return impl_->solve(problem, warm_start, changes);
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
