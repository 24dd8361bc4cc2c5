#include "uavtrack/quadrotor.hpp"

#include <cmath>

#include "uavtrack/frames.hpp"

namespace uavtrack {

Check VehicleParams::validate() const noexcept {
  detail::Checker c;
  c.require(std::isfinite(mass_kg) && mass_kg > 0, "mass_kg", "finite and > 0", mass_kg);
  for (int i = 0; i < 3; ++i) {
    static constexpr const char* kNames[3] = {"inertia_kgm2[0]", "inertia_kgm2[1]", "inertia_kgm2[2]"};
    c.require(std::isfinite(inertia_kgm2(i)) && inertia_kgm2(i) > 0, kNames[i], "finite and > 0",
              inertia_kgm2(i));
  }
  return c.result;
}

Check DisturbanceParams::validate() const noexcept {
  detail::Checker c;
  c.require(kind == DisturbanceKind::kNone || kind == DisturbanceKind::kPaperSinusoid ||
                kind == DisturbanceKind::kConstant,
            "kind", "0 (none), 1 (paper sinusoid) or 2 (constant)",
            static_cast<double>(static_cast<int>(kind)))
      .require(std::isfinite(force_scale), "force_scale", "finite", force_scale)
      .require(std::isfinite(torque_scale), "torque_scale", "finite", torque_scale)
      .require(constant_force_N.allFinite(), "constant_force_N", "finite", constant_force_N.sum())
      .require(constant_torque_Nm.allFinite(), "constant_torque_Nm", "finite", constant_torque_Nm.sum());
  return c.result;
}

void disturbance(const DisturbanceParams& params, Scalar t_s, Vec3& force_N,
                 Vec3& torque_Nm) noexcept {
  switch (params.kind) {
    case DisturbanceKind::kPaperSinusoid: {
      constexpr Scalar kPi = Scalar(3.14159265358979323846);
      const Scalar s2 = std::sin(2 * kPi * t_s), c1 = std::cos(kPi * t_s);
      force_N = params.force_scale * Scalar(0.5) * Vec3(s2, c1, -s2);
      torque_Nm = params.torque_scale * Scalar(0.01) * Vec3(-s2, -c1, s2);
      return;
    }
    case DisturbanceKind::kConstant:
      force_N = params.constant_force_N;
      torque_Nm = params.constant_torque_Nm;
      return;
    case DisturbanceKind::kNone:
      break;
  }
  force_N.setZero();
  torque_Nm.setZero();
}

Status rigid_body_derivative(const VehicleParams& vehicle, const RigidBodyState& state,
                             Scalar thrust_N, const Vec3& torque_Nm, const Vec3& force_dist_N,
                             const Vec3& torque_dist_Nm, RigidBodyState& derivative) noexcept {
  if (std::abs(std::cos(state.rpy.y())) < kMinCosPitch) return Status::kSingularAttitude;
  const Mat3 R_IB = rotation_from_euler(state.rpy);
  const Vec3& w = state.omega_B;
  const Vec3 Jw = vehicle.inertia_kgm2.cwiseProduct(w);
  derivative.position_I = state.velocity_I;
  derivative.velocity_I = (-thrust_N * R_IB.col(2) + force_dist_N) / vehicle.mass_kg +
                          Vec3(0, 0, kGravity);
  derivative.rpy = euler_rate_matrix(state.rpy) * w;
  derivative.omega_B = (-w.cross(Jw) + torque_Nm + torque_dist_Nm).cwiseQuotient(vehicle.inertia_kgm2);
  return Status::kOk;
}

namespace {

RigidBodyState add_scaled(const RigidBodyState& x, const RigidBodyState& dx, Scalar h) noexcept {
  RigidBodyState y;
  y.position_I = x.position_I + h * dx.position_I;
  y.velocity_I = x.velocity_I + h * dx.velocity_I;
  y.rpy = x.rpy + h * dx.rpy;
  y.omega_B = x.omega_B + h * dx.omega_B;
  return y;
}

}  // namespace

Status rk4_step(const VehicleParams& vehicle, const DisturbanceParams& dist, Scalar t_s,
                Scalar dt_s, Scalar thrust_N, const Vec3& torque_Nm,
                RigidBodyState& state) noexcept {
  RigidBodyState k1, k2, k3, k4;
  Vec3 F, T;
  const Scalar half = Scalar(0.5) * dt_s;
  disturbance(dist, t_s, F, T);
  Status s = rigid_body_derivative(vehicle, state, thrust_N, torque_Nm, F, T, k1);
  if (s != Status::kOk) return s;
  disturbance(dist, t_s + half, F, T);
  s = rigid_body_derivative(vehicle, add_scaled(state, k1, half), thrust_N, torque_Nm, F, T, k2);
  if (s != Status::kOk) return s;
  s = rigid_body_derivative(vehicle, add_scaled(state, k2, half), thrust_N, torque_Nm, F, T, k3);
  if (s != Status::kOk) return s;
  disturbance(dist, t_s + dt_s, F, T);
  s = rigid_body_derivative(vehicle, add_scaled(state, k3, dt_s), thrust_N, torque_Nm, F, T, k4);
  if (s != Status::kOk) return s;
  const Scalar w = dt_s / 6;
  RigidBodyState next;
  next.position_I = state.position_I + w * (k1.position_I + 2 * k2.position_I + 2 * k3.position_I + k4.position_I);
  next.velocity_I = state.velocity_I + w * (k1.velocity_I + 2 * k2.velocity_I + 2 * k3.velocity_I + k4.velocity_I);
  next.rpy = state.rpy + w * (k1.rpy + 2 * k2.rpy + 2 * k3.rpy + k4.rpy);
  next.omega_B = state.omega_B + w * (k1.omega_B + 2 * k2.omega_B + 2 * k3.omega_B + k4.omega_B);
  if (!next.position_I.allFinite() || !next.velocity_I.allFinite() || !next.rpy.allFinite() ||
      !next.omega_B.allFinite()) {
    return Status::kDiverged;
  }
  if (std::abs(std::cos(next.rpy.y())) < kMinCosPitch) return Status::kSingularAttitude;
  next.rpy.x() = wrap_angle(next.rpy.x());  // roll and yaw kept in (-pi, pi]
  next.rpy.z() = wrap_angle(next.rpy.z());
  state = next;
  return Status::kOk;
}

}  // namespace uavtrack
