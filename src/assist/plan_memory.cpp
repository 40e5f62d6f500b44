#include "plan_memory.hpp"

#include <algorithm>

namespace safeteleop::assist::detail {

PlanMemory::PlanMemory(int N, int M) : N_(N), M_(M) {
  plan_.setZero(3, N);
  A_.setZero(static_cast<Eigen::Index>(N) * M, 3);
  b_.setZero(static_cast<Eigen::Index>(N) * M);
  count_.setZero(N);
}

void PlanMemory::save_region(const mpc::CondensedQpData& d) noexcept {
  A_ = d.halfspace_A;  // same sizes: no allocation
  b_ = d.halfspace_b;
  count_ = d.halfspace_count;
  region_valid_ = d.halfspace_count.sum() > 0;
  region_age_ = 0;
  u_lower_ = d.input_lower;
  u_upper_ = d.input_upper;
  v_lower_ = d.velocity_lower;
  v_upper_ = d.velocity_upper;
  terminal_ = d.terminal_zero_velocity;
}

void PlanMemory::shifted_plan(PlanInputs& out) const noexcept {
  for (int k = 0; k + 1 < N_; ++k) out.col(k) = plan_.col(k + 1);
  out.col(N_ - 1).setZero();
}

void PlanMemory::kept_positions(const Vec6& x0, double Ts, const Box3& acceleration,
                                std::span<Vec3> keep_p) const noexcept {
  Vec3 p = x0.head<3>(), v = x0.tail<3>();
  keep_p[0] = p;
  for (int k = 0; k < N_; ++k) {
    const Vec3 uk = plan_valid_ ? (k + 1 < N_ ? Vec3(plan_.col(k + 1)) : Vec3::Zero())
                                : braking_command(v, Ts, acceleration);
    p = p + Ts * v + 0.5 * Ts * Ts * uk;  // (3.28)
    v = v + Ts * uk;
    keep_p[static_cast<std::size_t>(k) + 1] = p;
  }
}

ConstraintsView PlanMemory::region() const noexcept {
  ConstraintsView c;
  c.A = &A_;
  c.b = &b_;
  c.count = &count_;
  c.u_lower = u_lower_;
  c.u_upper = u_upper_;
  c.v_lower = v_lower_;
  c.v_upper = v_upper_;
  c.terminal = terminal_;
  return c;
}

void PlanMemory::shift_region_into(mpc::CondensedQpData& d) const noexcept {
  for (int k = 1; k <= N_; ++k) {
    const int from = std::min(k + 1, N_);
    const int base = (k - 1) * M_, from_base = (from - 1) * M_;
    const int count = count_(from - 1);
    for (int j = 0; j < count; ++j) {
      d.halfspace_A.row(base + j) = A_.row(from_base + j);
      d.halfspace_b(base + j) = b_(from_base + j);
    }
    d.halfspace_count(k - 1) = count;
  }
}

}  // namespace safeteleop::assist::detail
