// The smallest program that uses uavtrack from outside: one controller step on one synthetic
// frame. Exit status 0 when the command is the one expected (hover thrust direction, finite).

#include <cmath>
#include <cstdio>

#include <uavtrack/uavtrack.hpp>

#ifdef EXPECTED_MAX_FEATURES
static_assert(uavtrack::kMaxFeatures == EXPECTED_MAX_FEATURES,
              "UAVTRACK_MAX_FEATURES did not reach the consumer through the CMake package");
#endif

int main() {
  namespace ut = uavtrack;
  const ut::ControllerParams params{};
  if (!params.validate().ok()) return 1;

  // The UAV 0.3 m north of the paper's rectangle, 2 m up, level, at rest.
  ut::CameraPose pose;
  pose.position_I = ut::Vec3(0.3, 0, -2);
  const ut::Points3 corners = ut::TargetParams{}.points_m;
  const ut::Points3 still = ut::Points3::Zero(corners.rows(), 3);
  ut::ImageMeasurement image;
  if (ut::observe(params.camera, pose, corners, still, image) != ut::Status::kOk) return 1;

  ut::VisionInput input;
  input.features_px = image.px;
  input.flow_px = image.px_rate;
  input.rpy = pose.rpy;
  input.omega_B = pose.omega_B;
  input.height_m = 2;
  ut::OuterLoopResult out;
  const ut::Status status = ut::outer_loop_step(params, input, out);
  std::printf("uavtrack consumer (kMaxFeatures %d): %s, dxi = (%.4f, %.4f, %.4f) m, thrust %.3f N, "
              "force (%.3f, %.3f, %.3f) N\n",
              ut::kMaxFeatures, ut::status_name(status), out.metrology.delta_xi_I.x(),
              out.metrology.delta_xi_I.y(), out.metrology.delta_xi_I.z(), out.command.thrust_N,
              out.command.force_I_N.x(), out.command.force_I_N.y(), out.command.force_I_N.z());
  // 0.3 m north of the target: the error state says so and the desired force points south;
  // about 0.3 m too high (z_d = 1.7048 m): less thrust than the nominal hover thrust.
  const bool ok = status == ut::Status::kOk && std::abs(out.metrology.delta_xi_I.x() - 0.3) < 1e-9 &&
                  out.command.force_I_N.x() < 0 &&
                  out.command.thrust_N < params.position.nominal_mass_kg * ut::kGravity;
  return ok ? 0 : 1;
}
