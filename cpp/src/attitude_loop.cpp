#include "uavtrack/attitude_loop.hpp"

#include <cmath>

#include "uavtrack/frames.hpp"

namespace uavtrack {

Check AttitudeLoopParams::validate() const noexcept {
  detail::Checker c;
  detail::require_pd_gains(c, k_P, k_D, epsilon, k_eps, K_P, K_D)
      .require(K_eps_Nm.allFinite() && (K_eps_Nm.array() >= 0).all(), "K_eps_Nm",
               "finite and >= 0", K_eps_Nm.minCoeff())
      .require(nominal_inertia_kgm2.allFinite() && (nominal_inertia_kgm2.array() > 0).all(),
               "nominal_inertia_kgm2", "finite and > 0", nominal_inertia_kgm2.minCoeff())
      .require(switching == SwitchingFunction::kVector || switching == SwitchingFunction::kAxis,
               "switching", "0 (vector) or 1 (axis)", static_cast<double>(static_cast<int>(switching)))
      .require(max_torque_Nm > 0, "max_torque_Nm", "> 0 (inf for none)", max_torque_Nm);
  return c.result;
}

Status attitude_loop(const AttitudeLoopParams& params, const Vec3& rpy, const Vec3& omega_B,
                     const Vec3& rpy_cmd, TorqueCommand& out) noexcept {
  if (!rpy.allFinite() || !omega_B.allFinite() || !rpy_cmd.allFinite()) return Status::kNonFinite;
  Vec3 d_phi = rpy - rpy_cmd;
  d_phi.z() = wrap_angle(d_phi.z());
  const Vec3& d_omega = omega_B;  // omega_d = 0
  const Vec3& J = params.nominal_inertia_kgm2;
  const Vec3 s = params.k_P * d_phi + params.k_D * d_omega;
  Vec3 tau = omega_B.cross(J.cwiseProduct(omega_B)) - params.K_P.cwiseProduct(J.cwiseProduct(d_phi)) -
             params.K_D.cwiseProduct(J.cwiseProduct(d_omega));
  if (params.robust) {
    tau -= params.K_eps_Nm.cwiseProduct(switching_function(params.switching, params.epsilon, s));
  }
  if (!tau.allFinite()) return Status::kNonFinite;  // overflow: keep the last command
  out.torque_Nm = tau.cwiseMax(-params.max_torque_Nm).cwiseMin(params.max_torque_Nm);
  out.s = s;
  out.inside_boundary = inside_boundary_layer(params.switching, params.epsilon, s);
  return Status::kOk;
}

}  // namespace uavtrack
