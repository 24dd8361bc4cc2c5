#include "uavtrack/position_loop.hpp"

#include <algorithm>
#include <cmath>

namespace uavtrack {

Check PositionLoopParams::validate() const noexcept {
  detail::Checker c;
  detail::require_pd_gains(c, k_P, k_D, epsilon, k_eps, K_P, K_D)
      .require(K_eps_N.allFinite() && (K_eps_N.array() >= 0).all(), "K_eps_N", "finite and >= 0",
               K_eps_N.minCoeff())
      .require(std::isfinite(nominal_mass_kg) && nominal_mass_kg > 0, "nominal_mass_kg",
               "finite and > 0", nominal_mass_kg)
      .require(switching == SwitchingFunction::kVector || switching == SwitchingFunction::kAxis,
               "switching", "0 (vector) or 1 (axis)", static_cast<double>(static_cast<int>(switching)))
      .require(std::isfinite(yaw_setpoint_rad), "yaw_setpoint_rad", "finite", yaw_setpoint_rad)
      .require(max_thrust_N > 0, "max_thrust_N", "> 0 (inf for none)", max_thrust_N)
      .require(std::isfinite(max_tilt_rad) && max_tilt_rad > 0 && max_tilt_rad < Scalar(1.5707963),
               "max_tilt_rad", "in (0, pi/2)", max_tilt_rad)
      .require(std::isfinite(min_vertical_N) && min_vertical_N > 0, "min_vertical_N",
               "finite and > 0", min_vertical_N);
  return c.result;
}

Vec3 position_force(const PositionLoopParams& params, const Vec3& delta_xi_I, const Vec3& delta_v_I,
                    Vec3& s) noexcept {
  const Scalar m = params.nominal_mass_kg;
  s = params.k_P * delta_xi_I + params.k_D * delta_v_I;
  Vec3 F = Vec3(0, 0, -m * kGravity) - m * params.K_P.cwiseProduct(delta_xi_I) -
           m * params.K_D.cwiseProduct(delta_v_I);
  if (params.robust) {
    F -= params.K_eps_N.cwiseProduct(switching_function(params.switching, params.epsilon, s));
  }
  return F;
}

Vec3 limited_thrust_vector(const PositionLoopParams& params, const Vec3& force_I_N, Scalar& u1,
                           bool& limited) noexcept {
  Vec3 u = -force_I_N;
  limited = false;
  if (u.z() < params.min_vertical_N) {
    u.z() = params.min_vertical_N;
    limited = true;
  }
  const Scalar horizontal = u.head<2>().norm();
  const Scalar max_horizontal = u.z() * std::tan(params.max_tilt_rad);
  if (horizontal > max_horizontal) {
    u.head<2>() *= max_horizontal / horizontal;
    limited = true;
  }
  u1 = u.norm();
  if (u1 > params.max_thrust_N) {
    u *= params.max_thrust_N / u1;
    u1 = params.max_thrust_N;
    limited = true;
  }
  return u;
}

Status command_from_force(const PositionLoopParams& params, const Vec3& F, const Vec3& s,
                          PositionCommand& out, Vec3* thrust_vector) noexcept {
  bool limited = false;
  Scalar u1 = 0;
  const Vec3 u = limited_thrust_vector(params, F, u1, limited);
  if (thrust_vector != nullptr) *thrust_vector = u;
  const Scalar psi = params.yaw_setpoint_rad;
  const Scalar c = std::cos(psi), sn = std::sin(psi);
  const Scalar sin_phi = std::clamp((u.x() * sn - u.y() * c) / u1, Scalar(-1), Scalar(1));
  const Vec3 attitude(std::asin(sin_phi), std::atan2(u.x() * c + u.y() * sn, u.z()), psi);
  if (!std::isfinite(u1) || !attitude.allFinite() || !F.allFinite()) {
    return Status::kNonFinite;  // overflow: keep the last command
  }
  out.thrust_N = u1;
  out.attitude_rad = attitude;
  out.force_I_N = F;
  out.s = s;
  out.inside_boundary = inside_boundary_layer(params.switching, params.epsilon, s);
  out.limited = limited;
  out.view_scale = 1;
  return Status::kOk;
}

Status position_loop(const PositionLoopParams& params, const Vec3& delta_xi_I,
                     const Vec3& delta_v_I, PositionCommand& out) noexcept {
  if (!delta_xi_I.allFinite() || !delta_v_I.allFinite()) return Status::kNonFinite;
  Vec3 s;
  const Vec3 F = position_force(params, delta_xi_I, delta_v_I, s);
  return command_from_force(params, F, s, out);  // limits, then eq. (43)
}

}  // namespace uavtrack
