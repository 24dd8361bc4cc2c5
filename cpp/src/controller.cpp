#include "uavtrack/controller.hpp"

#include <cmath>

#include "kernels.hpp"
#include "uavtrack/frames.hpp"
#include "uavtrack/virtual_camera.hpp"

namespace uavtrack {

Check ControllerParams::validate() const noexcept {
  const Check checks[] = {detail::in_scope(camera.validate(), "camera"),
                          detail::in_scope(metrology.validate(), "metrology"),
                          detail::in_scope(estimator.validate(), "estimator"),
                          detail::in_scope(position.validate(), "position"),
                          detail::in_scope(attitude.validate(), "attitude")};
  for (const Check& c : checks) {
    if (!c.ok()) return c;
  }
  return Check{};
}

Status outer_loop_step(const ControllerParams& params, const VisionInput& input,
                       OuterLoopResult& out) noexcept {
  const Eigen::Index n = input.features_px.rows();
  if (n < 3) return Status::kTooFewFeatures;
  if (input.flow_px.rows() != n) return Status::kInvalidArgument;
  // Every input checked once here; the kernels below then skip their own checks.
  if (!input.features_px.allFinite() || !input.flow_px.allFinite() || !input.rpy.allFinite() ||
      !input.omega_B.allFinite() || !std::isfinite(input.height_m)) {
    return Status::kNonFinite;
  }
  if (!(input.height_m > 0)) return Status::kInvalidArgument;
  const Scalar sin_roll = std::sin(input.rpy.x()), cos_roll = std::cos(input.rpy.x());
  const Scalar sin_pitch = std::sin(input.rpy.y()), cos_pitch = std::cos(input.rpy.y());
  if (std::abs(cos_pitch) < kMinCosPitch) return Status::kSingularAttitude;
  const Vec3 rpy_rate =
      detail::euler_rates_from_trig(sin_roll, cos_roll, sin_pitch, cos_pitch, input.omega_B);
  Points2 v_px;
  int bad = -1;
  Status status = detail::virtual_velocities_kernel(
      params.camera, input.features_px, input.flow_px, sin_roll, cos_roll, sin_pitch, cos_pitch,
      rpy_rate.x(), rpy_rate.y(), v_px, out.virtual_rate_px, &bad);
  if (status != Status::kOk) return status;
  const Scalar cos_yaw = std::cos(input.rpy.z()), sin_yaw = std::sin(input.rpy.z());
  status = detail::metrology_kernel(params.camera, params.metrology, v_px, input.height_m, cos_yaw,
                                    sin_yaw, out.metrology);
  if (status != Status::kOk) return status;
  status = detail::velocity_kernel(params.camera, params.estimator, v_px, out.virtual_rate_px,
                                   input.height_m, cos_yaw, sin_yaw, rpy_rate.z(), out.velocity);
  if (status != Status::kOk) return status;
  return position_loop(params.position, out.metrology.delta_xi_I, out.velocity.delta_v_I,
                       out.command);
}

Status attitude_step(const ControllerParams& params, const Vec3& rpy, const Vec3& omega_B,
                     const PositionCommand& command, TorqueCommand& out) noexcept {
  return attitude_loop(params.attitude, rpy, omega_B, command.attitude_rad, out);
}

}  // namespace uavtrack
