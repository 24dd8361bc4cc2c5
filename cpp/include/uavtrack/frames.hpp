#pragma once
// Frames and rotations (docs/model.md §1).
//
// Attitude: Euler angles rpy = (roll phi, pitch theta, yaw psi), ZYX order.
// R_IB = Rz(psi) * Ry(theta) * Rx(phi) maps body vectors to the inertial (NED) frame,
// and R_IB = R_psi * R_thetaphi with R_psi = Rz(psi), R_thetaphi = Ry(theta) * Rx(phi).

#include "uavtrack/status.hpp"
#include "uavtrack/types.hpp"

namespace uavtrack {

/// Elementary rotations (active, right-handed), angle in rad.
Mat3 rot_x(Scalar angle) noexcept;
Mat3 rot_y(Scalar angle) noexcept;
Mat3 rot_z(Scalar angle) noexcept;

/// R_IB from ZYX Euler angles rpy = (roll, pitch, yaw), rad.
Mat3 rotation_from_euler(const Vec3& rpy) noexcept;

/// ZYX Euler angles (roll, pitch, yaw) of a rotation matrix; pitch in [-pi/2, pi/2],
/// roll and yaw in (-pi, pi]. At the singularity (|pitch| = pi/2) roll is set to 0.
Vec3 euler_from_rotation(const Mat3& R_IB) noexcept;

/// R_psi = Rz(yaw): the rotation from the virtual camera frame V to I.
Mat3 yaw_rotation(Scalar yaw) noexcept;

/// R_thetaphi = Ry(pitch) * Rx(roll): the rotation from the body frame B to V.
Mat3 tilt_rotation(Scalar roll, Scalar pitch) noexcept;

/// W(Phi) of paper eq. (3): Euler rates = W(Phi) * omega_B. Rows:
/// [1, s(phi) t(theta), c(phi) t(theta)], [0, c(phi), -s(phi)], [0, s(phi)/c(theta), c(phi)/c(theta)].
/// Undefined at |cos(pitch)| = 0; use euler_rates() for a checked version.
Mat3 euler_rate_matrix(const Vec3& rpy) noexcept;

/// Smallest |cos(pitch)| accepted by euler_rates() before it reports kSingularAttitude.
inline constexpr Scalar kMinCosPitch = Scalar(1e-6);

/// Euler rates (rad/s) from body rates omega_B (rad/s), paper eq. (2).
/// Returns kSingularAttitude when |cos(pitch)| < kMinCosPitch, kNonFinite on NaN/inf input.
Status euler_rates(const Vec3& rpy, const Vec3& omega_B, Vec3& rpy_rate) noexcept;

/// Body rates (rad/s) from Euler rates: omega_B = W(Phi)^-1 * rpy_rate (defined everywhere).
Vec3 body_rates_from_euler_rates(const Vec3& rpy, const Vec3& rpy_rate) noexcept;

/// Angle wrapped to (-pi, pi].
Scalar wrap_angle(Scalar angle) noexcept;

/// Cross-product matrix: skew(a) * b = a x b.
Mat3 skew(const Vec3& a) noexcept;

}  // namespace uavtrack
