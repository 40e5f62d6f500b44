#pragma once
// Private core of the qp/ solvers: a dual active-set method (Goldfarb–Idnani family, in the form of
// DAQP: primal active set applied to the dual) on an abstract row oracle.
//
// Rows r = 0..R-1 with lo_r ≤ a_rᵀx (+ offset) ≤ up_r; lo_r = up_r are equalities (free multiplier).
// The working set W holds oriented rows s_i a_{W_i}ᵀ x ≤ b_i (s = +1 upper side, −1 lower side) with
// multipliers λ_i ≥ 0 (free for equalities); M_WW = [s_i s_j a_iᵀ H⁻¹ a_j] = L D Lᵀ (unit lower L).

#include <cstdint>

#include <Eigen/Core>

#include "safeteleop/core/types.hpp"
#include "safeteleop/qp/settings.hpp"

namespace safeteleop::qp::detail {

/// Products with the constraint matrix; implemented densely or by chain simulation.
class RowOracle {
 public:
  virtual ~RowOracle() = default;
  /// x_u = −H⁻¹ f (n entries).
  virtual void unconstrained(double* x_u) noexcept = 0;
  /// v_r = value of row r at x, for all rows.
  virtual void values(const double* x, double* v) noexcept = 0;
  /// Euclidean norm of row r (coefficients on x); may be cached by the oracle.
  virtual double row_norm(int r) noexcept = 0;
  /// out_i = a_{W_i}ᵀ H⁻¹ a_r for i < w; *m_rr = a_rᵀ H⁻¹ a_r.
  virtual void m_column(int r, const int* W, int w, double* out, double* m_rr) noexcept = 0;
  /// g = Σ_i coef_i a_{W_i} (n entries).
  virtual void adjoint(const int* W, const double* coef, int w, double* g) noexcept = 0;
  /// x = x_u − H⁻¹ Σ_i coef_i a_{W_i}.
  virtual void primal(const double* x_u, const int* W, const double* coef, int w, double* x) noexcept = 0;
  /// True if row r and H are exactly those of the previous solve (its entries of M are unchanged).
  virtual bool row_unchanged(int /*r*/) noexcept { return false; }
  /// max_i H_ii (scale of H), used to detect a diverging dual.
  virtual double gradient_scale() noexcept = 0;
};

class DualActiveSet {
 public:
  /// Capacities: n variables, R rows. Allocates.
  DualActiveSet(int n_capacity, int rows_capacity);

  /// Sizes of the next solve and its row bounds (lo, up of length rows). No allocation.
  void set_sizes(int n, int rows) noexcept;
  double* lo() noexcept { return lo_.data(); }
  double* up() noexcept { return up_.data(); }

  /// Runs the method. `keep_factorisation`: reuse W, L, D, λ (matrices unchanged); otherwise if
  /// `keep_working_set` the previous W is re-added (dependent rows dropped); else cold.
  Status run(RowOracle& oracle, const Settings& settings, WarmStart warm) noexcept;

  int iterations() const noexcept { return iterations_; }
  int working_set_size() const noexcept { return w_; }
  const double* x() const noexcept { return x_.data(); }
  /// User-convention multiplier of every row (σ λ), length rows.
  const double* y() const noexcept { return y_.data(); }
  /// Farkas ray per row (user convention), valid after Status::infeasible.
  const double* farkas() const noexcept { return ray_.data(); }
  const double* values() const noexcept { return val_.data(); }

 private:
  bool is_free(int r) const noexcept { return lo_[r] == up_[r]; }
  /// One solve with these settings (run() adds the retry of Settings::unverified_retry_singular_factor).
  Status run_once(RowOracle& oracle, const Settings& settings, WarmStart warm) noexcept;
  double slack_at_xu(int i) const noexcept;  // b_i − s_i a_iᵀ x_u for W position i
  void solve_kkt() noexcept;                 // λ* = −M_WW⁻¹ d_W
  bool try_append(int r, int8_t side, double lambda, double sing_tol) noexcept;
  void remove(int k) noexcept;
  void compute_primal(RowOracle& oracle) noexcept;
  void fill_multipliers() noexcept;
  void rebuild(RowOracle& oracle, const Settings& settings, bool keep_lambda) noexcept;
  void repair_ray(RowOracle& oracle) noexcept;
  /// True if ray_ passes the Farkas test (residual ≤ 1e-9, support < −1e-8, both relative).
  bool certify_ray(RowOracle& oracle) noexcept;
  /// Dual divergence test: lam_max (|λ|·‖a‖) beyond floor · max(1, distance scale of x_u to the rows).
  bool diverged(RowOracle& oracle, double lam_max, double floor) noexcept;
  /// ray_ = normalised multipliers (with `add` at lambda_add if add ≥ 0), repaired; true if certified,
  /// else ray_ is cleared.
  bool multipliers_certify(RowOracle& oracle, int add, double lambda_add) noexcept;
  /// multipliers_certify once |λ| is beyond floor and ten times the previous attempt.
  bool early_certificate(RowOracle& oracle, double lam_max, double floor, int add,
                         double lambda_add) noexcept;
  /// Repairs and certifies ray_; else tries the normalised multipliers (with `add` at λ = lambda_add
  /// when add ≥ 0); infeasible_unverified when neither is a certificate.
  Status finish_infeasible(RowOracle& oracle, int add, double lambda_add) noexcept;

  int n_cap_, r_cap_;
  int n_ = 0, rows_ = 0;
  int prev_n_ = -1, prev_rows_ = -1;
  int w_ = 0;
  int iterations_ = 0;
  VecX lo_, up_, xu_, x_, val_u_, val_, raw_, off_, x0_, y_, ray_, coef_;
  Eigen::VectorXi W_;                                   // rows of the working set
  Eigen::Matrix<std::int8_t, Eigen::Dynamic, 1> side_;  // ±1 per working-set position
  Eigen::VectorXi pos_;                                 // position of row r in W, or −1
  VecX lambda_, lambda_star_, p_, mcol_, rhs_, z_, g_;
  Eigen::VectorXi tmp_rows_;
  Eigen::Matrix<std::int8_t, Eigen::Dynamic, 1> tmp_side_;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> L_;  // unit lower
  VecX D_;
  Eigen::VectorXi batch_;  // violated variable bounds of this iteration (−1 − r: lower side)
  Eigen::Matrix<std::uint8_t, Eigen::Dynamic, 1> extra_;  // 1: row added with the batch, not yet confirmed
  int batch_size_ = 0;
  std::int8_t add_side_ = 1;
  bool last_infeasible_ = false;
  double next_certify_ = 0.0;  // |λ| beyond which early_certificate tries again  // the previous solve ended
                               // infeasible(_unverified): its λ diverged  // side of the entering row of a
                               // null direction (finish_infeasible)
  double divergence_ = 0.0;
};

}  // namespace safeteleop::qp::detail
