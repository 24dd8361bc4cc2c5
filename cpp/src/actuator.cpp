#include "uavtrack/actuator.hpp"

#include <algorithm>
#include <cmath>

namespace uavtrack {

Check RotorParams::validate() const noexcept {
  detail::Checker c;
  c.require(std::isfinite(thrust_coeff) && thrust_coeff > 0, "thrust_coeff", "finite and > 0", thrust_coeff)
      .require(std::isfinite(drag_coeff) && drag_coeff > 0, "drag_coeff", "finite and > 0", drag_coeff)
      .require(std::isfinite(arm_length_m) && arm_length_m > 0, "arm_length_m", "finite and > 0", arm_length_m)
      .require(std::isfinite(max_speed_rad_s) && max_speed_rad_s > 0, "max_speed_rad_s", "finite and > 0",
               max_speed_rad_s)
      .require(std::isfinite(time_constant_s) && time_constant_s >= 0, "time_constant_s", "finite and >= 0",
               time_constant_s);
  return c.result;
}

Check ActuatorParams::validate() const noexcept {
  if (model != ActuatorModel::kIdeal && model != ActuatorModel::kRotors) {
    return Check{Status::kInvalidArgument, "model", "0 (ideal) or 1 (rotors)",
                 static_cast<double>(static_cast<int>(model))};
  }
  return model == ActuatorModel::kRotors ? rotors.validate() : Check{};
}

Vec4 mix(const RotorParams& rotors, Scalar thrust_N, const Vec3& torque_Nm) noexcept {
  const Scalar b = rotors.thrust_coeff, bl = rotors.thrust_coeff * rotors.arm_length_m;
  const Scalar sum = thrust_N / b;                 // w1^2 + w2^2 + w3^2 + w4^2
  const Scalar yaw = torque_Nm.z() / rotors.drag_coeff;  // (w2^2 + w4^2) - (w1^2 + w3^2)
  const Scalar even = Scalar(0.5) * (sum + yaw);   // w2^2 + w4^2
  const Scalar odd = Scalar(0.5) * (sum - yaw);    // w1^2 + w3^2
  const Scalar roll = torque_Nm.x() / bl;          // w4^2 - w2^2
  const Scalar pitch = torque_Nm.y() / bl;         // w3^2 - w1^2
  const Vec4 squared(Scalar(0.5) * (odd - pitch), Scalar(0.5) * (even - roll),
                     Scalar(0.5) * (odd + pitch), Scalar(0.5) * (even + roll));
  const Scalar max_sq = rotors.max_speed_rad_s * rotors.max_speed_rad_s;
  return squared.cwiseMax(Scalar(0)).cwiseMin(max_sq).cwiseSqrt();
}

void rotor_wrench(const RotorParams& rotors, const Vec4& speeds_rad_s, Scalar& thrust_N,
                  Vec3& torque_Nm) noexcept {
  const Vec4 sq = speeds_rad_s.cwiseAbs2();
  const Scalar b = rotors.thrust_coeff, bl = rotors.thrust_coeff * rotors.arm_length_m;
  thrust_N = b * sq.sum();
  torque_Nm = Vec3(bl * (sq(3) - sq(1)), bl * (sq(2) - sq(0)),
                   rotors.drag_coeff * (sq(1) + sq(3) - sq(0) - sq(2)));
}

Vec4 motor_lag_step(const RotorParams& rotors, const Vec4& speeds_rad_s,
                    const Vec4& commanded_rad_s, Scalar dt_s) noexcept {
  if (!(rotors.time_constant_s > 0)) return commanded_rad_s;
  const Scalar keep = std::exp(-dt_s / rotors.time_constant_s);
  return commanded_rad_s + keep * (speeds_rad_s - commanded_rad_s);
}

}  // namespace uavtrack
