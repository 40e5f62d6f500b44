#pragma once
// Frames at the edge. Inside safeteleop: world W = ENU (x east, y north, z up; REP 103), body FLU.
// MAVLink and PX4: local NED (x north, y east, z down), body FRD. The map between ENU and NED swaps x and y
// and negates z; it is its own inverse. noexcept, allocation-free.

#include <array>
#include <cmath>

#include <Eigen/Geometry>

#include "safeteleop/core/types.hpp"

namespace safeteleop::bridge {

/// p_NED from p_ENU (and back: the same map).
[[nodiscard]] inline Vec3 ned_from_enu(const Vec3& v_enu) noexcept {
  return {v_enu.y(), v_enu.x(), -v_enu.z()};
}
[[nodiscard]] inline Vec3 enu_from_ned(const Vec3& v_ned) noexcept {
  return {v_ned.y(), v_ned.x(), -v_ned.z()};
}

/// Rotation of a unit quaternion (w, x, y, z) (MAVLink ODOMETRY.q: body FRD to local NED); the quaternion is
/// normalised here. A zero or non-finite quaternion gives the zero matrix (the caller drops the sample).
[[nodiscard]] inline Mat3 rotation_from_quaternion(const std::array<float, 4>& q) noexcept {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  const double n2 = w * w + x * x + y * y + z * z;
  if (!(n2 > 1e-12) || !std::isfinite(n2)) return Mat3::Zero();
  const Eigen::Quaterniond quat(w / std::sqrt(n2), x / std::sqrt(n2), y / std::sqrt(n2), z / std::sqrt(n2));
  return quat.toRotationMatrix();
}

/// The orientation of the body in the world between the two conventions: R_NED_FRD = S R_ENU_FLU D, with S
/// the ENU ↔ NED map above and D = diag(1, −1, −1) the FLU ↔ FRD map (both their own inverse, so the same
/// function converts back). A body vector then maps as v_FRD = D v_FLU, and R_NED_FRD v_FRD = S R_ENU_FLU
/// v_FLU.
[[nodiscard]] inline Mat3 ned_frd_from_enu_flu(const Mat3& R) noexcept {
  Mat3 S;
  S << 0, 1, 0, 1, 0, 0, 0, 0, -1;
  const Mat3 D = Vec3(1.0, -1.0, -1.0).asDiagonal();
  return S * R * D;
}
[[nodiscard]] inline Mat3 enu_flu_from_ned_frd(const Mat3& R) noexcept { return ned_frd_from_enu_flu(R); }
/// A body-frame vector FLU ↔ FRD.
[[nodiscard]] inline Vec3 frd_from_flu(const Vec3& v) noexcept { return {v.x(), -v.y(), -v.z()}; }
[[nodiscard]] inline Vec3 flu_from_frd(const Vec3& v) noexcept { return frd_from_flu(v); }
/// The body orientation of a level vehicle heading `yaw_enu` [rad] (from east, counter-clockwise, REP 103).
[[nodiscard]] inline Mat3 enu_flu_from_yaw(double yaw_enu) noexcept {
  return Eigen::AngleAxisd(yaw_enu, Vec3::UnitZ()).toRotationMatrix();
}

}  // namespace safeteleop::bridge
