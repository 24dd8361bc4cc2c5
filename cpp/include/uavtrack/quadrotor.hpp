#pragma once
// The quadrotor plant (paper eqs. (1)-(3), docs/model.md §2): rigid-body dynamics with
// disturbances, integrated with a fixed-step RK4.
//
//   xi_dot = v
//   m v_dot = -u1 R_IB e3 + m g e3 + F_d(t)                    (1)
//   Phi_dot = W(Phi) omega                                     (2), (3)
//   J omega_dot = -omega x (J omega) + tau + tau_d(t)
// NED inertial frame, FRD body frame, Euler angles integrated as in the paper.

#include "uavtrack/status.hpp"
#include "uavtrack/types.hpp"

namespace uavtrack {

/// True physical parameters of the vehicle (the controllers know only nominal ones).
/// Default mass: 2.245 kg, the mismatch implied by the paper's Table 2 (docs/model.md §9 item 5).
struct VehicleParams {
  Scalar mass_kg = Scalar(2.245);
  Vec3 inertia_kgm2 = Vec3(Scalar(0.0096), Scalar(0.0098), Scalar(0.016));  ///< diagonal of J

  [[nodiscard]] Check validate() const noexcept;
};

/// State of the rigid body.
struct RigidBodyState {
  Vec3 position_I = Vec3::Zero();  ///< xi, NED (m)
  Vec3 velocity_I = Vec3::Zero();  ///< v, NED (m/s)
  Vec3 rpy = Vec3::Zero();         ///< Phi = (roll, pitch, yaw) (rad)
  Vec3 omega_B = Vec3::Zero();     ///< body rates (rad/s)
};

/// Shape of the external disturbance.
enum class DisturbanceKind : int {
  kNone = 0,
  kPaperSinusoid = 1,  ///< F_d = 0.5 [sin 2pi t, cos pi t, -sin 2pi t] N, tau_d = 0.01 [...] N m
  kConstant = 2,       ///< constant force and torque (e.g. steady wind)
};

/// External force (NED, N) and torque (body, N m) acting on the vehicle.
struct DisturbanceParams {
  DisturbanceKind kind = DisturbanceKind::kPaperSinusoid;
  Scalar force_scale = 1;   ///< multiplies the paper's force amplitude (0.5 N)
  Scalar torque_scale = 1;  ///< multiplies the paper's torque amplitude (0.01 N m)
  Vec3 constant_force_N = Vec3::Zero();
  Vec3 constant_torque_Nm = Vec3::Zero();

  [[nodiscard]] Check validate() const noexcept;
};

/// Disturbance force F_d(t) (NED, N) and torque tau_d(t) (body, N m).
void disturbance(const DisturbanceParams& params, Scalar t_s, Vec3& force_N,
                 Vec3& torque_Nm) noexcept;

/// Time derivative of the state, eqs. (1)-(3), for thrust u1 (N, along -Z_b), body torque tau
/// (FRD, N m), disturbance force (NED, N) and disturbance torque (FRD, N m). The derivative's
/// fields hold (xi_dot, v_dot, Phi_dot, omega_dot). Returns kSingularAttitude at
/// |cos(pitch)| < kMinCosPitch (derivative untouched), else kOk.
Status rigid_body_derivative(const VehicleParams& vehicle, const RigidBodyState& state,
                             Scalar thrust_N, const Vec3& torque_Nm, const Vec3& force_dist_N,
                             const Vec3& torque_dist_Nm, RigidBodyState& derivative) noexcept;

/// One RK4 step of length dt (s) from time t (s) with the thrust (N) and body torque (N m)
/// held and the disturbance evaluated at the stage times (the "world" of a software-in-the-loop
/// test: see cpp/examples/flight_loop.cpp). Returns kOk, kSingularAttitude, or kDiverged for a
/// non-finite result; `state` is left unchanged on failure.
Status rk4_step(const VehicleParams& vehicle, const DisturbanceParams& dist, Scalar t_s,
                Scalar dt_s, Scalar thrust_N, const Vec3& torque_Nm,
                RigidBodyState& state) noexcept;

}  // namespace uavtrack
