#include "uavtrack/gain_design.hpp"

#include <cmath>

namespace uavtrack {

ConvergenceGains gains_from_convergence_rate(Scalar alpha) noexcept {
  return ConvergenceGains{2 * alpha * alpha, 2 * alpha, 4 * alpha * alpha * alpha};
}

Scalar lyapunov_value(const ConvergenceGains& gains, const Vec3& delta_xi,
                      const Vec3& delta_v) noexcept {
  return Scalar(0.5) * (gains.k_L * delta_xi.squaredNorm() + 2 * gains.k_P * delta_xi.dot(delta_v) +
                        gains.k_D * delta_v.squaredNorm());
}

void disturbance_bounds(const DisturbanceParams& params, Scalar& max_force_N,
                        Scalar& max_torque_Nm) noexcept {
  switch (params.kind) {
    case DisturbanceKind::kPaperSinusoid: {
      // |(sin 2pi t, cos pi t, -sin 2pi t)|^2 = 9c - 8c^2 with c = cos^2(pi t): max 81/32.
      const Scalar peak = std::sqrt(Scalar(81) / Scalar(32));
      max_force_N = std::abs(params.force_scale) * Scalar(0.5) * peak;
      max_torque_Nm = std::abs(params.torque_scale) * Scalar(0.01) * peak;
      return;
    }
    case DisturbanceKind::kConstant:
      max_force_N = params.constant_force_N.norm();
      max_torque_Nm = params.constant_torque_Nm.norm();
      return;
    case DisturbanceKind::kNone:
      break;
  }
  max_force_N = 0;
  max_torque_Nm = 0;
}

GainCheckReport check_gains(const PositionLoopParams& position, const AttitudeLoopParams& attitude,
                            const UncertaintyBounds& bounds) noexcept {
  const Scalar m = position.nominal_mass_kg;
  const Scalar m_upper = m + bounds.mass_error_kg;
  const Scalar h_max = bounds.mass_error_kg * (position.K_P.maxCoeff() * bounds.max_position_error_m +
                                               position.K_D.maxCoeff() * bounds.max_velocity_error_mps +
                                               kGravity) +
                       bounds.max_force_N + m_upper * bounds.max_target_accel_mps2;

  const Vec3& J = bounds.true_inertia_kgm2;
  const Vec3& J_bar = attitude.nominal_inertia_kgm2;
  const Scalar dJ = (J_bar - J).cwiseAbs().maxCoeff();
  const Scalar w = bounds.max_rate_rad_s;
  const Scalar h_att_max = attitude.K_P.maxCoeff() * dJ * bounds.max_attitude_error_rad +
                           attitude.K_D.maxCoeff() * dJ * w + dJ * w * w + bounds.max_torque_Nm;

  GainCheckReport r;
  auto set = [](GainCondition& c, const char* eq, const char* what, double lhs, double rhs) {
    c = GainCondition{eq, what, lhs, rhs, lhs >= rhs};
  };
  set(r.conditions[0], "(26a)", "min K_eps / (m + c_m) >= k_eps",
      position.K_eps_N.minCoeff() / m_upper, position.k_eps);
  set(r.conditions[1], "(26b)", "k_eps >= |h|max / (m + c_m)", position.k_eps, h_max / m_upper);
  set(r.conditions[2], "(27a)", "min K_P m / (m + c_m) >= k_P", position.K_P.minCoeff() * m / m_upper,
      position.k_P);
  set(r.conditions[3], "(27b)", "min K_D m / (m + c_m) >= k_D", position.K_D.minCoeff() * m / m_upper,
      position.k_D);
  set(r.conditions[4], "(48a)", "min K'_P J-bar / lambda_max(J) >= k'_P",
      attitude.K_P.cwiseProduct(J_bar).minCoeff() / J.maxCoeff(), attitude.k_P);
  set(r.conditions[5], "(48b)", "min K'_D J-bar / lambda_max(J) >= k'_D",
      attitude.K_D.cwiseProduct(J_bar).minCoeff() / J.maxCoeff(), attitude.k_D);
  set(r.conditions[6], "(49a)", "min K'_eps / lambda_max(J) >= k'_eps",
      attitude.K_eps_Nm.minCoeff() / J.maxCoeff(), attitude.k_eps);
  set(r.conditions[7], "(49b)", "k'_eps >= |h'|max / lambda_min(J)", attitude.k_eps,
      h_att_max / J.minCoeff());
  r.all_satisfied = true;
  for (const auto& c : r.conditions) r.all_satisfied = r.all_satisfied && c.satisfied;
  return r;
}

}  // namespace uavtrack
