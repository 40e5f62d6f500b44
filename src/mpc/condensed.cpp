#include "safeteleop/mpc/condensed.hpp"

#include <cmath>

#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/core/error.hpp"

namespace safeteleop::mpc {

void CondensedQpCapacity::validate() const {
  require(horizon > 0, "capacity.horizon", "must be positive", horizon);
  require(horizon <= 100000, "capacity.horizon", "must be at most 100000", horizon);
  require(max_halfspaces_per_step >= 0, "capacity.max_halfspaces_per_step", "must be non-negative",
          max_halfspaces_per_step);
  require(max_halfspaces_per_step <= 10000, "capacity.max_halfspaces_per_step", "must be at most 10000",
          max_halfspaces_per_step);
}

const char* to_string(CondensedStatus status) noexcept {
  switch (status) {
    case CondensedStatus::ok:
      return "ok";
    case CondensedStatus::invalid_input:
      return "invalid_input";
    case CondensedStatus::empty_velocity_box:
      return "empty_velocity_box";
  }
  return "unknown";
}

void CondensedQpData::set_falling_weights(double first, double last) noexcept {
  const auto N = weights.cols();
  for (Eigen::Index k = 0; k < N; ++k) {
    const double s = N > 1 ? static_cast<double>(k) / static_cast<double>(N - 1) : 0.0;
    weights.col(k).setConstant(first + (last - first) * s);  // (7.4)
  }
}

CondensedDoubleIntegratorQp::CondensedDoubleIntegratorQp(const CondensedQpCapacity& capacity)
    : capacity_(capacity) {
  capacity_.validate();
  const int N = capacity_.horizon;
  const int M = capacity_.max_halfspaces_per_step;
  data_.u_operator.setZero(3, N);
  data_.weights.setOnes(3, N);
  data_.velocity_margin.setZero(3, N);
  data_.halfspace_A.setZero(static_cast<Eigen::Index>(N) * M, 3);
  data_.halfspace_b.setZero(static_cast<Eigen::Index>(N) * M);
  data_.halfspace_count.setZero(N);

  const int rows = N * (3 + M);
  chain_.horizon = N;
  chain_.nw = 3;
  chain_.ny = 6;
  chain_.Phi = DoubleIntegrator::A_d(data_.Ts);
  chain_.Gamma = DoubleIntegrator::B_d(data_.Ts);
  chain_.y0 = VecX::Zero(6);
  chain_.h = VecX::Ones(3 * N);
  chain_.f = VecX::Zero(3 * N);
  chain_.wl = VecX::Constant(3 * N, -qp::kInfinity);
  chain_.wu = VecX::Constant(3 * N, qp::kInfinity);
  chain_.rows = 0;
  chain_.C = MatX::Zero(rows, 6);
  chain_.l = VecX::Zero(rows);
  chain_.u = VecX::Zero(rows);
  chain_.stage = Eigen::VectorXi::Ones(rows);
  row_scale_ = VecX::Ones(rows);
  row_kind_ = Eigen::VectorXi::Zero(rows);
  row_index_ = Eigen::VectorXi::Zero(rows);
}

namespace {
bool not_nan_ordered(const Vec3& lo, const Vec3& hi) noexcept {
  for (int i = 0; i < 3; ++i) {
    if (std::isnan(lo(i)) || std::isnan(hi(i)) || lo(i) > hi(i)) return false;
  }
  return true;
}
double clamp_infinite(double value) noexcept {
  if (value >= qp::kInfinity) return qp::kInfinity;
  if (value <= -qp::kInfinity) return -qp::kInfinity;
  return value;
}
}  // namespace

CondensedStatus CondensedDoubleIntegratorQp::build() noexcept {
  const int N = capacity_.horizon;
  const int M = capacity_.max_halfspaces_per_step;
  const CondensedQpData& d = data_;
  // ---- validation (nothing is written before it passes) ----
  if (!(std::isfinite(d.Ts) && d.Ts > 0.0) || !d.x0.allFinite() || !d.u_operator.allFinite() ||
      !d.weights.allFinite() || (d.weights.array() <= 0.0).any() || !d.input_lower.allFinite() ||
      !d.input_upper.allFinite() || !not_nan_ordered(d.input_lower, d.input_upper) ||
      !not_nan_ordered(d.velocity_lower, d.velocity_upper) || !d.velocity_margin.allFinite() ||
      (d.velocity_margin.array() < 0.0).any() ||
      (d.first_input_box && (!d.first_input_lower.allFinite() || !d.first_input_upper.allFinite() ||
                             !not_nan_ordered(d.first_input_lower, d.first_input_upper)))) {
    return CondensedStatus::invalid_input;
  }
  for (int k = 0; k < N; ++k) {
    if (d.terminal_zero_velocity && k == N - 1) break;  // the terminal row replaces the box at N
    for (int i = 0; i < 3; ++i) {
      if (d.velocity_lower(i) + d.velocity_margin(i, k) > d.velocity_upper(i) - d.velocity_margin(i, k))
        return CondensedStatus::empty_velocity_box;
    }
  }
  if (d.terminal_zero_velocity) {
    for (int i = 0; i < 3; ++i) {
      if (d.velocity_lower(i) > 0.0 || d.velocity_upper(i) < 0.0) return CondensedStatus::invalid_input;
    }
  }
  for (int k = 0; k < N; ++k) {
    const int count = d.halfspace_count(k);
    if (count < 0 || count > M) return CondensedStatus::invalid_input;
    for (int j = 0; j < count; ++j) {
      const Eigen::Index r = static_cast<Eigen::Index>(k) * M + j;
      if (!d.halfspace_A.row(r).allFinite() || !std::isfinite(d.halfspace_b(r)) ||
          d.halfspace_A.row(r).squaredNorm() == 0.0) {
        return CondensedStatus::invalid_input;
      }
    }
  }

  // ---- chain data ----
  const double Ts = d.Ts;
  chain_.Phi = DoubleIntegrator::A_d(Ts);  // (3.28)
  chain_.Gamma = DoubleIntegrator::B_d(Ts);
  chain_.y0 = d.x0;
  for (int k = 0; k < N; ++k) {
    for (int i = 0; i < 3; ++i) {
      const int idx = 3 * k + i;
      const double r = d.weights(i, k);
      chain_.h(idx) = 2.0 * r;                        // (4.25a): H = 2R
      chain_.f(idx) = -2.0 * r * d.u_operator(i, k);  //          f = −2R u_h
      const bool first = d.first_input_box && k == 0;
      chain_.wl(idx) = first ? d.first_input_lower(i) : d.input_lower(i);  // (4.26)-(4.27)
      chain_.wu(idx) = first ? d.first_input_upper(i) : d.input_upper(i);
    }
  }
  int row = 0;
  for (int k = 1; k <= N; ++k) {
    const double kd = static_cast<double>(k);
    const double velocity_scale = Ts * std::sqrt(kd);
    const double position_scale = Ts * Ts * std::sqrt(kd * (4.0 * kd * kd - 1.0) / 12.0);
    const bool terminal = d.terminal_zero_velocity && k == N;
    for (int i = 0; i < 3; ++i) {  // (4.28), or (7.3c) at k = N
      chain_.C.row(row).setZero();
      chain_.C(row, 3 + i) = 1.0 / velocity_scale;
      if (terminal) {
        chain_.l(row) = 0.0;
        chain_.u(row) = 0.0;
      } else {
        const double m = d.velocity_margin(i, k - 1);  // (6.44) per step
        const double lo = clamp_infinite(d.velocity_lower(i) + m);
        const double hi = clamp_infinite(d.velocity_upper(i) - m);
        chain_.l(row) = lo <= -qp::kInfinity ? -qp::kInfinity : lo / velocity_scale;
        chain_.u(row) = hi >= qp::kInfinity ? qp::kInfinity : hi / velocity_scale;
      }
      chain_.stage(row) = k;
      row_scale_(row) = velocity_scale;
      row_kind_(row) = static_cast<int>(terminal ? RowKind::terminal_velocity : RowKind::velocity);
      row_index_(row) = i;
      ++row;
    }
    const int count = d.halfspace_count(k - 1);
    for (int j = 0; j < count; ++j) {  // (5.16d)
      const Eigen::Index r = static_cast<Eigen::Index>(k - 1) * M + j;
      const double scale = d.halfspace_A.row(r).norm() * position_scale;
      chain_.C.row(row).head<3>() = d.halfspace_A.row(r) / scale;
      chain_.C.row(row).tail<3>().setZero();
      chain_.l(row) = -qp::kInfinity;
      chain_.u(row) = d.halfspace_b(r) / scale;
      chain_.stage(row) = k;
      row_scale_(row) = scale;
      row_kind_(row) = static_cast<int>(RowKind::halfspace);
      row_index_(row) = j;
      ++row;
    }
  }
  chain_.rows = row;
  return CondensedStatus::ok;
}

void CondensedDoubleIntegratorQp::to_dense(qp::DenseProblem& out) const {
  const int N = chain_.horizon;
  const int n = 3 * N;
  const int m = chain_.rows;
  // Responses to unit inputs: input at step s affects y[k] through Φ^{k−1−s} Γ (time invariance).
  Eigen::Matrix<double, 6, Eigen::Dynamic> impulse(6, n);
  Mat6 Phi = chain_.Phi;
  Mat63 response = chain_.Gamma;
  for (int t = 0; t < N; ++t) {
    impulse.middleCols<3>(3 * t) = response;
    response = Phi * response;
  }
  out.H.setZero(n, n);
  out.H.diagonal() = chain_.h;
  out.f = chain_.f;
  out.A_eq.resize(0, n);
  out.b_eq.resize(0);
  out.A.setZero(m, n);
  out.l.resize(m);
  out.u.resize(m);
  out.lb = chain_.wl;
  out.ub = chain_.wu;
  // Free response y_free[k] = Φ^k y0.
  Vec6 y_free = chain_.y0;
  int stage = 0;
  for (int i = 0; i < m; ++i) {
    const int k = chain_.stage(i);
    while (stage < k) {
      y_free = Phi * y_free;
      ++stage;
    }
    const Eigen::Matrix<double, 1, 6> c = chain_.C.row(i);
    for (int s = 0; s < k; ++s) out.A.block<1, 3>(i, 3 * s) = c * impulse.middleCols<3>(3 * (k - 1 - s));
    const double offset = c.dot(y_free);
    out.l(i) = chain_.l(i) <= -qp::kInfinity ? -qp::kInfinity : chain_.l(i) - offset;
    out.u(i) = chain_.u(i) >= qp::kInfinity ? qp::kInfinity : chain_.u(i) - offset;
  }
}

}  // namespace safeteleop::mpc
