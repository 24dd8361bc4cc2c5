#pragma once
// Set-point adapters for a flight stack (docs/model.md section 12, docs/flight.md): what a
// companion computer sends to PX4 or ArduPilot, computed from the outer loop's command or from
// the vision measurement. Pure maths: no allocation, no exceptions.
//
// Attitude set-point (MAVLink SET_ATTITUDE_TARGET):
//   q = q_z(psi_d) * q_y(theta_d) * q_x(phi_d)       Hamilton, (w, x, y, z), FRD body -> NED,
//                                                     the ZYX Euler angles of R = Rz Ry Rx
//   t = clamp(u1 / (m_bar g) * t_hover, 0, 1)          normalised thrust, t_hover the vehicle's
//                                                     hover throttle (PX4 MPC_THR_HOVER)
// Landing-target report (MAVLink LANDING_TARGET), from rho_V, the target centroid relative to
// the UAV in the virtual frame V (metrology eq. (9)):
//   PX4:       frame MAV_FRAME_LOCAL_NED, position_valid = 1, (x, y, z) = p_I + R_psi rho_V,
//              the target's position in the vehicle's local NED frame (PX4's MAVLink receiver
//              copies x, y, z into landing_target_pose.x_abs, y_abs, z_abs)
//   ArduPilot: frame MAV_FRAME_BODY_FRD, position_valid = 0, r_B = R_thetaphi^T rho_V and
//              angle_x = atan2(r_B.y, r_B.z), angle_y = atan2(-r_B.x, r_B.z), distance = |r_B|
//              (AC_PrecLand_MAVLink rebuilds the line of sight as (-tan angle_y, tan angle_x, 1))

#include <cstdint>

#include "uavtrack/position_loop.hpp"
#include "uavtrack/status.hpp"
#include "uavtrack/types.hpp"

namespace uavtrack {

/// How a thrust in newtons maps onto the flight stack's normalised thrust.
struct ThrustMapping {
  Scalar nominal_mass_kg = Scalar(2.1);  ///< m-bar, the mass the outer loop assumes (kg), > 0
  Scalar hover_throttle = Scalar(0.5);   ///< normalised thrust that holds m-bar in hover, in (0, 1]

  [[nodiscard]] Check validate() const noexcept;
};

/// The attitude set-point of SET_ATTITUDE_TARGET.
struct AttitudeSetpoint {
  Vec4 q_wxyz = Vec4(1, 0, 0, 0);  ///< unit quaternion (w, x, y, z), FRD body to NED, w >= 0
  Scalar thrust = 0;                ///< normalised thrust in [0, 1]
  bool thrust_clamped = false;      ///< the thrust in newtons fell outside [0, m_bar g / t_hover]
};

/// Unit quaternion (w, x, y, z) of the ZYX Euler angles rpy = (roll, pitch, yaw) (rad): the
/// rotation R_IB = Rz(yaw) Ry(pitch) Rx(roll), on the hemisphere w >= 0.
Vec4 quaternion_from_euler(const Vec3& rpy) noexcept;

/// ZYX Euler angles (roll, pitch, yaw) of a quaternion (w, x, y, z), normalised first; pitch in
/// [-pi/2, pi/2], roll and yaw in (-pi, pi]. A zero or non-finite quaternion gives NaN.
Vec3 euler_from_quaternion(const Vec4& q_wxyz) noexcept;

/// t = u1 / (m_bar g) * t_hover, not clamped (the caller clamps to [0, 1]).
Scalar normalized_thrust(const ThrustMapping& mapping, Scalar thrust_N) noexcept;

/// The inverse: u1 = t / t_hover * m_bar g (N).
Scalar thrust_from_normalized(const ThrustMapping& mapping, Scalar thrust) noexcept;

/// The attitude set-point of a position-loop command (thrust_N and attitude_rad are used).
/// \return kOk; kInvalidArgument for invalid mapping parameters or a negative thrust;
///   kNonFinite for a NaN/inf thrust or angle (out untouched in both cases).
Status attitude_setpoint(const ThrustMapping& mapping, const PositionCommand& command,
                         AttitudeSetpoint& out) noexcept;

/// MAV_FRAME values used by LANDING_TARGET (MAVLink common.xml).
inline constexpr std::uint8_t kMavFrameLocalNed = 1;
inline constexpr std::uint8_t kMavFrameBodyFrd = 12;
/// LANDING_TARGET_TYPE_VISION_OTHER: a target found by vision that is not a fiducial marker.
inline constexpr std::uint8_t kLandingTargetVisionOther = 3;

/// The fields of one LANDING_TARGET message (the others: time_usec, target_num, size, q).
struct LandingTarget {
  std::uint8_t frame = kMavFrameLocalNed;  ///< MAV_FRAME of x, y, z (and of the angles)
  Scalar angle_x_rad = 0;    ///< angular offset of the target along the image x axis (rad)
  Scalar angle_y_rad = 0;    ///< angular offset along the image y axis (rad)
  Scalar distance_m = 0;     ///< distance from the camera to the target (m)
  Vec3 position_m = Vec3::Zero();  ///< x, y, z in `frame` (m); meaningful when position_valid
  bool position_valid = false;
  std::uint8_t type = kLandingTargetVisionOther;
};

/// LANDING_TARGET for PX4: the target's position in the local NED frame,
/// position_m = vehicle_position_I + R_psi rho_V, frame MAV_FRAME_LOCAL_NED, position_valid.
/// distance_m = |rho_V|; the angles are 0 (with position_valid PX4 reads only x, y, z).
/// \param rho_V target centroid relative to the UAV in V (m), rho_V.z = height > 0
/// \param yaw_rad vehicle yaw (rad); \param vehicle_position_I vehicle position, local NED (m)
/// \return kOk, kNonFinite (NaN/inf input) or kInvalidArgument (rho_V.z <= 0); out untouched.
Status landing_target_px4(const Vec3& rho_V, Scalar yaw_rad, const Vec3& vehicle_position_I,
                          LandingTarget& out) noexcept;

/// LANDING_TARGET for ArduPilot: line of sight in the body frame, MAV_FRAME_BODY_FRD,
/// angle_x = atan2(r_B.y, r_B.z), angle_y = atan2(-r_B.x, r_B.z), distance = |r_B| with
/// r_B = R_thetaphi^T rho_V, position_valid = 0 (ArduPilot then reads the angles).
/// \param rho_V target relative to the UAV in V (m); \param rpy vehicle attitude at the
/// frame's exposure (rad). \return kOk, kNonFinite, or kInvalidArgument when the target is not
/// below the camera (r_B.z <= 0); out untouched on failure.
Status landing_target_ardupilot(const Vec3& rho_V, const Vec3& rpy, LandingTarget& out) noexcept;

}  // namespace uavtrack
