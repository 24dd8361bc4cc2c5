#pragma once
// The gain-switching PD attitude loop (paper eqs. (44)-(45), sign fixed per docs/model.md §9
// item 2):
//
//   dPhi = Phi - Phi_d (yaw difference wrapped to (-pi, pi]),  dw = omega - omega_d, omega_d = 0
//   s' = k'_P dPhi + k'_D dw                                                     (45)
//   tau = omega x (J omega) - K'_P J dPhi - K'_D J dw - K'_eps n(eps', s')      (44), J nominal
// The traditional PD baseline drops the K'_eps n' term.

#include <limits>

#include "uavtrack/status.hpp"
#include "uavtrack/switching.hpp"
#include "uavtrack/types.hpp"

namespace uavtrack {

/// Attitude-loop parameters. Defaults: the paper's Table 1 (docs/model.md §7).
struct AttitudeLoopParams {
  Scalar k_P = 8;                ///< k'_P: weight of dPhi in s' (45), > 0
  Scalar k_D = 4;                ///< k'_D: weight of d(omega) in s' (45), > 0
  Scalar epsilon = Scalar(0.3);  ///< eps': boundary-layer width of n(eps', s') (units of s'), > 0
  Scalar k_eps = 1;  ///< bounding scalar of condition (49); used by check_gains() only
  Vec3 K_P = Vec3(10, 10, 10);  ///< diagonal (1/s^2)
  Vec3 K_D = Vec3(5, 5, 5);     ///< diagonal (1/s)
  /// Diagonal (N m); the paper's K'_eps = k'_eps J-bar with k'_eps = 1.
  Vec3 K_eps_Nm = Vec3(Scalar(0.0081), Scalar(0.0081), Scalar(0.0142));
  Vec3 nominal_inertia_kgm2 = Vec3(Scalar(0.0081), Scalar(0.0081), Scalar(0.0142));  ///< J-bar
  SwitchingFunction switching = SwitchingFunction::kVector;
  bool robust = true;  ///< false: traditional PD
  Scalar max_torque_Nm = std::numeric_limits<Scalar>::infinity();  ///< per-axis |tau_i| limit

  [[nodiscard]] Check validate() const noexcept;
};

/// What the attitude loop commands, plus its internals for logging.
struct TorqueCommand {
  Vec3 torque_Nm = Vec3::Zero(); ///< tau = (u2, u3, u4), FRD body frame (N m), after max_torque_Nm
  Vec3 s = Vec3::Zero();         ///< s' of eq. (45)
  bool inside_boundary = false;  ///< |s'| < eps'
};

/// One evaluation of the attitude loop (44)-(45) for attitude rpy (ZYX Euler, rad), body rates
/// omega_B (FRD, rad/s) and the commanded attitude rpy_cmd (rad). Parameters are assumed valid
/// (AttitudeLoopParams::validate()). Returns kOk, or kNonFinite on NaN/inf input (out untouched).
Status attitude_loop(const AttitudeLoopParams& params, const Vec3& rpy, const Vec3& omega_B,
                     const Vec3& rpy_cmd, TorqueCommand& out) noexcept;

}  // namespace uavtrack
