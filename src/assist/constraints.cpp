#include "constraints.hpp"

#include <algorithm>
#include <cmath>

#include "obstacle_registry.hpp"

namespace safeteleop::assist::detail {

ConstraintsView constraints_of(const mpc::CondensedQpData& d) noexcept {
  ConstraintsView c;
  c.A = &d.halfspace_A;
  c.b = &d.halfspace_b;
  c.count = &d.halfspace_count;
  c.u_lower = d.input_lower;
  c.u_upper = d.input_upper;
  c.v_lower = d.velocity_lower;
  c.v_upper = d.velocity_upper;
  c.terminal = d.terminal_zero_velocity;
  c.first_input_box = d.first_input_box;
  c.u0_lower = d.first_input_lower;
  c.u0_upper = d.first_input_upper;
  return c;
}

double plan_violation(const Vec6& x0, const PlanInputs& u, const ConstraintsView& c,
                      const Eigen::Matrix<double, 3, Eigen::Dynamic>& velocity_margin, double Ts, int M,
                      std::span<Vec3> sim_p, std::span<Vec3> sim_v) noexcept {
  const int N = static_cast<int>(u.cols());
  Vec3 p = x0.head<3>(), v = x0.tail<3>();
  sim_p[0] = p;
  sim_v[0] = v;
  // std::max ignores NaN: a non-finite plan must fail here, not pass with violation 0
  if (!u.allFinite() || !x0.allFinite()) return 1e300;
  double worst = 0.0;
  for (int k = 0; k < N; ++k) {
    const Vec3 uk = u.col(k);
    const Vec3& lo = k == 0 && c.first_input_box ? c.u0_lower : c.u_lower;
    const Vec3& hi = k == 0 && c.first_input_box ? c.u0_upper : c.u_upper;
    worst = std::max(worst, std::max((lo - uk).maxCoeff(), (uk - hi).maxCoeff()));
    p = p + Ts * v + 0.5 * Ts * Ts * uk;  // (3.28)
    v = v + Ts * uk;
    sim_p[static_cast<std::size_t>(k) + 1] = p;
    sim_v[static_cast<std::size_t>(k) + 1] = v;
    if (c.terminal && k == N - 1) {
      worst = std::max(worst, v.cwiseAbs().maxCoeff());
    } else {
      const Vec3 m = velocity_margin.col(k);
      worst = std::max(worst, std::max((c.v_lower + m - v).maxCoeff(), (v - c.v_upper + m).maxCoeff()));
    }
    const int base = k * M;
    for (int j = 0; j < (*c.count)(k); ++j)
      worst = std::max(worst, c.A->row(base + j).dot(p) - (*c.b)(base + j));
  }
  return std::isfinite(worst) && p.allFinite() && v.allFinite() ? worst : 1e300;
}

AssembledRows assemble_rows(const region::StepRegions& regions, const ObstacleRegistry& registry,
                            const mpc::Tightening& tightening, int M, mpc::CondensedQpData& d,
                            Diagnostics& diag, std::span<char> has_row) noexcept {
  AssembledRows out;
  std::fill(has_row.begin(), has_row.end(), 0);
  const int N = regions.horizon();
  for (int k = 1; k <= N; ++k) {
    int count = 0;
    const int base = (k - 1) * M;
    for (const auto& h : regions.step(k).rows()) {
      if (h.obstacle_id >= 0 && static_cast<std::size_t>(h.obstacle_id) < has_row.size())
        has_row[static_cast<std::size_t>(h.obstacle_id)] = 1;
      const auto idx = static_cast<std::size_t>(h.obstacle_id);
      if (registry.empty() || !registry.present(idx) || count >= M) continue;
      if (registry.moving(idx)) out.moving_row = true;
      const double margin = tightening.row_margin(h.a, k);  // (6.44) / (7.27)
      d.halfspace_A.row(base + count) = h.a.transpose();
      d.halfspace_b(base + count) = h.b - margin;
      auto& dh = diag.halfspaces[static_cast<std::size_t>(base + count)];
      dh.a = h.a;
      dh.b = h.b;
      dh.margin = margin;
      dh.obstacle_id = registry.user_id(idx);
      ++count;
    }
    d.halfspace_count(k - 1) = count;
    diag.halfspace_count[static_cast<std::size_t>(k - 1)] = count;
    out.total += count;
  }
  return out;
}

void record_active_obstacles(const ObstacleRegistry& registry, int used, std::span<const Obstacle> obstacles,
                             std::span<const char> has_row, Diagnostics& diag) noexcept {
  for (int i = 0; i < used; ++i) {
    const int idx = registry.index_of_input(i);
    if (idx < 0) continue;
    if (has_row[static_cast<std::size_t>(idx)])
      diag.active_obstacle_ids[static_cast<std::size_t>(diag.active_count++)] =
          obstacles[static_cast<std::size_t>(i)].id;
  }
}

void assemble_boxes(const Options& options, const mpc::Tightening& tightening,
                    mpc::CondensedQpData& d) noexcept {
  mpc::tighten_box(options.acceleration.lower, options.acceleration.upper, tightening.input_margin,
                   d.input_lower, d.input_upper);
  d.velocity_lower = options.velocity.lower;
  d.velocity_upper = options.velocity.upper;
  d.first_input_box = false;
}

Vec3 limited_command(const Vec3& a_h, const Vec3& v, const mpc::CondensedQpData& d, double Ts,
                     const Box3& acceleration) noexcept {
  const Vec3 v_lo = d.velocity_lower + d.velocity_margin.col(0);
  const Vec3 v_hi = d.velocity_upper - d.velocity_margin.col(0);
  return clip(a_h.cwiseMax((v_lo - v) / Ts).cwiseMin((v_hi - v) / Ts), acceleration);
}

}  // namespace safeteleop::assist::detail
