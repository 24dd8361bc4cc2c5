#pragma once
// Actuators: the paper's ideal actuator, or the rotor model of eq. (4) with a mixer,
// rotor-speed saturation and a first-order motor lag (docs/model.md §2).
//
//   u1 = b (w1^2 + w2^2 + w3^2 + w4^2)        rotor 1 aft, 3 forward (on X_b),
//   u2 = b l (w4^2 - w2^2)                     rotor 2 right, 4 left (on Y_b),
//   u3 = b l (w3^2 - w1^2)                     rotors 1, 3 turn one way, 2, 4 the other
//   u4 = d (w2^2 + w4^2 - w1^2 - w3^2)         (the paper's "+ w3^2" typo fixed)
//
// The paper gives no b, d, l: the defaults are those of a 2.2 kg, 0.5 m quadrotor with
// 12-13 inch propellers (hover near 740 rad/s, thrust-to-weight about 2.6).

#include "uavtrack/status.hpp"
#include "uavtrack/types.hpp"

namespace uavtrack {

/// Which actuator the simulation uses between the commands and the plant.
enum class ActuatorModel : int {
  kIdeal = 0,  ///< commanded thrust and torques act directly (the paper)
  kRotors = 1, ///< rotor model (4): mixer, saturation, motor lag
};

/// Rotor model of eq. (4) (defaults: see the file comment).
struct RotorParams {
  Scalar thrust_coeff = Scalar(1.0e-5);     ///< b (N s^2 / rad^2)
  Scalar drag_coeff = Scalar(1.6e-7);       ///< d (N m s^2 / rad^2)
  Scalar arm_length_m = Scalar(0.25);       ///< l (m)
  Scalar max_speed_rad_s = Scalar(1200);    ///< rotor-speed saturation (rad/s)
  Scalar time_constant_s = Scalar(0.02);    ///< first-order motor lag (s); 0 = none

  [[nodiscard]] Check validate() const noexcept;
};

/// Actuator of the simulation (SimulationParams::actuator).
struct ActuatorParams {
  ActuatorModel model = ActuatorModel::kIdeal;  ///< kIdeal: the paper's
  RotorParams rotors{};                         ///< used with kRotors

  [[nodiscard]] Check validate() const noexcept;
};

/// Rotor speeds (rad/s, rotors 1-4 as above) that realise thrust u1 (N) and body torques tau
/// (FRD, N m), each clamped to [0, max_speed]: the inverse of eq. (4) followed by saturation.
/// A speed at 0 or at max_speed_rad_s means the wrench could not be realised exactly.
Vec4 mix(const RotorParams& rotors, Scalar thrust_N, const Vec3& torque_Nm) noexcept;

/// Thrust (N) and torques (N m) produced by rotor speeds (rad/s), eq. (4).
void rotor_wrench(const RotorParams& rotors, const Vec4& speeds_rad_s, Scalar& thrust_N,
                  Vec3& torque_Nm) noexcept;

/// Advances the rotor speeds toward the commanded ones over dt (s) with the exact solution of
/// the first-order lag (an immediate jump when time_constant_s = 0).
Vec4 motor_lag_step(const RotorParams& rotors, const Vec4& speeds_rad_s,
                    const Vec4& commanded_rad_s, Scalar dt_s) noexcept;

}  // namespace uavtrack
