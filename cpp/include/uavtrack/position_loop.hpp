#pragma once
// The gain-switching PD position loop (paper eqs. (20)-(23), docs/model.md §5) and the thrust
// and attitude extraction (43).
//
//   s = k_P dxi + k_D dv                                          (23)
//   F = -m g e3 - m K_P dxi - m K_D dv - K_eps n(eps, s)          (20), m = nominal mass
//   u = -F;  u1 = |u|,  phi_d = asin((u_x sin psi_d - u_y cos psi_d) / u1),
//   theta_d = atan2(u_x cos psi_d + u_y sin psi_d, u_z)           (43)
// with dxi, dv the inertial (NED) error state, UAV minus desired. The traditional PD baseline
// is the same law without the K_eps n term. Before (43), u_z is clamped to >= min_vertical_N,
// the horizontal part to the tilt limit and |u| to the thrust limit.

#include <limits>

#include "uavtrack/status.hpp"
#include "uavtrack/switching.hpp"
#include "uavtrack/types.hpp"

namespace uavtrack {

/// Position-loop parameters. Defaults: the paper's Table 1 (docs/model.md §7).
struct PositionLoopParams {
  Scalar k_P = 1;                 ///< weight of dxi in s = k_P dxi + k_D dv (23) (1/s^2 scale), > 0
  Scalar k_D = Scalar(1.44);      ///< weight of dv in s (23), > 0
  Scalar epsilon = Scalar(0.1);   ///< boundary-layer width of n(eps, s)
  Scalar k_eps = Scalar(0.3);     ///< bounding scalar of condition (26); used by check_gains() only
  Vec3 K_P = Vec3(Scalar(1.2), Scalar(1.2), Scalar(1.3));  ///< diagonal (1/s^2)
  Vec3 K_D = Vec3(Scalar(1.5), Scalar(1.5), Scalar(1.6));  ///< diagonal (1/s)
  Vec3 K_eps_N = Scalar(2.1) * Vec3(Scalar(0.3), Scalar(0.3), Scalar(0.5));  ///< diagonal (N)
  Scalar nominal_mass_kg = Scalar(2.1);   ///< m-bar
  SwitchingFunction switching = SwitchingFunction::kVector;
  bool robust = true;                     ///< false: traditional PD (no K_eps n term)
  Scalar yaw_setpoint_rad = Scalar(0.2);  ///< psi_d
  Scalar max_thrust_N = std::numeric_limits<Scalar>::infinity();  ///< |u| limit
  Scalar max_tilt_rad = Scalar(1.4);      ///< limit on the angle between u and e3 (< pi/2)
  Scalar min_vertical_N = Scalar(0.1 * 2.1 * 9.81);  ///< u_z >= this (> 0) before (43)

  [[nodiscard]] Check validate() const noexcept;
};

/// What the position loop commands, plus its internals for logging.
struct PositionCommand {
  Scalar thrust_N = 0;                  ///< u1 (N)
  Vec3 attitude_rad = Vec3::Zero();     ///< (phi_d, theta_d, psi_d) (rad)
  Vec3 force_I_N = Vec3::Zero();        ///< F of eq. (20) before limits, NED (N)
  Vec3 s = Vec3::Zero();                ///< s of eq. (23)
  bool inside_boundary = false;         ///< |s| < eps
  bool limited = false;                 ///< a thrust or tilt limit was active
  Scalar view_scale = 1;                ///< factor on the horizontal force kept the target in view (1: none; visibility.hpp)
};

/// The force F of eq. (20) (NED, N) and s of eq. (23) for an error state (no limits).
Vec3 position_force(const PositionLoopParams& params, const Vec3& delta_xi_I, const Vec3& delta_v_I,
                    Vec3& s) noexcept;

/// u = -F after the limits (u_z >= min_vertical_N, tilt, thrust), with u1 = |u| (N); `limited`
/// says whether one acted.
Vec3 limited_thrust_vector(const PositionLoopParams& params, const Vec3& force_I_N, Scalar& u1,
                           bool& limited) noexcept;

/// The limits and the extraction (43) for a force F (N, NED) with its s; kNonFinite on overflow
/// (out untouched). `thrust_vector`, when given, receives u = -F after the limits (N).
Status command_from_force(const PositionLoopParams& params, const Vec3& force_I_N, const Vec3& s,
                          PositionCommand& out, Vec3* thrust_vector = nullptr) noexcept;

/// One evaluation of the position loop (20)-(23), (43) for the error state delta_xi_I (m) and
/// delta_v_I (m/s), both NED, UAV minus desired. Parameters are assumed valid
/// (PositionLoopParams::validate()). Returns kOk, or kNonFinite on NaN/inf errors (out
/// untouched).
Status position_loop(const PositionLoopParams& params, const Vec3& delta_xi_I,
                     const Vec3& delta_v_I, PositionCommand& out) noexcept;

}  // namespace uavtrack
