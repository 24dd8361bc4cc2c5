#include "uavtrack/frames.hpp"

#include <algorithm>
#include <cmath>

namespace uavtrack {

Mat3 rot_x(Scalar angle) noexcept {
  const Scalar c = std::cos(angle), s = std::sin(angle);
  Mat3 R;
  R << 1, 0, 0,
       0, c, -s,
       0, s, c;
  return R;
}

Mat3 rot_y(Scalar angle) noexcept {
  const Scalar c = std::cos(angle), s = std::sin(angle);
  Mat3 R;
  R << c, 0, s,
       0, 1, 0,
       -s, 0, c;
  return R;
}

Mat3 rot_z(Scalar angle) noexcept {
  const Scalar c = std::cos(angle), s = std::sin(angle);
  Mat3 R;
  R << c, -s, 0,
       s, c, 0,
       0, 0, 1;
  return R;
}

Mat3 rotation_from_euler(const Vec3& rpy) noexcept {
  return rot_z(rpy.z()) * rot_y(rpy.y()) * rot_x(rpy.x());
}

Vec3 euler_from_rotation(const Mat3& R_IB) noexcept {
  // R = Rz Ry Rx: R(2,0) = -sin(theta), R(2,1) = cos(theta) sin(phi), R(2,2) = cos(theta) cos(phi),
  // R(1,0) = sin(psi) cos(theta), R(0,0) = cos(psi) cos(theta).
  const Scalar s_theta = std::clamp(-R_IB(2, 0), Scalar(-1), Scalar(1));
  const Scalar c_theta = std::hypot(R_IB(2, 1), R_IB(2, 2));
  const Scalar pitch = std::atan2(s_theta, c_theta);
  if (c_theta < Scalar(1e-12)) {
    // Gimbal lock: only yaw -/+ roll is defined; report roll = 0.
    const Scalar yaw = std::atan2(-R_IB(0, 1), R_IB(1, 1));
    return Vec3(0, pitch, wrap_angle(yaw));
  }
  const Scalar roll = std::atan2(R_IB(2, 1), R_IB(2, 2));
  const Scalar yaw = std::atan2(R_IB(1, 0), R_IB(0, 0));
  return Vec3(wrap_angle(roll), pitch, wrap_angle(yaw));
}

Mat3 yaw_rotation(Scalar yaw) noexcept { return rot_z(yaw); }

Mat3 tilt_rotation(Scalar roll, Scalar pitch) noexcept { return rot_y(pitch) * rot_x(roll); }

Mat3 euler_rate_matrix(const Vec3& rpy) noexcept {
  const Scalar sphi = std::sin(rpy.x()), cphi = std::cos(rpy.x());
  const Scalar ctheta = std::cos(rpy.y()), ttheta = std::tan(rpy.y());
  Mat3 W;
  W << 1, sphi * ttheta, cphi * ttheta,
       0, cphi, -sphi,
       0, sphi / ctheta, cphi / ctheta;
  return W;
}

Status euler_rates(const Vec3& rpy, const Vec3& omega_B, Vec3& rpy_rate) noexcept {
  if (!rpy.allFinite() || !omega_B.allFinite()) return Status::kNonFinite;
  if (std::abs(std::cos(rpy.y())) < kMinCosPitch) return Status::kSingularAttitude;
  rpy_rate = euler_rate_matrix(rpy) * omega_B;
  return Status::kOk;
}

Vec3 body_rates_from_euler_rates(const Vec3& rpy, const Vec3& rpy_rate) noexcept {
  // W^-1 rows: [1, 0, -s(theta)], [0, c(phi), s(phi) c(theta)], [0, -s(phi), c(phi) c(theta)].
  const Scalar sphi = std::sin(rpy.x()), cphi = std::cos(rpy.x());
  const Scalar stheta = std::sin(rpy.y()), ctheta = std::cos(rpy.y());
  Mat3 W_inv;
  W_inv << 1, 0, -stheta,
           0, cphi, sphi * ctheta,
           0, -sphi, cphi * ctheta;
  return W_inv * rpy_rate;
}

Scalar wrap_angle(Scalar angle) noexcept {
  constexpr Scalar kPi = Scalar(3.14159265358979323846);
  constexpr Scalar kTwoPi = 2 * kPi;
  Scalar wrapped = std::fmod(angle + kPi, kTwoPi);
  if (wrapped < 0) wrapped += kTwoPi;
  wrapped -= kPi;  // now in [-pi, pi)
  return wrapped == -kPi ? kPi : wrapped;
}

Mat3 skew(const Vec3& a) noexcept {
  Mat3 S;
  S << 0, -a.z(), a.y(),
       a.z(), 0, -a.x(),
       -a.y(), a.x(), 0;
  return S;
}

}  // namespace uavtrack
