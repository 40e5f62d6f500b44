#include "safeteleop/sim/vehicle.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/LU>
#include <Eigen/SVD>

#include "safeteleop/core/error.hpp"

namespace safeteleop::sim {
namespace {

template <typename X, typename F>
X rk4(const X& x, double h, const F& f) {
  const X k1 = f(x);
  const X k2 = f(x + 0.5 * h * k1);
  const X k3 = f(x + 0.5 * h * k2);
  const X k4 = f(x + h * k3);
  return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

bool all_finite(const RigidBodyState& b) noexcept {
  return b.p_W.allFinite() && b.v_W.allFinite() && b.q_WB.coeffs().allFinite() && b.w_B.allFinite();
}

/// (3.22) f(q_e) = 2 acos(q_e0) / sqrt(1 - q_e0^2) q_e(1:3) = rotation angle * axis, for the short way.
Vec3 attitude_error_vector(Eigen::Quaterniond q_e) noexcept {
  if (q_e.w() < 0.0) q_e.coeffs() = -q_e.coeffs();
  const double w = std::clamp(q_e.w(), -1.0, 1.0);
  const double s = q_e.vec().norm();
  if (s < 1e-9) return 2.0 * q_e.vec();
  return (2.0 * std::acos(w) / s) * q_e.vec();
}

/// Quaternion derivative (A.1c) for body-frame rate w_B: q' = 1/2 q (x) [0; w_B]; coefficients (w,x,y,z).
Vec<4> quaternion_rate(const Vec<4>& q, const Vec3& w) noexcept {
  Vec<4> d;
  d(0) = -0.5 * (q(1) * w(0) + q(2) * w(1) + q(3) * w(2));
  d(1) = 0.5 * (q(0) * w(0) + q(2) * w(2) - q(3) * w(1));
  d(2) = 0.5 * (q(0) * w(1) + q(3) * w(0) - q(1) * w(2));
  d(3) = 0.5 * (q(0) * w(2) + q(1) * w(1) - q(2) * w(0));
  return d;
}

Eigen::Quaterniond quat_from(const Vec<4>& wxyz) noexcept {
  return Eigen::Quaterniond(wxyz(0), wxyz(1), wxyz(2), wxyz(3));
}

template <int N>
void pack_body(const RigidBodyState& b, Vec<N>& x) noexcept {
  x.template segment<3>(0) = b.p_W;
  x.template segment<3>(3) = b.v_W;
  x(6) = b.q_WB.w();
  x(7) = b.q_WB.x();
  x(8) = b.q_WB.y();
  x(9) = b.q_WB.z();
  x.template segment<3>(10) = b.w_B;
}

template <int N>
void unpack_body(const Vec<N>& x, RigidBodyState& b) noexcept {
  b.p_W = x.template segment<3>(0);
  b.v_W = x.template segment<3>(3);
  b.q_WB = quat_from(x.template segment<4>(6)).normalized();
  b.w_B = x.template segment<3>(10);
}

void require_positive(std::string_view field, double value) {
  require(std::isfinite(value) && value > 0.0, field, "must be finite and > 0", value);
}
void require_nonnegative(std::string_view field, const Vec3& value) {
  require(value.allFinite() && value.minCoeff() >= 0.0, field, "must be finite and >= 0", value.transpose());
}
void require_positive(std::string_view field, const Vec3& value) {
  require(value.allFinite() && value.minCoeff() > 0.0, field, "must be finite and > 0", value.transpose());
}
void require_unit_quaternion(std::string_view field, const Eigen::Quaterniond& q) {
  require(q.coeffs().allFinite() && std::abs(q.norm() - 1.0) < 1e-6, field, "must be a unit quaternion",
          q.coeffs().transpose());
}

}  // namespace

// ---------------------------------------------------------------------------------------------
Vehicle::Vehicle(double physics_step) : physics_step_(physics_step) {
  require(std::isfinite(physics_step) && physics_step > 0.0 && physics_step <= 0.002, "physics_step",
          "must be in (0, 0.002] s (physics at >= 500 Hz)", physics_step);
}

void Vehicle::reset(const State& initial) {
  require_finite("initial.position", initial.p_W);
  require_finite("initial.velocity", initial.v_W);
  body_ = RigidBodyState{};
  body_.p_W = initial.p_W;
  body_.v_W = initial.v_W;
  a_W_.setZero();
  t_ = 0.0;
  do_reset();
}

StepStatus Vehicle::step(double dt, const Vec3& a_command_W, const Vec3& a_disturbance_W) noexcept {
  if (!(std::isfinite(dt) && dt > 0.0 && dt <= kMaxStep) || !a_command_W.allFinite() ||
      !a_disturbance_W.allFinite()) {
    return StepStatus::kInvalidInput;
  }
  const int n = std::max(1, static_cast<int>(std::ceil(dt / physics_step_ - 1e-9)));
  const double h = dt / n;
  const RigidBodyState saved_body = body_;
  const Vec3 saved_a = a_W_;
  save_internal();
  StepStatus status = StepStatus::kOk;
  for (int i = 0; i < n; ++i) {
    if (do_step(h, a_command_W, a_disturbance_W) == StepStatus::kRotorSaturated) {
      status = StepStatus::kRotorSaturated;
    }
  }
  if (!all_finite(body_) || !a_W_.allFinite()) {
    body_ = saved_body;
    a_W_ = saved_a;
    restore_internal();
    return StepStatus::kDiverged;
  }
  t_ += dt;
  return status;
}

// ---------------------------------------------------------------------------------------------
DoubleIntegratorVehicle::DoubleIntegratorVehicle(const State& initial, double physics_step)
    : Vehicle(physics_step) {
  reset(initial);
}

StepStatus DoubleIntegratorVehicle::do_step(double h, const Vec3& a_command_W,
                                            const Vec3& a_disturbance_W) noexcept {
  const Vec3 a = a_command_W + a_disturbance_W;  // (3.6) + w
  body_.p_W += h * body_.v_W + 0.5 * h * h * a;  // (3.28)
  body_.v_W += h * a;
  a_W_ = a;
  return StepStatus::kOk;
}

// ---------------------------------------------------------------------------------------------
void OmnicopterParams::validate() const {
  require_positive("omnicopter.mass", mass);
  require_positive("omnicopter.inertia", inertia);
  require_positive("omnicopter.arm_length", arm_length);
  require(std::isfinite(drag_ratio) && drag_ratio >= 0.0, "omnicopter.drag_ratio", "must be finite and >= 0",
          drag_ratio);
  require(std::isfinite(alpha[0]) && alpha[0] > 0.0, "omnicopter.alpha[0]", "must be finite and > 0",
          alpha[0]);
  require(std::isfinite(alpha[1]) && alpha[1] > 0.0, "omnicopter.alpha[1]", "must be finite and > 0",
          alpha[1]);
  require(std::isfinite(alpha[2]) && alpha[2] >= 0.0, "omnicopter.alpha[2]", "must be finite and >= 0",
          alpha[2]);
  require_finite("omnicopter.alpha[3]", alpha[3]);
  require_positive("omnicopter.max_rotor_thrust", max_rotor_thrust);
  require_positive("omnicopter.gravity", gravity);
  require(std::isfinite(physics_step) && physics_step > 0.0 && physics_step <= 0.002,
          "omnicopter.physics_step", "must be in (0, 0.002] s", physics_step);
  require_positive("omnicopter.acc_kp", acc_kp);
  require_nonnegative("omnicopter.acc_ki", acc_ki);
  require_nonnegative("omnicopter.acc_kd", acc_kd);
  require_positive("omnicopter.attitude_kp", attitude_kp);
  require_positive("omnicopter.rate_kp", rate_kp);
  require_nonnegative("omnicopter.rate_ki", rate_ki);
  require_nonnegative("omnicopter.rate_kd", rate_kd);
  require_unit_quaternion("omnicopter.attitude_setpoint", attitude_setpoint);
}

Omnicopter::Omnicopter(const OmnicopterParams& params, const State& initial)
    : Vehicle((params.validate(), params.physics_step)), params_(params) {
  // Cube layout (docs/vehicles.md): rotor i at vertex s_i = (+-1, +-1, +-1) (bit 0 -> x negative,
  // bit 1 -> y, bit 2 -> z), thrust direction d_i = s_i .* t_k with t_0 = (a, -b, -c) and its cyclic
  // permutations t_1 = (-c, a, -b), t_2 = (-b, -c, a): unit vectors perpendicular to the arm s_i
  // (a - b - c = 0, a^2 + b^2 + c^2 = 1). The permutation index k per rotor minimises cond(M_f)
  // (exhaustive search over the 6^8 permutation/sign choices; cond(D D^T) = 1.46).
  const double a = 0.5 + 1.0 / std::sqrt(12.0);
  const double b = 0.5 - 1.0 / std::sqrt(12.0);
  const double c = 1.0 / std::sqrt(3.0);
  const std::array<Vec3, 3> t = {Vec3(a, -b, -c), Vec3(-c, a, -b), Vec3(-b, -c, a)};
  constexpr std::array<int, kRotors> perm = {2, 1, 2, 0, 1, 1, 0, 0};
  for (int i = 0; i < kRotors; ++i) {
    const Vec3 s((i & 1) ? -1.0 : 1.0, (i & 2) ? -1.0 : 1.0, (i & 4) ? -1.0 : 1.0);
    D_.col(i) = s.cwiseProduct(t[perm[i]]);
    P_.col(i) = params_.arm_length / std::sqrt(3.0) * s;
    M_f_.col(i).head<3>() = D_.col(i);                                                    // (A.7)
    M_f_.col(i).tail<3>() = P_.col(i).cross(D_.col(i)) + params_.drag_ratio * D_.col(i);  // P x D + k_r D
  }
  const Eigen::JacobiSVD<ForceMap> svd(M_f_);
  require(svd.singularValues()(5) > 1e-6, "omnicopter.force_map", "must have full rank 6",
          svd.singularValues().transpose());
  M_pinv_ = M_f_.transpose() * (M_f_ * M_f_.transpose()).inverse();  // minimum-norm pseudo-inverse

  J_ = params_.inertia.asDiagonal();
  J_inv_ = params_.inertia.cwiseInverse().asDiagonal();

  // (A.24) hover thrusts for f_b^h = [0, 0, m g] (the text's "g" is a specific force), tau_b^h = 0.
  Vec6 w_hover = Vec6::Zero();
  w_hover(2) = params_.mass * params_.gravity;
  f_hover_ = M_pinv_ * w_hover;
  require(f_hover_.cwiseAbs().maxCoeff() < params_.max_rotor_thrust, "omnicopter.max_rotor_thrust",
          "too small to hover", params_.max_rotor_thrust);
  const auto& al = params_.alpha;
  for (int i = 0; i < kRotors; ++i) {  // (A.23)
    const double f = std::abs(f_hover_(i));
    v_hover_(i) = (f_hover_(i) >= 0.0 ? 1.0 : -1.0) * (al[1] * f + al[2] * std::sqrt(f) + al[3]);
  }
  // (A.21)-(A.22) at the RMS hover thrust (symmetric-hover assumption; the "a_3/a_1" of (A.21) is
  // alpha_3/alpha_1).
  const double f_rms = std::sqrt(f_hover_.squaredNorm() / kRotors);
  const double v_h = al[1] * f_rms + al[2] * std::sqrt(f_rms) + al[3];
  const double root = -al[2] + std::sqrt(al[2] * al[2] + 4.0 * al[1] * v_h);
  c1_ = al[1] * v_h / (al[0] * root) - 0.75 * root / al[0] - al[2] / al[0];
  c2_ = root / (2.0 * al[0] * al[1]);
  require(std::isfinite(c1_) && c1_ < 0.0 && std::isfinite(c2_) && c2_ > 0.0, "omnicopter.alpha",
          "must give a stable propeller linearisation (c1 < 0 < c2)", Vec2(c1_, c2_).transpose());
  reset(initial);
}

Omnicopter::RotorVector Omnicopter::allocate(const Vec6& wrench_B) const noexcept {
  const double lim = params_.max_rotor_thrust;
  return (M_pinv_ * wrench_B).cwiseMax(-lim).cwiseMin(lim);
}

void Omnicopter::do_reset() noexcept {
  body_.q_WB = params_.attitude_setpoint.normalized();
  Vec6 w = Vec6::Zero();
  w.head<3>() = body_.q_WB.conjugate() * Vec3(0.0, 0.0, params_.mass * params_.gravity);
  rotor_ = allocate(w);
  acc_integral_.setZero();
  acc_error_prev_.setZero();
  rate_integral_.setZero();
  have_prev_ = false;
}

void Omnicopter::save_internal() noexcept {
  saved_rotor_ = rotor_;
  saved_acc_integral_ = acc_integral_;
  saved_rate_integral_ = rate_integral_;
}
void Omnicopter::restore_internal() noexcept {
  rotor_ = saved_rotor_;
  acc_integral_ = saved_acc_integral_;
  rate_integral_ = saved_rate_integral_;
}

Omnicopter::StateVector Omnicopter::derivative(const StateVector& x, const RotorVector& u,
                                               const Vec3& a_dist) const noexcept {
  StateVector dx;
  const Eigen::Quaterniond q = quat_from(x.segment<4>(6)).normalized();
  const Vec3 w = x.segment<3>(10);
  const RotorVector f = x.tail<kRotors>();
  const Vec6 wrench = M_f_ * f;                                                                   // (A.6)
  dx.segment<3>(0) = x.segment<3>(3);                                                             // (A.1a)
  dx.segment<3>(3) = q * wrench.head<3>() / params_.mass - Vec3(0, 0, params_.gravity) + a_dist;  // (A.1b)
  dx.segment<4>(6) = quaternion_rate(x.segment<4>(6), w);                                         // (A.1c)
  dx.segment<3>(10) = J_inv_ * (wrench.tail<3>() - w.cross(J_ * w));                              // (A.1d)
  const double lim = params_.max_rotor_thrust;
  for (int i = 0; i < kRotors; ++i) {  // (A.20) in deviation form about hover
    double df = c1_ * (f(i) - f_hover_(i)) + c2_ * (u(i) - v_hover_(i));
    if ((f(i) >= lim && df > 0.0) || (f(i) <= -lim && df < 0.0)) df = 0.0;
    dx(13 + i) = df;
  }
  return dx;
}

StepStatus Omnicopter::do_step(double h, const Vec3& a_command_W, const Vec3& a_disturbance_W) noexcept {
  const OmnicopterParams& k = params_;
  const Eigen::Quaterniond& q = body_.q_WB;
  const Mat3 R_BW = q.conjugate().toRotationMatrix();
  const Vec3 g_W(0.0, 0.0, -k.gravity);
  const Vec3& w = body_.w_B;
  const Vec6 wrench = M_f_ * rotor_;

  // Acceleration loop (3.15)-(3.17) in the body frame. The measured acceleration is the thrust part
  // (an accelerometer-plus-gravity estimate; the external disturbance is not sensed).
  const Vec3 a_d_B = R_BW * a_command_W;
  const Vec3 a_B = wrench.head<3>() / k.mass + R_BW * g_W;
  const Vec3 e_a = a_d_B - a_B;
  acc_integral_ = (acc_integral_ + h * e_a).cwiseMax(-5.0).cwiseMin(5.0);
  const Vec3 de_a = have_prev_ ? Vec3((e_a - acc_error_prev_) / h) : Vec3::Zero();
  acc_error_prev_ = e_a;
  have_prev_ = true;
  const Vec3 force_rate = k.mass * (k.acc_kp.cwiseProduct(e_a) + k.acc_ki.cwiseProduct(acc_integral_) +
                                    k.acc_kd.cwiseProduct(de_a));

  // Attitude (3.21)-(3.23) and angular-rate (3.20) loops.
  const Vec3 w_d = k.attitude_kp.cwiseProduct(attitude_error_vector(q.conjugate() * k.attitude_setpoint));
  const Vec3 e_w = w_d - w;
  rate_integral_ = (rate_integral_ + h * e_w).cwiseMax(-5.0).cwiseMin(5.0);
  const Vec3 w_dot = J_inv_ * (wrench.tail<3>() - w.cross(J_ * w));
  const Vec3 torque_rate = J_ * (k.rate_kp.cwiseProduct(e_w) + k.rate_ki.cwiseProduct(rate_integral_) -
                                 k.rate_kd.cwiseProduct(w_dot));

  // Compensation (A.23)-(A.24) at the commanded wrench (gravity + commanded acceleration, gyroscopic
  // torque), allocated by the pseudo-inverse with rotor limits; PID terms through (1 / c2) M_f^+.
  Vec6 w_ff;
  w_ff.head<3>() = k.mass * (a_d_B - R_BW * g_W);
  w_ff.tail<3>() = w.cross(J_ * w);
  const RotorVector f_unclamped = M_pinv_ * w_ff;
  const RotorVector f_ff = allocate(w_ff);
  bool saturated = (f_ff - f_unclamped).cwiseAbs().maxCoeff() > 0.0;
  Vec6 rates;
  rates << force_rate, torque_rate;
  const RotorVector u = v_hover_ + (-c1_ / c2_) * (f_ff - f_hover_) + (1.0 / c2_) * (M_pinv_ * rates);

  StateVector x;
  pack_body(body_, x);
  x.tail<kRotors>() = rotor_;
  x = rk4(x, h, [&](const StateVector& s) { return derivative(s, u, a_disturbance_W); });
  unpack_body(x, body_);
  const double lim = k.max_rotor_thrust;
  for (int i = 0; i < kRotors; ++i) {
    const double fi = x(13 + i);
    if (fi > lim || fi < -lim) saturated = true;
    rotor_(i) = std::clamp(fi, -lim, lim);
  }
  a_W_ = body_.q_WB * (M_f_.topRows<3>() * rotor_) / k.mass + g_W + a_disturbance_W;
  return saturated ? StepStatus::kRotorSaturated : StepStatus::kOk;
}

// ---------------------------------------------------------------------------------------------
void QuadrotorParams::validate() const {
  require_positive("quadrotor.mass", mass);
  require_positive("quadrotor.inertia", inertia);
  require_positive("quadrotor.arm_length", arm_length);
  require_positive("quadrotor.drag_ratio", drag_ratio);
  require_positive("quadrotor.motor_time_constant", motor_time_constant);
  require_positive("quadrotor.max_rotor_thrust", max_rotor_thrust);
  require(std::isfinite(max_tilt) && max_tilt > 0.0 && max_tilt < 1.5, "quadrotor.max_tilt",
          "must be in (0, 1.5) rad", max_tilt);
  require_positive("quadrotor.gravity", gravity);
  require(std::isfinite(physics_step) && physics_step > 0.0 && physics_step <= 0.002,
          "quadrotor.physics_step", "must be in (0, 0.002] s", physics_step);
  require(4.0 * max_rotor_thrust > mass * gravity, "quadrotor.max_rotor_thrust", "too small to hover",
          max_rotor_thrust);
  require_positive("quadrotor.attitude_kp", attitude_kp);
  require_positive("quadrotor.rate_kp", rate_kp);
  require_finite("quadrotor.yaw_setpoint", yaw_setpoint);
}

Quadrotor::Quadrotor(const QuadrotorParams& params, const State& initial)
    : Vehicle((params.validate(), params.physics_step)), params_(params) {
  // X layout: rotor i at angle 45 + 90 i deg, spin sign +, -, +, - (yaw torque sign * drag_ratio * f_i).
  for (int i = 0; i < kRotors; ++i) {
    const double angle = (45.0 + 90.0 * i) * 3.14159265358979323846 / 180.0;
    const double x = params_.arm_length * std::cos(angle);
    const double y = params_.arm_length * std::sin(angle);
    mixer_(0, i) = 1.0;
    mixer_(1, i) = y;   // tau_x = y f
    mixer_(2, i) = -x;  // tau_y = -x f
    mixer_(3, i) = (i % 2 == 0 ? 1.0 : -1.0) * params_.drag_ratio;
  }
  mixer_inv_ = mixer_.inverse();
  J_ = params_.inertia.asDiagonal();
  J_inv_ = params_.inertia.cwiseInverse().asDiagonal();
  reset(initial);
}

void Quadrotor::do_reset() noexcept {
  body_.q_WB = Eigen::Quaterniond(Eigen::AngleAxisd(params_.yaw_setpoint, Vec3::UnitZ()));
  rotor_.setConstant(params_.mass * params_.gravity / kRotors);
}

Quadrotor::StateVector Quadrotor::derivative(const StateVector& x, const RotorVector& f_cmd,
                                             const Vec3& a_dist) const noexcept {
  StateVector dx;
  const Eigen::Quaterniond q = quat_from(x.segment<4>(6)).normalized();
  const Vec3 w = x.segment<3>(10);
  const RotorVector f = x.tail<kRotors>();
  const Vec<4> thrust_torque = mixer_ * f;
  dx.segment<3>(0) = x.segment<3>(3);
  dx.segment<3>(3) =
      q * Vec3(0.0, 0.0, thrust_torque(0) / params_.mass) - Vec3(0, 0, params_.gravity) + a_dist;
  dx.segment<4>(6) = quaternion_rate(x.segment<4>(6), w);
  dx.segment<3>(10) = J_inv_ * (thrust_torque.tail<3>() - w.cross(J_ * w));
  dx.tail<kRotors>() = (f_cmd - f) / params_.motor_time_constant;
  return dx;
}

StepStatus Quadrotor::do_step(double h, const Vec3& a_command_W, const Vec3& a_disturbance_W) noexcept {
  const QuadrotorParams& k = params_;
  const Eigen::Quaterniond& q = body_.q_WB;
  const Vec3 g_W(0.0, 0.0, -k.gravity);
  const Vec3& w = body_.w_B;

  // Thrust vector that realises a_command (remark of Sec. 3.2): F = m (a_d - g), tilt limited.
  const Vec3 F_W = k.mass * (a_command_W - g_W);
  Vec3 b3_d = Vec3::UnitZ();
  const double horizontal = F_W.head<2>().norm();
  if (F_W.norm() > 1e-9) {
    const double tilt = std::atan2(horizontal, F_W.z());
    if (tilt <= k.max_tilt) {
      b3_d = F_W.normalized();
    } else {
      const Vec2 dir = F_W.head<2>() / horizontal;
      b3_d = Vec3(dir.x() * std::sin(k.max_tilt), dir.y() * std::sin(k.max_tilt), std::cos(k.max_tilt));
    }
  }
  const Vec3 heading(std::cos(k.yaw_setpoint), std::sin(k.yaw_setpoint), 0.0);
  Vec3 b2_d = b3_d.cross(heading);
  b2_d = b2_d.norm() > 1e-9 ? Vec3(b2_d.normalized()) : Vec3::UnitY();
  Mat3 R_d;
  R_d.col(0) = b2_d.cross(b3_d);
  R_d.col(1) = b2_d;
  R_d.col(2) = b3_d;
  const Eigen::Quaterniond q_d(R_d);
  const double thrust = std::max(0.0, F_W.dot(q * Vec3::UnitZ()));

  // (3.21)-(3.23) attitude P, angular-rate P with gyroscopic feed-forward.
  const Vec3 w_d = k.attitude_kp.cwiseProduct(attitude_error_vector(q.conjugate() * q_d));
  const Vec3 tau = J_ * k.rate_kp.cwiseProduct(w_d - w) + w.cross(J_ * w);
  Vec<4> wrench;
  wrench << thrust, tau;
  const RotorVector f_raw = mixer_inv_ * wrench;
  const RotorVector f_cmd = f_raw.cwiseMax(0.0).cwiseMin(k.max_rotor_thrust);
  const bool saturated = (f_cmd - f_raw).cwiseAbs().maxCoeff() > 0.0;

  StateVector x;
  pack_body(body_, x);
  x.tail<kRotors>() = rotor_;
  x = rk4(x, h, [&](const StateVector& s) { return derivative(s, f_cmd, a_disturbance_W); });
  unpack_body(x, body_);
  rotor_ = x.tail<kRotors>().cwiseMax(0.0).cwiseMin(k.max_rotor_thrust);
  a_W_ = body_.q_WB * Vec3(0.0, 0.0, rotor_.sum() / k.mass) + g_W + a_disturbance_W;
  return saturated ? StepStatus::kRotorSaturated : StepStatus::kOk;
}

// ---------------------------------------------------------------------------------------------
VehicleModel parse_vehicle_model(std::string_view text, std::string_view field) {
  if (text == "double_integrator") return VehicleModel::kDoubleIntegrator;
  if (text == "omnicopter") return VehicleModel::kOmnicopter;
  if (text == "quadrotor") return VehicleModel::kQuadrotor;
  throw InvalidArgument(std::string(field) + ": must be double_integrator | omnicopter | quadrotor (got " +
                        std::string(text) + ")");
}

std::unique_ptr<Vehicle> make_vehicle(VehicleModel model, const State& initial) {
  switch (model) {
    case VehicleModel::kDoubleIntegrator:
      return std::make_unique<DoubleIntegratorVehicle>(initial);
    case VehicleModel::kOmnicopter:
      return std::make_unique<Omnicopter>(OmnicopterParams{}, initial);
    case VehicleModel::kQuadrotor:
      return std::make_unique<Quadrotor>(QuadrotorParams{}, initial);
  }
  throw InvalidArgument("vehicle.model: unknown enumerator");
}

}  // namespace safeteleop::sim
