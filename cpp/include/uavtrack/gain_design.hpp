#pragma once
// Gain design from the desired convergence rate (paper eqs. (28), (32), (50)), the Lyapunov
// function of Theorem 1 (30)-(31), and a check of the gain conditions (26)-(27), (48)-(49)
// for given uncertainty bounds (docs/model.md §5).

#include <array>

#include "uavtrack/attitude_loop.hpp"
#include "uavtrack/position_loop.hpp"
#include "uavtrack/quadrotor.hpp"
#include "uavtrack/types.hpp"

namespace uavtrack {

/// k_P = 2 alpha^2, k_D = 2 alpha (28)/(50), k_L = 4 alpha^3 (32).
struct ConvergenceGains {
  Scalar k_P = 0;
  Scalar k_D = 0;
  Scalar k_L = 0;
};

/// Gains for a desired convergence rate alpha > 0 (1/s).
ConvergenceGains gains_from_convergence_rate(Scalar alpha) noexcept;

/// V = 1/2 e^T A e, A = [[k_L I, k_P I], [k_P I, k_D I]], e = (dxi, dv) (30)-(31).
Scalar lyapunov_value(const ConvergenceGains& gains, const Vec3& delta_xi,
                      const Vec3& delta_v) noexcept;

/// Bounds on what the controllers do not know.
struct UncertaintyBounds {
  Scalar mass_error_kg = Scalar(0.145);            ///< c_m >= |m - m-bar|
  Vec3 true_inertia_kgm2 = Vec3(Scalar(0.0096), Scalar(0.0098), Scalar(0.016));  ///< J (diagonal)
  Scalar max_force_N = 0;                          ///< max |F_d|
  Scalar max_torque_Nm = 0;                        ///< max |tau_d|
  Scalar max_target_accel_mps2 = 0;                ///< max |dv_t/dt|
  Scalar max_position_error_m = 0;                 ///< |dxi| bound for the P mismatch term of h
  Scalar max_velocity_error_mps = 0;               ///< |dv| bound for the D mismatch term of h
  Scalar max_attitude_error_rad = 0;               ///< |dPhi| bound for h'
  Scalar max_rate_rad_s = 0;                       ///< |omega| bound for h'
};

/// Largest |F_d(t)| (N) and |tau_d(t)| (N m) of a disturbance model.
void disturbance_bounds(const DisturbanceParams& params, Scalar& max_force_N,
                        Scalar& max_torque_Nm) noexcept;

/// One inequality lhs >= rhs of the paper's gain conditions.
struct GainCondition {
  const char* equation = "";   ///< "(26a)", ...
  const char* description = "";
  double lhs = 0;
  double rhs = 0;
  bool satisfied = false;
};

/// All conditions (26a), (26b), (27a), (27b), (48a), (48b), (49a), (49b).
struct GainCheckReport {
  std::array<GainCondition, 8> conditions{};
  bool all_satisfied = false;
};

/// Checks the paper's conditions for diagonal gains, per axis (the worst axis counts):
///   (26a) min_i K_eps,i / (m + c_m) >= k_eps          (26b) k_eps >= |h|max / (m + c_m)
///   (27a) min_i K_P,i m / (m + c_m) >= k_P            (27b) the same for K_D, k_D
///   (48a) min_i K'_P,i J_i / lambda_max(J) >= k'_P    (48b) the same for K'_D, k'_D
///   (49a) min_i K'_eps,i / lambda_max(J) >= k'_eps    (49b) k'_eps >= |h'|max / lambda_min(J)
/// with m the nominal mass, J-bar the nominal and J the true inertia, and
///   |h|max  = c_m (max K_P |dxi| + max K_D |dv| + g) + max|F_d| + (m + c_m) max|a_t|  (25)
///   |h'|max = max K'_P |dJ| |dPhi| + max K'_D |dJ| |w| + |dJ| |w|^2 + max|tau_d|       (47)
GainCheckReport check_gains(const PositionLoopParams& position, const AttitudeLoopParams& attitude,
                            const UncertaintyBounds& bounds) noexcept;

}  // namespace uavtrack
