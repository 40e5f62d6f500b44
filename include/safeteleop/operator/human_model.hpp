#pragma once
// Human operator model of Ch. 3 ((3.10)-(3.11), Fig. 3.2: pursuit + preview) flying through the HMI
// mapping G_m = k_m s (3.14), following a polyline path of waypoints at a desired speed.
//
// Per axis, with the reference point p_d(s) of the path at arc length s (docs/operator.md):
//   far viewpoint   r_f = G_f [p_d(s_d + V_r tau_f) - p_0],   G_f = k_f / (1 + T_f s)        (3.10)
//   tracking error  e   = p_0 + r_f - p                     (p: observed vehicle position)
//   equalisation    u_e = G_e e,   G_e = k_e (1 + T_1 s) / (1 + T_2 s)                   (3.11)
//   adaptation      u_i = k_i \int e dt, |u_i| <= u_i,max per axis (beyond the thesis, default off)
//   near viewpoint  u_n = G_n p_d(s_d + V_r tau_n) = k_n dp_d/dt  (exact: the path is known) (3.10)
//   remnant         n   = coloured noise (first-order Gauss-Markov, std sigma_n, bandwidth w_n)
//   neuromuscular   h   = G_nms (u_e + u_i + u_n + n),  G_nms = w^2 / (s^2 + 2 zeta w s + w^2)   (3.11)
//   HMI mapping     a_operator = G_m h = k_m dh/dt                                           (3.14)
// p_0 is the first waypoint (so k_f != 1 scales the path about its start, not about the origin).
// The reference progress s_d moves along the path with a reference speed V_r that ramps at
// reference_acceleration from the initial speed towards the desired speed V and brakes to stop at the
// end of the path (V_r <= sqrt(2 a_r (L - s_d))), whose last waypoint is the goal; s_d never runs more
// than max_lead ahead of the projection of the vehicle onto the path (an operator waits for a vehicle
// the assistant holds back). The preview points use V_r: p_d(s_d + V_r tau).
// Crossover model: G_m G_p = k_m / s, so with T_1 = T_2 the open loop is k_e k_m / s, crossover
// w_c = k_e k_m (2.5 rad/s by default), k_n = 1 / k_m is the unit feed-forward of the path velocity.
//
// Adaptation (integral_gain k_i > 0): with G_m = k_m s the handle position sets the velocity
// (v = k_m h + the integral of the assistant's corrections), so the thesis's pure-gain loop is type 1:
// once the assistant has taken velocity away (held the vehicle back at an obstacle), the model keeps the
// handle where it was and the vehicle stalls short of the path with a constant error. A human pushes the
// handle further; the integral term models that slow re-centring (type 2, no stall), limited to
// integral_limit of handle per axis (anti-windup: the handle's travel). docs/operator.md.
//
// Discretisation at the sample time T (one command() call per T): G_f, G_e bilinear (Tustin);
// G_nms bilinear on its state [h, dh/dt] (dh/dt is a state, so G_m is exact); noise exact.
// Filters start in steady state for the first observation; h starts at v_0 / k_m, dh/dt = 0.

#include <cstdint>
#include <random>
#include <vector>

#include "safeteleop/operator/operator.hpp"

namespace safeteleop::operators {

/// Polyline p(s) through waypoints, parameterised by arc length s in [0, length()].
class Path {
 public:
  /// Throws "path" (fewer than 1 waypoint), "path[i]" (not finite). Repeated points are dropped.
  explicit Path(const std::vector<Vec3>& waypoints);
  [[nodiscard]] double length() const noexcept { return cumulative_.back(); }
  [[nodiscard]] Vec3 point(double s) const noexcept;
  /// Unit tangent at s (zero for a single-point path); at a vertex, the tangent of the next segment.
  [[nodiscard]] Vec3 tangent(double s) const noexcept;
  /// Arc length of the nearest point on the path to p.
  [[nodiscard]] double project(const Vec3& p) const noexcept;
  /// Distance from p to the path (the cross-track error).
  [[nodiscard]] double distance(const Vec3& p) const noexcept;
  [[nodiscard]] const std::vector<Vec3>& waypoints() const noexcept { return points_; }

 private:
  [[nodiscard]] std::size_t segment(double s) const noexcept;
  std::vector<Vec3> points_;
  std::vector<double> cumulative_;
};

/// Defaults: crossover-model values for a single-integrator controlled element (docs/operator.md).
struct PursuitOptions {
  std::vector<Vec3> path;        ///< waypoints, m (the last one is the goal)
  double speed = 0.8;            ///< V, m/s
  double goal_tolerance = 0.3;   ///< m
  double sample_time = 1e-3;     ///< T, s
  double hmi_gain = 10.0;        ///< k_m, 1/s (3.14)
  double near_gain = 0.1;        ///< k_n, s (3.10)
  double near_preview = 0.2;     ///< tau_n, s
  double far_gain = 1.0;         ///< k_f (3.10)
  double far_lag = 0.2;          ///< T_f, s
  double far_preview = 0.6;      ///< tau_f, s
  double error_gain = 0.25;      ///< k_e (3.11): w_c = k_e k_m = 2.5 rad/s
  double lead_time = 0.0;        ///< T_1, s
  double lag_time = 0.0;         ///< T_2, s
  double nms_frequency = 10.5;   ///< w_nms, rad/s
  double nms_damping = 0.35;     ///< zeta_nms
  double noise_std = 0.0;        ///< sigma_n of the remnant at the NMS input, m of handle
  double noise_bandwidth = 2.0;  ///< w_n, rad/s
  std::uint64_t seed = 0;
  double max_lead = 1.0;                ///< m, how far the reference may run ahead of the vehicle
  double reference_acceleration = 0.5;  ///< a_r, m/s^2, speed ramp of the reference
  double integral_gain = 0.0;           ///< k_i, 1/s (adaptation; 0 = the thesis's model)
  double integral_limit = 0.2;  ///< u_i,max, m of handle per axis (k_m u_i,max = 2 m/s of velocity intent)

  /// Throws InvalidArgument naming "pursuit.<field>".
  void validate() const;
};

class PursuitOperator final : public Operator {
 public:
  explicit PursuitOperator(const PursuitOptions& options, const AccelerationLimits& limits = {});
  [[nodiscard]] const Path& path() const noexcept { return path_; }
  [[nodiscard]] const PursuitOptions& options() const noexcept { return options_; }
  /// Current reference progress s_d along the path, m.
  [[nodiscard]] double progress() const noexcept { return s_d_; }
  /// Current reference speed V_r, m/s.
  [[nodiscard]] double reference_speed() const noexcept { return v_ref_; }

 private:
  [[nodiscard]] Vec3 do_command(double t, const State& observed) noexcept override;
  void do_reset() noexcept override { initialised_ = false; }

  struct FirstOrder {  // y[k] = b0 x[k] + b1 x[k-1] - a1 y[k-1]
    double b0 = 1.0, b1 = 0.0, a1 = 0.0;
    Vec3 x_prev = Vec3::Zero(), y_prev = Vec3::Zero();
    [[nodiscard]] double dc_gain() const noexcept { return (b0 + b1) / (1.0 + a1); }
    void start(const Vec3& x) noexcept {
      x_prev = x;
      y_prev = dc_gain() * x;
    }
    Vec3 step(const Vec3& x) noexcept {
      const Vec3 y = b0 * x + b1 * x_prev - a1 * y_prev;
      x_prev = x;
      y_prev = y;
      return y;
    }
  };

  PursuitOptions options_;
  Path path_;
  FirstOrder far_filter_, equaliser_;
  Mat2 nms_A_;       // bilinear A_d of [h, dh/dt]
  Vec2 nms_B_;       // bilinear B_d (times the average of consecutive inputs)
  Mat<2, 3> nms_x_;  // state per axis (columns)
  Vec3 nms_u_prev_ = Vec3::Zero();
  Vec3 noise_ = Vec3::Zero();
  Vec3 integral_ = Vec3::Zero();  // u_i, m of handle
  double noise_phi_ = 0.0;
  double s_d_ = 0.0;
  double v_ref_ = 0.0;
  bool initialised_ = false;
  std::mt19937_64 rng_;
};

}  // namespace safeteleop::operators
