#pragma once
// The complete vision-based controller, step by step, as flight software calls it:
//
//   on each camera frame:  outer_loop_step()  = metrology (7)-(13) + velocity estimation
//                          (14)-(16) + gain-switching PD position loop (20)-(23), (43)
//   on each gyro sample:   attitude_step()    = gain-switching PD attitude loop (44)-(45)
//
// Both are pure functions of (parameters, measurements) -> command: no allocation, no
// exceptions, no hidden state; the caller holds the outer command between camera frames.
// Their running time is bounded: a fixed number of operations per feature, at most
// kMaxFeatures features, no iteration to convergence.
//
// Threads: the functions read only their arguments and write only their outputs, so any
// number of controllers (one ControllerParams and one set of outputs each, or a shared const
// ControllerParams) can run side by side on different threads without locks.
//
// Conventions: NED inertial frame I, FRD body frame B (= camera frame), ZYX Euler angles
// rpy = (roll, pitch, yaw) in rad, SI units, pixels for image quantities. See docs/cpp.md
// for a complete flight loop (cpp/examples/flight_loop.cpp).

#include "uavtrack/attitude_loop.hpp"
#include "uavtrack/camera.hpp"
#include "uavtrack/metrology.hpp"
#include "uavtrack/position_loop.hpp"
#include "uavtrack/status.hpp"
#include "uavtrack/velocity_estimator.hpp"
#include "uavtrack/visibility.hpp"

namespace uavtrack {

/// Everything the controller is configured with (the paper's values by default).
struct ControllerParams {
  Camera camera{};                      ///< intrinsics of the downward camera (paper section 5)
  MetrologyParams metrology{};          ///< observation circle: r_opt, sigma, height mode
  VelocityEstimatorParams estimator{};  ///< rank tolerance of the least-squares velocity
  PositionLoopParams position{};        ///< outer loop gains, nominal mass, yaw set-point, limits
  AttitudeLoopParams attitude{};        ///< inner loop gains, nominal inertia, torque limit
  ViewParams view{};                    ///< keep the target in view (off: the paper's outer loop; visibility.hpp)

  /// First invalid field; Check::scope names the group ("camera", "metrology", ...).
  [[nodiscard]] Check validate() const noexcept;
};

/// One camera frame with the IMU and altimeter readings taken with it (same instant).
struct VisionInput {
  /// N x 2 target features in the real image (px), 3 <= N <= kMaxFeatures, rows (u, n) with
  /// u along X_b and n along Y_b, origin at the image corner (principal point (u0, n0)).
  Points2 features_px;
  Points2 flow_px;             ///< N x 2 their measured optic flow, same rows (px/s)
  Vec3 rpy = Vec3::Zero();     ///< attitude, ZYX Euler (roll, pitch, yaw) of B in I (rad)
  Vec3 omega_B = Vec3::Zero(); ///< gyro body rates, FRD body frame (rad/s)
  Scalar height_m = 0;         ///< altimeter: height of the camera above the target plane (m), > 0
  /// M x 2 static ground features in the real image (px), same convention, M = 0 when none;
  /// NaN rows for points not seen. They give the velocity over ground (ground_velocity()).
  Points2 ground_px;
  Points2 ground_flow_px;      ///< M x 2 their optic flow (px/s)
};

/// What one camera frame produced. Valid only when outer_loop_step() returned kOk; on
/// failure `command` keeps its previous value and the other members may be partly written.
struct OuterLoopResult {
  Points2 virtual_rate_px;     ///< N x 2 virtual feature velocities (px/s), eq. (7) differentiated
  Metrology metrology{};       ///< centroid, radius, dxi (NED, m), z_d: eqs. (8)-(13)
  VelocityEstimate velocity{}; ///< dv (NED, m/s) with rank and conditioning: eqs. (14)-(16)
  PositionCommand command{};   ///< thrust u1 (N) and attitude set-point (rad): eqs. (20)-(23), (43)
};

/// Metrology, velocity estimation and the position loop for one camera frame: reprojects the
/// features and their flow to the virtual camera (7), measures the error state dxi (8)-(13),
/// estimates dv (14)-(16) and evaluates the gain-switching PD position loop (20)-(23) with the
/// thrust and attitude extraction (43).
/// \param[in]  params  controller configuration (assumed valid: check validate() once)
/// \param[in]  input   one camera frame with its IMU and altimeter samples (see VisionInput)
/// \param[out] out     everything the frame produced; out.command is what to fly
/// \return kOk, or on failure (out.command not updated: hold the previous command):
///   kTooFewFeatures (N < 3), kCollinearFeatures, kRankDeficient (the target's image is
///   degenerate), kBehindCamera (a feature ray points above the horizon), kSingularAttitude
///   (|cos pitch| ~ 0), kNonFinite (NaN/inf in an input), kInvalidArgument (height <= 0 or
///   row counts differ).
Status outer_loop_step(const ControllerParams& params, const VisionInput& input,
                       OuterLoopResult& out) noexcept;

/// The attitude loop for one gyro sample, tracking the held outer-loop command: the
/// gain-switching PD attitude loop (44)-(45) with omega_d = 0.
/// \param[in]  params   controller configuration (uses params.attitude)
/// \param[in]  rpy      attitude, ZYX Euler angles (rad)
/// \param[in]  omega_B  gyro body rates, FRD (rad/s)
/// \param[in]  command  the held outer-loop command; its attitude_rad is tracked (rad)
/// \param[out] out      body torque tau (N m, FRD) with the switching state
/// \return kOk, or kNonFinite on NaN/inf input (out untouched: hold the previous torque).
Status attitude_step(const ControllerParams& params, const Vec3& rpy, const Vec3& omega_B,
                     const PositionCommand& command, TorqueCommand& out) noexcept;

/// The vehicle's velocity over ground (NED, m/s) in out.delta_v_I: the least squares (14)-(16)
/// applied to the static ground features of `input` (the target velocity is 0 for the ground,
/// docs/model.md §10), with the same altimeter height (the ground is the target's plane).
/// Uses the finite rows of ground_px / ground_flow_px. Returns kOk, kTooFewFeatures (fewer than
/// 3 finite rows), kNonFinite, kSingularAttitude, kBehindCamera or kRankDeficient.
Status ground_velocity(const ControllerParams& params, const VisionInput& input, VelocityEstimate& out) noexcept;

}  // namespace uavtrack
