#include "dual_active_set.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "safeteleop/core/clock.hpp"
#include "safeteleop/qp/problem.hpp"

namespace safeteleop::qp::detail {

DualActiveSet::DualActiveSet(int n_capacity, int rows_capacity)
    : n_cap_(n_capacity),
      r_cap_(rows_capacity),
      lo_(VecX::Zero(rows_capacity)),
      up_(VecX::Zero(rows_capacity)),
      xu_(VecX::Zero(n_capacity)),
      x_(VecX::Zero(n_capacity)),
      val_u_(VecX::Zero(rows_capacity)),
      val_(VecX::Zero(rows_capacity)),
      raw_(VecX::Zero(rows_capacity)),
      off_(VecX::Zero(rows_capacity)),
      x0_(VecX::Zero(n_capacity)),
      y_(VecX::Zero(rows_capacity)),
      ray_(VecX::Zero(rows_capacity)),
      coef_(VecX::Zero(n_capacity + 1)),
      W_(Eigen::VectorXi::Zero(n_capacity + 1)),
      side_(Eigen::Matrix<std::int8_t, Eigen::Dynamic, 1>::Zero(n_capacity + 1)),
      pos_(Eigen::VectorXi::Constant(rows_capacity, -1)),
      lambda_(VecX::Zero(n_capacity + 1)),
      lambda_star_(VecX::Zero(n_capacity + 1)),
      p_(VecX::Zero(n_capacity + 1)),
      mcol_(VecX::Zero(n_capacity + 1)),
      rhs_(VecX::Zero(n_capacity + 1)),
      z_(VecX::Zero(n_capacity + 1)),
      g_(VecX::Zero(n_capacity)),
      tmp_rows_(Eigen::VectorXi::Zero(n_capacity + 1)),
      tmp_side_(Eigen::Matrix<std::int8_t, Eigen::Dynamic, 1>::Zero(n_capacity + 1)),
      L_(Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>::Zero(n_capacity + 1,
                                                                                      n_capacity + 1)),
      D_(VecX::Zero(n_capacity + 1)),
      batch_(Eigen::VectorXi::Zero(n_capacity)),
      extra_(Eigen::Matrix<std::uint8_t, Eigen::Dynamic, 1>::Zero(rows_capacity)) {}

void DualActiveSet::set_sizes(int n, int rows) noexcept {
  n_ = n;
  rows_ = rows;
}

double DualActiveSet::slack_at_xu(int i) const noexcept {
  const int r = W_[i];
  return side_[i] > 0 ? up_[r] - val_u_[r] : val_u_[r] - lo_[r];
}

void DualActiveSet::solve_kkt() noexcept {
  // L D Lᵀ λ* = −d_W with d_i = b_i − s_i a_iᵀ x_u (slack of the oriented row at x_u).
  for (int i = 0; i < w_; ++i) {
    double s = -slack_at_xu(i);
    const double* Li = L_.row(i).data();
    for (int j = 0; j < i; ++j) s -= Li[j] * z_[j];
    z_[i] = s;
  }
  for (int i = 0; i < w_; ++i) z_[i] /= D_[i];
  for (int i = w_ - 1; i >= 0; --i) {
    double s = z_[i];
    for (int j = i + 1; j < w_; ++j) s -= L_(j, i) * lambda_star_[j];
    lambda_star_[i] = s;
  }
}

bool DualActiveSet::try_append(int r, int8_t side, double lambda, double sing_tol) noexcept {
  // mcol_ holds s_i s_r a_iᵀH⁻¹a_r for the current W and rhs_[0] = M_rr on entry.
  const double m_rr = rhs_[0];
  double* Lw = L_.row(w_).data();
  for (int i = 0; i < w_; ++i) {
    double s = mcol_[i];
    const double* Li = L_.row(i).data();
    for (int j = 0; j < i; ++j) s -= Li[j] * z_[j];
    z_[i] = s;  // z = L⁻¹ m
  }
  double d_new = m_rr;
  for (int i = 0; i < w_; ++i) {
    Lw[i] = z_[i] / D_[i];
    d_new -= z_[i] * Lw[i];
  }
  // With n rows already in W any further row is dependent, whatever round-off says.
  if (w_ >= n_ || !(d_new > sing_tol * m_rr) || !(m_rr > 0.0)) {
    // Dependent: null direction p_W = −L⁻ᵀ l, p_r = 1 (M_{W∪r} p = 0).
    for (int i = w_ - 1; i >= 0; --i) {
      double s = -Lw[i];
      for (int j = i + 1; j < w_; ++j) s -= L_(j, i) * p_[j];
      p_[i] = s;
    }
    return false;
  }
  D_[w_] = d_new;
  W_[w_] = r;
  side_[w_] = side;
  lambda_[w_] = lambda;
  pos_[r] = w_;
  ++w_;
  return true;
}

void DualActiveSet::remove(int k) noexcept {
  // Delete row/column k of L D Lᵀ: the trailing factor gets the rank-one term D_k v vᵀ,
  // v = L(k+1:, k) (Gill–Golub–Murray–Saunders update, stable for positive D).
  double alpha = D_[k];
  for (int j = k + 1; j < w_; ++j) z_[j] = L_(j, k);
  for (int j = k + 1; j < w_; ++j) {
    const double pj = z_[j];
    const double d_old = D_[j];
    const double d_new = d_old + alpha * pj * pj;
    const double beta = pj * alpha / d_new;
    alpha = alpha * d_old / d_new;
    D_[j] = d_new;
    for (int i = j + 1; i < w_; ++i) {
      z_[i] -= pj * L_(i, j);
      L_(i, j) += beta * z_[i];
    }
  }
  // Shift rows/columns after k.
  for (int i = k + 1; i < w_; ++i) {
    double* dst = L_.row(i - 1).data();
    const double* src = L_.row(i).data();
    for (int j = 0; j < k; ++j) dst[j] = src[j];
    for (int j = k + 1; j < i; ++j) dst[j - 1] = src[j];
    D_[i - 1] = D_[i];
    W_[i - 1] = W_[i];
    side_[i - 1] = side_[i];
    lambda_[i - 1] = lambda_[i];
    lambda_star_[i - 1] = lambda_star_[i];
    mcol_[i - 1] = mcol_[i];
    p_[i - 1] = p_[i];
    pos_[W_[i - 1]] = i - 1;
  }
  --w_;
}

void DualActiveSet::compute_primal(RowOracle& oracle) noexcept {
  if (w_ == 0) {  // x = x_u, whose row values are already known (the first iteration of a cold solve)
    for (int k = 0; k < n_; ++k) x_[k] = xu_[k];
    for (int r = 0; r < rows_; ++r) val_[r] = val_u_[r];
    return;
  }
  for (int i = 0; i < w_; ++i) coef_[i] = side_[i] * lambda_[i];
  oracle.primal(xu_.data(), W_.data(), coef_.data(), w_, x_.data());
  oracle.values(x_.data(), val_.data());
}

void DualActiveSet::fill_multipliers() noexcept {
  for (int r = 0; r < rows_; ++r) y_[r] = 0.0;
  for (int i = 0; i < w_; ++i) y_[W_[i]] = side_[i] * lambda_[i];
}

void DualActiveSet::repair_ray(RowOracle& oracle) noexcept {
  // The ray of a nearly dependent row is exact only to about √singular_tolerance (its residual
  // Σ ray_r a_r is H^{1/2} times the null vector of a matrix whose last pivot is tiny, not zero). The
  // variable bounds are the last n rows: fold the residual into their multipliers where the bound
  // on the side of the new sign is finite, which makes the ray exact up to round-off. The support
  // changes by at most ‖residual‖·max|bound|, which the caller's check sees (farkas_check).
  int w = 0;
  for (int r = 0; r < rows_; ++r)
    if (ray_[r] != 0.0 && w <= n_) {
      tmp_rows_[w] = r;
      coef_[w] = ray_[r];
      ++w;
    }
  oracle.adjoint(tmp_rows_.data(), coef_.data(), w, g_.data());
  const int b0 = rows_ - n_;
  for (int k = 0; k < n_; ++k) {
    const int r = b0 + k;
    const double v = ray_[r] - g_[k];
    const double needed = v > 0.0 ? up_[r] : lo_[r];
    if (v == 0.0 || std::abs(needed) < kInfinity) ray_[r] = v;
  }
}

bool DualActiveSet::certify_ray(RowOracle& oracle) noexcept {
  // The test of farkas_check (kkt.hpp) on the solver's own data: Σ ray_r a_r = 0 to 1e-9 relative and
  // support Σ ray_r (b_r − a_r(0)) < −1e-8 relative, b_r the bound on the side of ray_r's sign and
  // a_r(0) the row's value at x = 0 (the chain's free response). Row norms are maximised over the
  // rows of the ray only (farkas_check takes all rows), so this test is the stricter one.
  const int b0 = rows_ - n_;  // variable bounds (unit rows) are the last n rows
  // Entries of round-off size (1e-30 after a ratio step) on a side whose bound is infinite are dropped;
  // the residual below is computed without them.
  double y_inf = 0.0;
  for (int r = 0; r < rows_; ++r) y_inf = std::max(y_inf, std::abs(ray_[r]));
  for (int r = 0; r < rows_; ++r) {
    const double y = ray_[r];
    if (y != 0.0 && std::abs(y) <= 1e-14 * y_inf && !(std::abs(y > 0.0 ? up_[r] : lo_[r]) < kInfinity))
      ray_[r] = 0.0;
  }
  int w = 0;
  y_inf = 0.0;
  double max_norm = 1.0;
  for (int r = 0; r < b0; ++r) {
    if (ray_[r] == 0.0) continue;
    if (w > n_) return false;  // cannot happen: the ray lives on W and the entering row
    tmp_rows_[w] = r;
    coef_[w] = ray_[r];
    ++w;
    y_inf = std::max(y_inf, std::abs(ray_[r]));
    max_norm = std::max(max_norm, oracle.row_norm(r));
  }
  oracle.adjoint(tmp_rows_.data(), coef_.data(), w, g_.data());
  double g_inf = 0.0;
  for (int k = 0; k < n_; ++k) {
    y_inf = std::max(y_inf, std::abs(ray_[b0 + k]));
    g_inf = std::max(g_inf, std::abs(g_[k] + ray_[b0 + k]));
  }
  if (!(y_inf > 0.0) || !(g_inf / (y_inf * max_norm) <= 1e-9)) return false;
  for (int k = 0; k < n_; ++k) x0_[k] = 0.0;
  oracle.values(x0_.data(), off_.data());
  double support = 0.0, max_bound = 1.0;
  for (int r = 0; r < rows_; ++r) {
    const double y = ray_[r];
    if (y == 0.0) continue;
    const double b = y > 0.0 ? up_[r] : lo_[r];
    if (!(std::abs(b) < kInfinity)) return false;  // support +∞
    const double shifted = b - off_[r];
    support += y * shifted;
    max_bound = std::max(max_bound, std::abs(shifted));
  }
  return support / (y_inf * max_bound) < -1e-8;
}

bool DualActiveSet::diverged(RowOracle& oracle, double lam_max, double floor) noexcept {
  if (!(lam_max > floor)) return false;
  if (divergence_ < 0.0) {
    double g = 1.0;
    for (int r = 0; r < rows_; ++r) {
      const double b = std::max(std::abs(lo_[r]) < kInfinity ? std::abs(lo_[r] - val_u_[r]) : 0.0,
                                std::abs(up_[r]) < kInfinity ? std::abs(up_[r] - val_u_[r]) : 0.0);
      const double nr = oracle.row_norm(r);
      if (nr > 0.0) g = std::max(g, b / nr);
    }
    divergence_ = floor * g;
  }
  return lam_max > divergence_;
}

bool DualActiveSet::multipliers_certify(RowOracle& oracle, int add, double lambda_add) noexcept {
  double scale = add >= 0 ? std::abs(lambda_add) * oracle.row_norm(add) : 0.0;
  for (int i = 0; i < w_; ++i) scale = std::max(scale, std::abs(lambda_[i]) * oracle.row_norm(W_[i]));
  for (int r = 0; r < rows_; ++r) ray_[r] = 0.0;
  if (!(scale > 0.0)) return false;
  for (int i = 0; i < w_; ++i) ray_[W_[i]] = side_[i] * lambda_[i] / scale;
  if (add >= 0) ray_[add] = add_side_ * lambda_add / scale;  // add is not in W
  repair_ray(oracle);
  if (certify_ray(oracle)) return true;
  for (int r = 0; r < rows_; ++r) ray_[r] = 0.0;
  return false;
}

bool DualActiveSet::early_certificate(RowOracle& oracle, double lam_max, double floor, int add,
                                      double lambda_add) noexcept {
  // Beyond the floor, before the full divergence threshold: the dual of an infeasible problem grows
  // geometrically here and x = x_u − H⁻¹Aᵀλ loses absolute precision like 1e-16·|λ| (at |λ| ~ 1e16 the
  // scan picks rows whose "violation" is round-off). Try the normalised multipliers as a certificate
  // each time |λ| has grown tenfold; a verified one proves infeasibility whenever it is found.
  if (!(lam_max > floor) || !(lam_max > next_certify_)) return false;
  next_certify_ = 10.0 * lam_max;
  return multipliers_certify(oracle, add, lambda_add);
}

Status DualActiveSet::finish_infeasible(RowOracle& oracle, int add, double lambda_add) noexcept {
  // ray_ holds the candidate ray (a null direction, or the normalised multipliers of a diverging dual).
  last_infeasible_ = true;
  repair_ray(oracle);
  if (certify_ray(oracle)) {
    fill_multipliers();
    return Status::infeasible;
  }
  // Second candidate: the normalised multipliers. A dual diverging along a ray makes them an
  // approximate ray, also when the iterate has lost the precision to make the null direction one
  // (multipliers of 1e17 and more: x = x_u − H⁻¹Aᵀλ then has absolute errors of order 1e17·1e-16 and
  // the "violated" row that started the null direction is an artefact).
  if (add >= 0 && multipliers_certify(oracle, add, lambda_add)) {
    fill_multipliers();
    return Status::infeasible;
  }
  fill_multipliers();
  return Status::infeasible_unverified;
}

void DualActiveSet::rebuild(RowOracle& oracle, const Settings& settings, bool keep_lambda) noexcept {
  // Rows whose entries of M are unchanged (oracle.row_unchanged) keep their part of L D Lᵀ and their
  // multiplier: the changed ones are removed (GGMS downdates, O(w²) each) and re-added one at a time
  // after them; dependent rows are dropped. With every row changed this is a full refactorisation.
  int old_w = 0;
  for (int i = w_ - 1; i >= 0; --i) {
    const int r = W_[i];
    if (r < rows_ && oracle.row_unchanged(r)) continue;
    tmp_rows_[old_w] = r;
    tmp_side_[old_w] = side_[i];
    coef_[old_w] = lambda_[i];
    ++old_w;
    remove(i);
    if (r < rows_) pos_[r] = -1;
  }
  std::reverse(tmp_rows_.data(), tmp_rows_.data() + old_w);  // re-add in the original order
  std::reverse(tmp_side_.data(), tmp_side_.data() + old_w);
  std::reverse(coef_.data(), coef_.data() + old_w);
  for (int i = 0; i < old_w; ++i) {
    const int r = tmp_rows_[i];
    const int8_t s = tmp_side_[i];
    if (r >= rows_) continue;
    oracle.m_column(r, W_.data(), w_, mcol_.data(), rhs_.data());
    for (int j = 0; j < w_; ++j) mcol_[j] *= side_[j] * s;
    (void)try_append(r, s, keep_lambda ? coef_[i] : 0.0, settings.singular_tolerance);
  }
}

Status DualActiveSet::run(RowOracle& oracle, const Settings& settings, WarmStart warm) noexcept {
  const std::int64_t t0 = settings.time_limit_us > 0.0 ? monotonic_ns() : 0;
  const Status first = run_once(oracle, settings, warm);
  if (first != Status::infeasible_unverified || !(settings.unverified_retry_singular_factor > 1.0))
    return first;
  // Neither candidate ray verified: the dual diverged through nearly dependent rows that the pivot test
  // accepted. Once more from cold, those rows counted as dependent
  // (Settings::unverified_retry_singular_factor).
  Settings retry = settings;
  retry.singular_tolerance *= settings.unverified_retry_singular_factor;
  if (settings.time_limit_us > 0.0) {
    retry.time_limit_us = settings.time_limit_us - 1e-3 * static_cast<double>(monotonic_ns() - t0);
    if (!(retry.time_limit_us > 0.0)) return first;
  }
  const int first_iterations = iterations_;
  const Status second = run_once(oracle, retry, WarmStart::cold);
  iterations_ += first_iterations;
  return second;
}

Status DualActiveSet::run_once(RowOracle& oracle, const Settings& settings, WarmStart warm) noexcept {
  const std::int64_t t0 = settings.time_limit_us > 0.0 ? monotonic_ns() : 0;
  const std::int64_t budget_ns = static_cast<std::int64_t>(settings.time_limit_us * 1e3);
  iterations_ = 0;
  for (int r = 0; r < rows_; ++r) ray_[r] = 0.0;

  const bool same_shape = (n_ == prev_n_ && rows_ == prev_rows_);
  prev_n_ = n_;
  prev_rows_ = rows_;
  oracle.unconstrained(xu_.data());
  oracle.values(xu_.data(), val_u_.data());
  // Multipliers beyond 1e14 · g · max Hᵢᵢ, g = max(1, max_r distance of x_u to row r's bounds), mean a
  // diverging dual, i.e. an infeasible primal. g ≥ 1, so the full threshold (which needs every row
  // norm) is only computed once |λ| exceeds the floor 1e14 · max Hᵢᵢ, almost never.
  const double divergence_floor = 1e14 * oracle.gradient_scale();
  divergence_ = -1.0;  // not computed yet
  next_certify_ = 0.0;

  if (!same_shape || warm == WarmStart::cold) {
    w_ = 0;
    for (int r = 0; r < rows_; ++r) pos_[r] = -1;
  } else if (warm == WarmStart::keep_working_set) {
    rebuild(oracle, settings, false);
  }
  // After an infeasible solve the multipliers are those of a diverged dual (1e17 and more): a warm
  // start keeps the working set and its factorisation but restarts the multipliers from 0.
  if (last_infeasible_)
    for (int i = 0; i < w_; ++i) lambda_[i] = 0.0;
  last_infeasible_ = false;
  // Drop working rows whose active side became infinite; non-free rows get λ ≥ 0.
  for (int i = w_ - 1; i >= 0; --i) {
    const int r = W_[i];
    const double b = side_[i] > 0 ? up_[r] : lo_[r];
    if (std::abs(b) >= kInfinity) {
      remove(i);
      pos_[r] = -1;
      continue;
    }
    if (!is_free(r) && !(lambda_[i] >= 0.0)) lambda_[i] = 0.0;
  }

  const double tol_p = settings.primal_tolerance;
  const bool batch_bounds = settings.batch_violated_bounds;
  const int first_bound = rows_ - n_;  // variable bounds are the last n rows (both oracles)
  for (int r = 0; r < rows_; ++r) extra_[r] = 0;
  batch_size_ = 0;
  for (;;) {
    if (iterations_ >= settings.max_iterations) {
      compute_primal(oracle);
      fill_multipliers();
      return Status::max_iterations;
    }
    if (budget_ns > 0 && monotonic_ns() - t0 > budget_ns) {
      compute_primal(oracle);
      fill_multipliers();
      return Status::time_limit;
    }
    solve_kkt();
    double scale = 1.0;
    for (int i = 0; i < w_; ++i) scale = std::max(scale, std::abs(lambda_star_[i]));
    const double neg_tol = settings.dual_tolerance * scale;
    int block = -1;
    double alpha = std::numeric_limits<double>::infinity();
    for (int i = 0; i < w_; ++i) {
      if (is_free(W_[i]) || lambda_star_[i] >= -neg_tol) continue;
      const double denom = lambda_[i] - lambda_star_[i];
      const double a = denom > 0.0 ? lambda_[i] / denom : 0.0;
      // Among equal ratios (a = 0 for rows of the batch, still at λ = 0) a batch row leaves first: then
      // the row that started the iteration stays, and the dual objective increases as with one row.
      if (a < alpha || (a == alpha && block >= 0 && extra_[W_[i]] != 0 && extra_[W_[block]] == 0)) {
        alpha = a;
        block = i;
      }
    }
    if (block >= 0) {
      // Step towards λ* until the first multiplier hits zero, drop that row.
      alpha = std::clamp(alpha, 0.0, 1.0);
      for (int i = 0; i < w_; ++i) {
        lambda_[i] += alpha * (lambda_star_[i] - lambda_[i]);
        if (!is_free(W_[i]) && lambda_[i] < 0.0) lambda_[i] = 0.0;
      }
      const int r = W_[block];
      remove(block);
      pos_[r] = -1;
      ++iterations_;
      continue;
    }
    for (int b = 0; b < batch_size_; ++b) extra_[batch_[b] >= 0 ? batch_[b] : -1 - batch_[b]] = 0;
    batch_size_ = 0;
    double lam_max = 0.0;
    for (int i = 0; i < w_; ++i) {
      lambda_[i] = lambda_star_[i];
      if (!is_free(W_[i]) && lambda_[i] < 0.0) lambda_[i] = 0.0;
      lam_max = std::max(lam_max, std::abs(lambda_[i]) * oracle.row_norm(W_[i]));
    }
    compute_primal(oracle);
    if (early_certificate(oracle, lam_max, divergence_floor, -1, 0.0)) {
      last_infeasible_ = true;
      fill_multipliers();
      return Status::infeasible;
    }
    if (diverged(oracle, lam_max, divergence_floor)) {
      // The dual iterate diverges (nearly dependent rows the pivot test accepted): the problem is
      // infeasible and the normalised multipliers are an approximate Farkas ray, Aᵀy = −(Hx+f)/‖λ‖.
      for (int i = 0; i < w_; ++i) ray_[W_[i]] = side_[i] * lambda_[i] / lam_max;
      return finish_infeasible(oracle, -1, 0.0);
    }

    // Most violated row (normalised) outside the working set.
    // First a branch-free (vectorised) pass for the raw violations, then the few positive ones.
    int add = -1;
    int8_t add_side = 1;
    double worst = tol_p;
    {
      const double* v = val_.data();
      const double* lo = lo_.data();
      const double* up = up_.data();
      double* raw = raw_.data();
      for (int r = 0; r < rows_; ++r) raw[r] = std::max(v[r] - up[r], lo[r] - v[r]);
    }
    for (int r = 0; r < rows_; ++r) {
      const double raw = raw_[r];
      if (!(raw > 0.0) || pos_[r] >= 0) continue;
      const double v = val_[r];
      const double over = v - up_[r];
      const double under = lo_[r] - v;
      const double norm = oracle.row_norm(r);
      const double viol = raw / (norm > 0.0 ? norm : 1.0);
      if (viol > worst) {
        worst = viol;
        add = r;
        add_side = over >= under ? int8_t{1} : int8_t{-1};
      }
      if (batch_bounds && r >= first_bound && viol > tol_p)
        batch_[batch_size_++] = over >= under ? r : -1 - r;
    }
    if (add < 0) {
      fill_multipliers();
      return Status::solved;
    }
    ++iterations_;
    oracle.m_column(add, W_.data(), w_, mcol_.data(), rhs_.data());
    for (int j = 0; j < w_; ++j) mcol_[j] *= side_[j] * add_side;
    double lambda_new = 0.0;
    while (!try_append(add, add_side, lambda_new, settings.singular_tolerance)) {
      // Linearly dependent row: move λ along the null direction p (x is unchanged, the dual
      // objective improves at rate equal to the violation) until a multiplier hits zero.
      int blk = -1;
      double a_min = std::numeric_limits<double>::infinity();
      for (int i = 0; i < w_; ++i) {
        if (is_free(W_[i]) || p_[i] >= 0.0) continue;
        const double a = lambda_[i] / -p_[i];
        if (a < a_min) {
          a_min = a;
          blk = i;
        }
      }
      if (blk < 0) {
        // No blocking row: the dual is unbounded, p is a Farkas ray (Aᵀ y = 0, bᵀ y < 0).
        for (int i = 0; i < w_; ++i) ray_[W_[i]] = side_[i] * p_[i];
        ray_[add] = add_side * 1.0;
        add_side_ = add_side;
        return finish_infeasible(oracle, add, lambda_new);
      }
      for (int i = 0; i < w_; ++i) {
        lambda_[i] += a_min * p_[i];
        if (!is_free(W_[i]) && lambda_[i] < 0.0) lambda_[i] = 0.0;  // round-off of the ratio
      }
      lambda_new += a_min;
      // The same divergence test as after a KKT solve: a dual that grows without bound along null
      // directions loses the precision of x (and of the next null direction) long before it stops.
      double lam_dep = lambda_new * oracle.row_norm(add);
      for (int i = 0; i < w_; ++i) lam_dep = std::max(lam_dep, std::abs(lambda_[i]) * oracle.row_norm(W_[i]));
      add_side_ = add_side;
      if (early_certificate(oracle, lam_dep, divergence_floor, add, lambda_new)) {
        last_infeasible_ = true;
        fill_multipliers();
        return Status::infeasible;
      }
      if (diverged(oracle, lam_dep, divergence_floor)) {
        for (int i = 0; i < w_; ++i) ray_[W_[i]] = side_[i] * lambda_[i] / lam_dep;
        ray_[add] = add_side * lambda_new / lam_dep;
        return finish_infeasible(oracle, -1, 0.0);
      }
      const int r = W_[blk];
      remove(blk);  // also removes entry blk of mcol_
      pos_[r] = -1;
      ++iterations_;
      if (iterations_ >= settings.max_iterations) {
        compute_primal(oracle);
        fill_multipliers();
        return Status::max_iterations;
      }
    }
    // When the added row is a variable bound, the other violated bounds join with λ = 0 (the dual
    // iterate is unchanged); dependent ones are skipped, the next scan sees them again if still violated.
    if (add < first_bound) batch_size_ = 0;
    for (int b = 0; b < batch_size_; ++b) {
      const int r = batch_[b] >= 0 ? batch_[b] : -1 - batch_[b];
      if (r == add || w_ >= n_ || iterations_ >= settings.max_iterations) continue;
      const int8_t s = batch_[b] >= 0 ? int8_t{1} : int8_t{-1};
      oracle.m_column(r, W_.data(), w_, mcol_.data(), rhs_.data());
      for (int j = 0; j < w_; ++j) mcol_[j] *= side_[j] * s;
      if (try_append(r, s, 0.0, settings.singular_tolerance)) {
        extra_[r] = 1;
        ++iterations_;
      }
    }
  }
}

}  // namespace safeteleop::qp::detail
