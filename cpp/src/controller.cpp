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
                          detail::in_scope(attitude.validate(), "attitude"),
                          detail::in_scope(view.validate(), "view")};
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
  if (!params.view.keep_in_view) {
    return position_loop(params.position, out.metrology.delta_xi_I, out.velocity.delta_v_I, out.command);
  }
  ViewGeometry g;
  g.virtual_px = &v_px;
  g.centroid_px = out.metrology.centroid_px;
  g.radius_px = out.metrology.radius_px;
  g.height_m = input.height_m;
  g.cos_yaw = cos_yaw;
  g.sin_yaw = sin_yaw;
  g.tilt_axis = Vec3(cos_roll * sin_pitch, -sin_roll, cos_roll * cos_pitch);
  return view_aware_position_loop(params.position, params.camera, params.view, g, out.metrology.desired_height_m,
                                  out.metrology.delta_xi_I, out.velocity.delta_v_I, out.command);
}

Status ground_velocity(const ControllerParams& params, const VisionInput& input, VelocityEstimate& out) noexcept {
  Points2 px, rate;
  const Eigen::Index m = input.ground_px.rows();
  if (input.ground_flow_px.rows() != m) return Status::kInvalidArgument;
  px.resize(m, 2);
  rate.resize(m, 2);
  Eigen::Index used = 0;
  for (Eigen::Index k = 0; k < m; ++k) {
    if (!input.ground_px.row(k).allFinite() || !input.ground_flow_px.row(k).allFinite()) continue;
    px.row(used) = input.ground_px.row(k);
    rate.row(used) = input.ground_flow_px.row(k);
    ++used;
  }
  if (used < 3) return Status::kTooFewFeatures;
  px.conservativeResize(used, 2);
  rate.conservativeResize(used, 2);
  if (!input.rpy.allFinite() || !input.omega_B.allFinite() || !std::isfinite(input.height_m)) return Status::kNonFinite;
  if (!(input.height_m > 0)) return Status::kInvalidArgument;
  const Scalar sin_roll = std::sin(input.rpy.x()), cos_roll = std::cos(input.rpy.x());
  const Scalar sin_pitch = std::sin(input.rpy.y()), cos_pitch = std::cos(input.rpy.y());
  if (std::abs(cos_pitch) < kMinCosPitch) return Status::kSingularAttitude;
  const Vec3 rpy_rate = detail::euler_rates_from_trig(sin_roll, cos_roll, sin_pitch, cos_pitch, input.omega_B);
  Points2 v_px, v_rate;
  int bad = -1;
  const Status status = detail::virtual_velocities_kernel(params.camera, px, rate, sin_roll, cos_roll, sin_pitch,
                                                          cos_pitch, rpy_rate.x(), rpy_rate.y(), v_px, v_rate, &bad);
  if (status != Status::kOk) return status;
  return detail::velocity_kernel(params.camera, params.estimator, v_px, v_rate, input.height_m,
                                 std::cos(input.rpy.z()), std::sin(input.rpy.z()), rpy_rate.z(), out);
}

Status attitude_step(const ControllerParams& params, const Vec3& rpy, const Vec3& omega_B,
                     const PositionCommand& command, TorqueCommand& out) noexcept {
  return attitude_loop(params.attitude, rpy, omega_B, command.attitude_rad, out);
}

}  // namespace uavtrack
