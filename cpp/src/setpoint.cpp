#include "uavtrack/setpoint.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "uavtrack/frames.hpp"

namespace uavtrack {

Check ThrustMapping::validate() const noexcept {
  detail::Checker c;
  c.require(std::isfinite(nominal_mass_kg) && nominal_mass_kg > 0, "nominal_mass_kg", "finite and > 0",
            nominal_mass_kg)
      .require(std::isfinite(hover_throttle) && hover_throttle > 0 && hover_throttle <= 1, "hover_throttle",
               "in (0, 1]", hover_throttle);
  return c.result;
}

Vec4 quaternion_from_euler(const Vec3& rpy) noexcept {
  // q = q_z(yaw) * q_y(pitch) * q_x(roll), Hamilton product written out.
  const Scalar cr = std::cos(rpy.x() / 2), sr = std::sin(rpy.x() / 2);
  const Scalar cp = std::cos(rpy.y() / 2), sp = std::sin(rpy.y() / 2);
  const Scalar cy = std::cos(rpy.z() / 2), sy = std::sin(rpy.z() / 2);
  Vec4 q(cr * cp * cy + sr * sp * sy,   // w
         sr * cp * cy - cr * sp * sy,   // x
         cr * sp * cy + sr * cp * sy,   // y
         cr * cp * sy - sr * sp * cy);  // z
  if (q(0) < 0) q = -q;
  return q;
}

Vec3 euler_from_quaternion(const Vec4& q_wxyz) noexcept {
  const Scalar norm = q_wxyz.norm();
  if (!std::isfinite(norm) || !(norm > 0)) return Vec3::Constant(std::numeric_limits<Scalar>::quiet_NaN());
  const Vec4 q = q_wxyz / norm;
  const Eigen::Quaternion<Scalar> quat(q(0), q(1), q(2), q(3));
  return euler_from_rotation(quat.toRotationMatrix());
}

Scalar normalized_thrust(const ThrustMapping& mapping, Scalar thrust_N) noexcept {
  return thrust_N / (mapping.nominal_mass_kg * kGravity) * mapping.hover_throttle;
}

Scalar thrust_from_normalized(const ThrustMapping& mapping, Scalar thrust) noexcept {
  return thrust / mapping.hover_throttle * mapping.nominal_mass_kg * kGravity;
}

Status attitude_setpoint(const ThrustMapping& mapping, const PositionCommand& command,
                         AttitudeSetpoint& out) noexcept {
  if (!mapping.validate().ok()) return Status::kInvalidArgument;
  if (!std::isfinite(command.thrust_N) || !command.attitude_rad.allFinite()) return Status::kNonFinite;
  if (command.thrust_N < 0) return Status::kInvalidArgument;
  const Scalar t = normalized_thrust(mapping, command.thrust_N);
  out.q_wxyz = quaternion_from_euler(command.attitude_rad);
  out.thrust = std::clamp(t, Scalar(0), Scalar(1));
  out.thrust_clamped = out.thrust != t;
  return Status::kOk;
}

Status landing_target_px4(const Vec3& rho_V, Scalar yaw_rad, const Vec3& vehicle_position_I,
                          LandingTarget& out) noexcept {
  if (!rho_V.allFinite() || !std::isfinite(yaw_rad) || !vehicle_position_I.allFinite()) {
    return Status::kNonFinite;
  }
  if (!(rho_V.z() > 0)) return Status::kInvalidArgument;
  LandingTarget lt;
  lt.frame = kMavFrameLocalNed;
  lt.position_m = vehicle_position_I + yaw_rotation(yaw_rad) * rho_V;
  lt.distance_m = rho_V.norm();
  lt.position_valid = true;
  out = lt;
  return Status::kOk;
}

Status landing_target_ardupilot(const Vec3& rho_V, const Vec3& rpy, LandingTarget& out) noexcept {
  if (!rho_V.allFinite() || !rpy.allFinite()) return Status::kNonFinite;
  const Vec3 r_B = tilt_rotation(rpy.x(), rpy.y()).transpose() * rho_V;
  if (!(r_B.z() > 0)) return Status::kInvalidArgument;
  LandingTarget lt;
  lt.frame = kMavFrameBodyFrd;
  lt.angle_x_rad = std::atan2(r_B.y(), r_B.z());
  lt.angle_y_rad = std::atan2(-r_B.x(), r_B.z());
  lt.distance_m = r_B.norm();
  lt.position_valid = false;
  out = lt;
  return Status::kOk;
}

}  // namespace uavtrack
