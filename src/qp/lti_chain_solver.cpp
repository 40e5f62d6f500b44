#include "safeteleop/qp/lti_chain_solver.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "dual_active_set.hpp"
#include "safeteleop/core/clock.hpp"
#include "safeteleop/core/error.hpp"

namespace safeteleop::qp {
namespace {

// Chain products. NY, NW are compile-time sizes (fast path for the 6-state/3-input double
// integrator) or Eigen::Dynamic. Rows: [0, rows) stage rows, [rows, rows + n) variable bounds.
template <int NY, int NW>
class ChainOracle final : public detail::RowOracle {
  // 3-axis double integrator (Φ = [I, aI; 0, I], Γ = [bI; cI], detected by exact comparison): the
  // chain passes run per axis, p ← p + a v + b u, v ← v + c u (9 multiplications per stage instead of
  // the 54 of the dense 6×6 and 6×3 products). Same products up to round-off.
  static constexpr bool kCanUseAxes = NY == 6 && NW == 3;

  using MatYY = Eigen::Matrix<double, NY, NY>;
  using MatYW = Eigen::Matrix<double, NY, NW>;
  using MatWY = Eigen::Matrix<double, NW, NY>;
  using VecY = Eigen::Matrix<double, NY, 1>;
  using VecW = Eigen::Matrix<double, NW, 1>;
  using MatYX = Eigen::Matrix<double, NY, Eigen::Dynamic>;

 public:
  ChainOracle(int N_cap, int nw, int ny, int rows_cap)
      : nw_(nw),
        ny_(ny),
        Phi_(ny, ny),
        PhiT_(ny, ny),
        Gamma_(ny, nw),
        GammaT_(nw, ny),
        GGt_(ny, ny),
        T_(ny, ny),
        Y_(MatYX::Zero(ny, N_cap + 1)),
        Ylin_(MatYX::Zero(ny, N_cap + 1)),
        Inj_(MatYX::Zero(ny, N_cap + 1)),
        Ct_(MatYX::Zero(ny, std::max(rows_cap, 1))),
        gram_(MatYX::Zero(ny, ny * N_cap)),
        q_(VecY::Zero(ny)),
        q2_(VecY::Zero(ny)),
        aw_(VecW::Zero(nw)),
        stage_(Eigen::VectorXi::Zero(std::max(rows_cap, 1))),
        hinv_(VecX::Zero(N_cap * nw)),
        w_(VecX::Zero(N_cap * nw)),
        g_(VecX::Zero(N_cap * nw)),
        norms_(VecX::Zero(std::max(rows_cap, 1))),
        row_same_(Eigen::Matrix<std::uint8_t, Eigen::Dynamic, 1>::Zero(std::max(rows_cap, 1))) {
    stage_.setConstant(-1);  // no row seen yet
  }

  /// Copies the matrices unless `keep` and they were copied for the same horizon and row count before
  /// (then only the vectors are read from p; a first solve or a shape change under `keep` copies them,
  /// and the core then starts cold). `axis_kernels`: Settings::chain_axis_kernels.
  void setup(const LtiChainProblem& p, bool keep, bool axis_kernels) noexcept {
    p_ = &p;
    allow_axes_ = axis_kernels;
    N_ = p.horizon;
    rows_ = p.rows;
    n_ = N_ * nw_;
    bool h_same = n_ == h_n_;
    for (int k = 0; k < n_; ++k) {
      const double hinv = 1.0 / p.h[k];
      h_same = h_same && hinv == hinv_[k];
      hinv_[k] = hinv;
    }
    h_n_ = n_;
    if (keep && matrices_valid_ && N_ == matrices_N_ && rows_ == matrices_rows_) return;
    matrices_valid_ = true;
    matrices_N_ = N_;
    matrices_rows_ = rows_;
    // Rows equal to the previous solve's (exact comparison) keep their norm and, when the metric
    // (h, Φ, Γ) is unchanged too, their part of the working-set factorisation (row_unchanged()).
    for (int i = 0; i < rows_; ++i) {
      const bool same = stage_[i] == p.stage[i] && Ct_.col(i) == p.C.row(i).transpose();
      row_same_[i] = same ? 1 : 0;
      if (same) continue;
      Ct_.col(i) = p.C.row(i).transpose();
      stage_[i] = p.stage[i];
      norms_[i] = -1.0;  // computed lazily from the Gramian
    }
    // Φ, Γ and N are the same every cycle of an MPC: the Gramians are recomputed only when they change
    // (exact comparison, so any change is seen).
    const bool dynamics_same = gram_horizon_ >= N_ && Phi_ == p.Phi && Gamma_ == p.Gamma;
    metric_same_ = h_same && dynamics_same;
    if (dynamics_same) return;
    detect_axes(p);
    for (int i = 0; i < rows_; ++i) norms_[i] = -1.0;
    Phi_ = p.Phi;
    PhiT_ = Phi_.transpose();
    Gamma_ = p.Gamma;
    GammaT_ = Gamma_.transpose();
    GGt_.noalias() = Gamma_ * GammaT_;
    // Controllability Gramians G_s = Σ_{j<s} Φʲ Γ Γᵀ Φʲᵀ give ‖a_i‖² = c_iᵀ G_{s_i} c_i.
    gram_.block(0, 0, ny_, ny_) = GGt_;
    for (int s = 1; s < N_; ++s) {
      T_.noalias() = Phi_ * gram_.block(0, (s - 1) * ny_, ny_, ny_);
      gram_.block(0, s * ny_, ny_, ny_).noalias() = T_ * PhiT_;
      gram_.block(0, s * ny_, ny_, ny_) += GGt_;
    }
    gram_horizon_ = N_;
  }

  bool axes() const noexcept { return kCanUseAxes && allow_axes_ && is_axes_; }

  void unconstrained(double* x_u) noexcept override {
    for (int k = 0; k < n_; ++k) x_u[k] = -p_->f[k] * hinv_[k];
  }

  void values(const double* x, double* v) noexcept override {
    Y_.col(0) = p_->y0;
    if (axes()) {
      double* Y = Y_.data();  // column k at 6k: p (3), v (3)
      for (int k = 0; k < N_; ++k) {
        const double* y = Y + 6 * k;
        double* yn = Y + 6 * (k + 1);
        const double* u = x + 3 * k;
        for (int j = 0; j < 3; ++j) {
          yn[j] = y[j] + ax_a_ * y[3 + j] + ax_b_ * u[j];
          yn[3 + j] = y[3 + j] + ax_c_ * u[j];
        }
      }
    } else {
      for (int k = 0; k < N_; ++k) {
        Y_.col(k + 1).noalias() = Phi_ * Y_.col(k);
        Y_.col(k + 1).noalias() += Gamma_ * Eigen::Map<const VecW>(x + k * nw_, nw_);
      }
    }
    for (int i = 0; i < rows_; ++i) v[i] = Ct_.col(i).dot(Y_.col(stage_[i]));
    for (int k = 0; k < n_; ++k) v[rows_ + k] = x[k];
  }

  double row_norm(int r) noexcept override {
    if (r >= rows_) return 1.0;
    if (norms_[r] < 0.0) {
      const int s = stage_[r];
      q_.noalias() = gram_.block(0, (s - 1) * ny_, ny_, ny_) * Ct_.col(r);
      norms_[r] = std::sqrt(std::max(0.0, Ct_.col(r).dot(q_)));
    }
    return norms_[r];
  }

  void m_column(int r, const int* W, int w, double* out, double* m_rr) noexcept override {
    // w = H⁻¹ a_r, then one forward simulation of the linear chain gives a_iᵀ w for every row.
    int first = 0, last = 0;
    double mrr = 0.0;
    if (r < rows_ && axes()) {
      const int s = stage_[r];
      double q[6];
      for (int j = 0; j < 6; ++j) q[j] = Ct_(j, r);
      for (int k = s - 1; k >= 0; --k) {  // a_k = Γᵀ q, q ← Φᵀ q
        for (int j = 0; j < 3; ++j) {
          const double a = ax_b_ * q[j] + ax_c_ * q[3 + j];
          const double wj = a * hinv_[k * 3 + j];
          w_[k * 3 + j] = wj;
          mrr += a * wj;
          q[3 + j] += ax_a_ * q[j];
        }
      }
      for (int k = s * 3; k < n_; ++k) w_[k] = 0.0;
      first = 0;
      last = s;
    } else if (r < rows_) {
      const int s = stage_[r];
      q_ = Ct_.col(r);
      for (int k = s - 1; k >= 0; --k) {  // adjoint: a_k = Γᵀ (Φᵀ)^{s-1-k} c
        aw_.noalias() = GammaT_ * q_;
        for (int j = 0; j < nw_; ++j) {
          const double a = aw_[j];
          const double wj = a * hinv_[k * nw_ + j];
          w_[k * nw_ + j] = wj;
          mrr += a * wj;
        }
        q2_.noalias() = PhiT_ * q_;
        q_ = q2_;
      }
      for (int k = s * nw_; k < n_; ++k) w_[k] = 0.0;
      first = 0;
      last = s;  // w is zero from stage s on
    } else {
      const int k0 = r - rows_;
      for (int k = 0; k < n_; ++k) w_[k] = 0.0;
      w_[k0] = hinv_[k0];
      mrr = hinv_[k0];
      first = k0 / nw_;
      last = first + 1;
    }
    *m_rr = mrr;
    // The response is needed up to the last stage of a working row only.
    int top = first;
    for (int i = 0; i < w; ++i)
      if (W[i] < rows_) top = std::max(top, stage_[W[i]]);
    Ylin_.col(first).setZero();
    if (axes()) {
      double* Y = Ylin_.data();
      for (int k = first; k < top; ++k) {
        const double* y = Y + 6 * k;
        double* yn = Y + 6 * (k + 1);
        if (k < last) {
          const double* u = w_.data() + 3 * k;
          for (int j = 0; j < 3; ++j) {
            yn[j] = y[j] + ax_a_ * y[3 + j] + ax_b_ * u[j];
            yn[3 + j] = y[3 + j] + ax_c_ * u[j];
          }
        } else {
          for (int j = 0; j < 3; ++j) {
            yn[j] = y[j] + ax_a_ * y[3 + j];
            yn[3 + j] = y[3 + j];
          }
        }
      }
    } else {
      for (int k = first; k < top; ++k) {
        Ylin_.col(k + 1).noalias() = Phi_ * Ylin_.col(k);
        if (k < last) Ylin_.col(k + 1).noalias() += Gamma_ * Eigen::Map<const VecW>(w_.data() + k * nw_, nw_);
      }
    }
    for (int i = 0; i < w; ++i) {
      const int q = W[i];
      if (q < rows_) {
        const int s = stage_[q];
        out[i] = s <= first ? 0.0 : Ct_.col(q).dot(Ylin_.col(s));
      } else {
        out[i] = w_[q - rows_];
      }
    }
  }

  void primal(const double* x_u, const int* W, const double* coef, int w, double* x) noexcept override {
    adjoint(W, coef, w, g_.data());
    for (int k = 0; k < n_; ++k) x[k] = x_u[k] - g_[k] * hinv_[k];
  }

  void adjoint(const int* W, const double* coef, int w, double* g) noexcept override {
    // Aᵀ λ by one backward (adjoint) recursion over the stages.
    int top = 0;
    Inj_.leftCols(N_ + 1).setZero();
    for (int k = 0; k < n_; ++k) g_[k] = 0.0;
    for (int i = 0; i < w; ++i) {
      const int q = W[i];
      if (q < rows_) {
        Inj_.col(stage_[q]) += coef[i] * Ct_.col(q);
        top = std::max(top, stage_[q]);
      } else {
        g_[q - rows_] += coef[i];
      }
    }
    if (axes()) {
      double q[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
      const double* inj = Inj_.data();
      for (int k = top; k >= 1; --k) {
        for (int j = 0; j < 6; ++j) q[j] += inj[6 * k + j];
        for (int j = 0; j < 3; ++j) {
          g_[(k - 1) * 3 + j] += ax_b_ * q[j] + ax_c_ * q[3 + j];
          q[3 + j] += ax_a_ * q[j];
        }
      }
      if (g != g_.data())
        for (int k = 0; k < n_; ++k) g[k] = g_[k];
      return;
    }
    q_.setZero();
    for (int k = top; k >= 1; --k) {
      q_ += Inj_.col(k);
      aw_.noalias() = GammaT_ * q_;
      for (int j = 0; j < nw_; ++j) g_[(k - 1) * nw_ + j] += aw_[j];
      q2_.noalias() = PhiT_ * q_;
      q_ = q2_;
    }
    if (g != g_.data())
      for (int k = 0; k < n_; ++k) g[k] = g_[k];
  }

  bool row_unchanged(int r) noexcept override { return metric_same_ && (r >= rows_ || row_same_[r] != 0); }

  double gradient_scale() noexcept override {
    double s = 0.0;
    for (int k = 0; k < n_; ++k) s = std::max(s, p_->h[k]);
    return s;
  }

 private:
  void detect_axes(const LtiChainProblem& p) noexcept {
    is_axes_ = false;
    if constexpr (kCanUseAxes) {
      const double a = p.Phi(0, 3), b = p.Gamma(0, 0), c = p.Gamma(3, 0);
      for (int i = 0; i < 6; ++i)
        for (int j = 0; j < 6; ++j) {
          const double want = i == j ? 1.0 : (j == i + 3 ? a : 0.0);
          if (p.Phi(i, j) != want) return;
        }
      for (int i = 0; i < 6; ++i)
        for (int j = 0; j < 3; ++j) {
          const double want = i == j ? b : (i == j + 3 ? c : 0.0);
          if (p.Gamma(i, j) != want) return;
        }
      ax_a_ = a;
      ax_b_ = b;
      ax_c_ = c;
      is_axes_ = true;
    }
  }

  const LtiChainProblem* p_ = nullptr;
  bool allow_axes_ = true, is_axes_ = false;
  bool matrices_valid_ = false;  // C, stage, Φ, Γ copied by a full setup (WarmStart::keep may skip it)
  int matrices_N_ = -1, matrices_rows_ = -1;
  double ax_a_ = 0.0, ax_b_ = 0.0, ax_c_ = 0.0;
  int nw_, ny_;
  int N_ = 0, rows_ = 0, n_ = 0;
  int gram_horizon_ = 0;  // gram_ holds G_1 … G_{gram_horizon_} for Phi_, Gamma_
  int h_n_ = -1;          // size of hinv_ of the previous setup
  bool metric_same_ = false;
  MatYY Phi_, PhiT_;
  MatYW Gamma_;
  MatWY GammaT_;
  MatYY GGt_, T_;
  MatYX Y_, Ylin_, Inj_, Ct_, gram_;
  VecY q_, q2_;
  VecW aw_;
  Eigen::VectorXi stage_;
  VecX hinv_, w_, g_, norms_;
  Eigen::Matrix<std::uint8_t, Eigen::Dynamic, 1> row_same_;  // row i equal to the previous solve's
};

double clamp_bound(double v) noexcept {
  if (v >= kInfinity) return kInfinity;
  if (v <= -kInfinity) return -kInfinity;
  return v;
}

}  // namespace

struct LtiChainSolver::Impl {
  Impl(int N, int nw_, int ny_, int rows, const Settings& s)
      : N_cap(N),
        nw(nw_),
        ny(ny_),
        rows_cap(rows),
        settings(s),
        core(N * nw_, rows + N * nw_),
        x(VecX::Zero(N * nw_)),
        y(VecX::Zero(std::max(rows, 1))),
        y_b(VecX::Zero(N * nw_)),
        f_y(VecX::Zero(std::max(rows, 1))),
        f_b(VecX::Zero(N * nw_)) {
    if (ny_ == 6 && nw_ == 3)
      oracle = std::make_unique<ChainOracle<6, 3>>(N, nw_, ny_, rows);
    else
      oracle = std::make_unique<ChainOracle<Eigen::Dynamic, Eigen::Dynamic>>(N, nw_, ny_, rows);
    if (ny_ == 6 && nw_ == 3)
      fixed = static_cast<ChainOracle<6, 3>*>(oracle.get());
    else
      dynamic = static_cast<ChainOracle<Eigen::Dynamic, Eigen::Dynamic>*>(oracle.get());
  }
  int N_cap, nw, ny, rows_cap;
  Settings settings;
  detail::DualActiveSet core;
  std::unique_ptr<detail::RowOracle> oracle;
  ChainOracle<6, 3>* fixed = nullptr;
  ChainOracle<Eigen::Dynamic, Eigen::Dynamic>* dynamic = nullptr;
  VecX x, y, y_b, f_y, f_b;
  int n = 0, rows = 0;
  Info info;

  Status fail(Status s, std::int64_t t0) noexcept {
    info = Info{};
    info.status = s;
    info.solve_us = 1e-3 * static_cast<double>(monotonic_ns() - t0);
    return s;
  }

  bool valid(const LtiChainProblem& p) const noexcept {
    const int N = p.horizon;
    if (N <= 0 || N > N_cap || p.nw != nw || p.ny != ny || p.rows < 0 || p.rows > rows_cap) return false;
    const int nn = N * nw;
    if (p.Phi.rows() != ny || p.Phi.cols() != ny || p.Gamma.rows() != ny || p.Gamma.cols() != nw ||
        p.y0.size() != ny || p.h.size() != nn || p.f.size() != nn || p.wl.size() != nn || p.wu.size() != nn)
      return false;
    if (p.C.rows() < p.rows || p.C.cols() != ny || p.l.size() < p.rows || p.u.size() < p.rows ||
        p.stage.size() < p.rows)
      return false;
    if (!p.Phi.allFinite() || !p.Gamma.allFinite() || !p.y0.allFinite() || !p.f.allFinite()) return false;
    // Vectorised checks; a comparison with NaN is false, so l ≤ u and wl ≤ wu also reject NaN bounds.
    if (!p.h.allFinite() || !(p.h.array() > 0.0).all() || !(p.wl.array() <= p.wu.array()).all()) return false;
    const int m = p.rows;
    if (!p.C.topRows(m).allFinite() || !(p.l.head(m).array() <= p.u.head(m).array()).all()) return false;
    if (m > 0 && (p.stage.head(m).minCoeff() < 1 || p.stage.head(m).maxCoeff() > N)) return false;
    return true;
  }

  Status solve(const LtiChainProblem& p, WarmStart warm) noexcept {
    const std::int64_t t0 = monotonic_ns();
    if (!valid(p)) return fail(Status::invalid_input, t0);
    n = p.horizon * nw;
    rows = p.rows;
    core.set_sizes(n, rows + n);
    double* lo = core.lo();
    double* up = core.up();
    for (int i = 0; i < rows; ++i) {
      lo[i] = clamp_bound(p.l[i]);
      up[i] = clamp_bound(p.u[i]);
    }
    for (int k = 0; k < n; ++k) {
      lo[rows + k] = clamp_bound(p.wl[k]);
      up[rows + k] = clamp_bound(p.wu[k]);
    }
    const bool keep = warm == WarmStart::keep;
    if (fixed)
      fixed->setup(p, keep, settings.chain_axis_kernels);
    else
      dynamic->setup(p, keep, settings.chain_axis_kernels);
    const Status s = core.run(*oracle, settings, warm);
    const double* xs = core.x();
    const double* ys = core.y();
    const double* ray = core.farkas();
    for (int k = 0; k < n; ++k) {
      x[k] = xs[k];
      y_b[k] = ys[rows + k];
      f_b[k] = ray[rows + k];
    }
    for (int i = 0; i < rows; ++i) {
      y[i] = ys[i];
      f_y[i] = ray[i];
    }
    info.status = s;
    info.iterations = core.iterations();
    info.active_constraints = core.working_set_size();
    info.axis_kernels = fixed != nullptr && fixed->axes();
    double obj = 0.0;
    for (int k = 0; k < n; ++k) obj += x[k] * (0.5 * p.h[k] * x[k] + p.f[k]);
    info.objective = obj;
    info.solve_us = 1e-3 * static_cast<double>(monotonic_ns() - t0);
    return s;
  }
};

LtiChainSolver::LtiChainSolver(int horizon_capacity, int nw, int ny, int rows_capacity,
                               const Settings& settings) {
  require(horizon_capacity > 0, "horizon_capacity", "must be positive", horizon_capacity);
  require(nw > 0, "nw", "must be positive", nw);
  require(ny > 0, "ny", "must be positive", ny);
  require(rows_capacity >= 0, "rows_capacity", "must be >= 0", rows_capacity);
  settings.validate();
  impl_ = std::make_unique<Impl>(horizon_capacity, nw, ny, rows_capacity, settings);
}
LtiChainSolver::~LtiChainSolver() = default;
LtiChainSolver::LtiChainSolver(LtiChainSolver&&) noexcept = default;
LtiChainSolver& LtiChainSolver::operator=(LtiChainSolver&&) noexcept = default;

Status LtiChainSolver::solve(const LtiChainProblem& problem, WarmStart warm_start) noexcept {
  return impl_->solve(problem, warm_start);
}
Eigen::Ref<const VecX> LtiChainSolver::x() const noexcept { return impl_->x.head(impl_->n); }
Eigen::Ref<const VecX> LtiChainSolver::y() const noexcept { return impl_->y.head(impl_->rows); }
Eigen::Ref<const VecX> LtiChainSolver::y_bounds() const noexcept { return impl_->y_b.head(impl_->n); }
Eigen::Ref<const VecX> LtiChainSolver::farkas_y() const noexcept { return impl_->f_y.head(impl_->rows); }
Eigen::Ref<const VecX> LtiChainSolver::farkas_y_bounds() const noexcept { return impl_->f_b.head(impl_->n); }
const Info& LtiChainSolver::info() const noexcept { return impl_->info; }
const Settings& LtiChainSolver::settings() const noexcept { return impl_->settings; }
void LtiChainSolver::set_settings(const Settings& settings) {
  settings.validate();
  impl_->settings = settings;
}

}  // namespace safeteleop::qp
