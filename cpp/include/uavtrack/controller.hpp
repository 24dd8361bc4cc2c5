#pragma once
// The complete vision-based controller, step by step, as flight software calls it:
//
//   on each camera frame:  outer_loop_step()  = metrology (7)-(13) + velocity estimation
//                          (14)-(16) + gain-switching PD position loop (20)-(23), (43)
//   on each gyro sample:   attitude_step()    = gain-switching PD attitude loop (44)-(45)
//
// Both are pure functions of (parameters, measurements) -> command: no allocation, no
// exceptions, no hidden state; the caller holds the outer command between camera frames.

#include "uavtrack/attitude_loop.hpp"
#include "uavtrack/camera.hpp"
#include "uavtrack/metrology.hpp"
#include "uavtrack/position_loop.hpp"
#include "uavtrack/status.hpp"
#include "uavtrack/velocity_estimator.hpp"

namespace uavtrack {

/// Everything the controller is configured with (the paper's values by default).
struct ControllerParams {
  Camera camera{};
  MetrologyParams metrology{};
  VelocityEstimatorParams estimator{};
  PositionLoopParams position{};
  AttitudeLoopParams attitude{};

  /// First invalid field; Check::scope names the group ("camera", "metrology", ...).
  [[nodiscard]] Check validate() const noexcept;
};

/// One camera frame with the IMU and altimeter readings taken with it.
struct VisionInput {
  Points2 features_px;         ///< N x 2 target features in the real image (px)
  Points2 flow_px;             ///< N x 2 their measured optic flow (px/s)
  Vec3 rpy = Vec3::Zero();     ///< attitude (rad)
  Vec3 omega_B = Vec3::Zero(); ///< gyro body rates (rad/s)
  Scalar height_m = 0;         ///< altimeter: height of the camera above the target plane (m)
};

/// What one camera frame produced.
struct OuterLoopResult {
  Points2 virtual_rate_px;     ///< N x 2 virtual feature velocities (px/s)
  Metrology metrology{};
  VelocityEstimate velocity{};
  PositionCommand command{};
};

/// Metrology, velocity estimation and the position loop for one camera frame.
/// On failure (kTooFewFeatures, kCollinearFeatures, kRankDeficient, kBehindCamera,
/// kSingularAttitude, kNonFinite, kInvalidArgument) `out.command` is not updated: hold the
/// previous command. Parameters are assumed valid (check ControllerParams::validate() once).
Status outer_loop_step(const ControllerParams& params, const VisionInput& input,
                       OuterLoopResult& out) noexcept;

/// The attitude loop for one gyro sample, tracking the held outer-loop command.
Status attitude_step(const ControllerParams& params, const Vec3& rpy, const Vec3& omega_B,
                     const PositionCommand& command, TorqueCommand& out) noexcept;

}  // namespace uavtrack
