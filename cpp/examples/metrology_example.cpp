// metrology_example.cpp: the vision metrology and the velocity estimator on their own.
//
// One synthetic camera frame: a tilted, yawed, moving UAV sees the paper's 0.4 m x 0.5 m
// rectangle, itself moving on the ground. From the pixels, their optic flow, the attitude, the
// gyro and the altimeter only, the library recovers
//   - the horizontal error state dxi_xy (UAV minus target centroid, NED) and the desired height
//     z_d of the observation circle (paper eqs. (7)-(13)): measure();
//   - the relative velocity dv = v - v_target (NED), by partial velocity evaluation
//     (eqs. (14)-(16)): estimate_relative_velocity_from_image().
// Both are exact for noise-free data; the program prints them beside the truth and returns
// non-zero if any differs by more than 1e-9 (m, m/s) in double precision.

#include <cmath>
#include <cstdio>
#include <type_traits>

#include "uavtrack/uavtrack.hpp"

namespace ut = uavtrack;
using ut::Scalar;
using ut::Vec3;

namespace {

// Agreement required (m, m/s): round-off only.
constexpr Scalar kTolerance = std::is_same_v<Scalar, float> ? Scalar(1e-4) : Scalar(1e-9);

bool report(const char* name, const Vec3& estimate, const Vec3& truth, const char* unit) {
  const Scalar error = (estimate - truth).cwiseAbs().maxCoeff();
  const bool ok = error <= kTolerance;
  std::printf("  %-9s estimated (%+.9f, %+.9f, %+.9f) %s\n", name, estimate.x(), estimate.y(),
              estimate.z(), unit);
  std::printf("  %-9s true      (%+.9f, %+.9f, %+.9f) %s   max error %.2e %s\n", "", truth.x(), truth.y(),
              truth.z(), unit, error, ok ? "ok" : "TOO LARGE");
  return ok;
}

}  // namespace

int main() {
  const ut::Camera camera{};             // the paper's camera: f = 213 px, 160 x 120 px
  const ut::MetrologyParams metrology{}; // r_opt = 40 px, sigma = 1
  const ut::VelocityEstimatorParams estimator{};

  // The scene (NED, SI units): the UAV and the target, with their velocities.
  ut::CameraPose pose;
  pose.position_I = Vec3(Scalar(0.6), Scalar(-0.4), Scalar(-2.5));
  pose.velocity_I = Vec3(Scalar(0.3), Scalar(-0.2), Scalar(0.1));
  pose.rpy = Vec3(Scalar(0.08), Scalar(-0.05), Scalar(0.4));
  pose.omega_B = Vec3(Scalar(0.2), Scalar(-0.1), Scalar(0.05));
  const Vec3 target_offset(Scalar(0.1), Scalar(0.2), 0);
  const Vec3 target_velocity(Scalar(0.4), Scalar(0.1), 0);

  const ut::TargetParams target{};  // the paper's rectangle, corners (+-0.2, +-0.25, 0) m
  const Eigen::Index n = target.points_m.rows();
  ut::Points3 points_I(n, 3), velocities_I(n, 3);
  for (Eigen::Index k = 0; k < n; ++k) {
    points_I.row(k) = target.points_m.row(k) + target_offset.transpose();
    velocities_I.row(k) = target_velocity.transpose();
  }

  // What the sensors give: pixels and optic flow (here synthetic), attitude, gyro, altimeter.
  ut::ImageMeasurement image;
  if (ut::observe(camera, pose, points_I, velocities_I, image) != ut::Status::kOk ||
      image.visible_count != n) {
    std::printf("synthetic frame: target not fully visible\n");
    return 1;
  }
  const Scalar height_m = -pose.position_I.z();

  ut::Metrology m;
  ut::Status status = ut::measure(camera, metrology, image.px, pose.rpy, height_m, m);
  if (status != ut::Status::kOk) {
    std::printf("measure: %s (%s)\n", ut::status_name(status), ut::status_message(status));
    return 1;
  }
  ut::VelocityEstimate v;
  status = ut::estimate_relative_velocity_from_image(camera, estimator, image.px, image.px_rate, pose.rpy,
                                                     pose.omega_B, height_m, v);
  if (status != ut::Status::kOk) {
    std::printf("estimate_relative_velocity_from_image: %s (%s)\n", ut::status_name(status),
                ut::status_message(status));
    return 1;
  }

  // The truth. z_d = f R_max / (sigma r_opt) for a flat target (R_max: largest distance of a
  // corner from the centroid), whatever the height and attitude: 1.7048 m here.
  const Vec3 centroid_I = points_I.colwise().mean().transpose();
  const Scalar r_max = (points_I.rowwise() - centroid_I.transpose()).rowwise().norm().maxCoeff();
  const Scalar z_d_true = camera.focal_px * r_max / (metrology.sigma * metrology.r_opt_px);
  const Vec3 delta_xi_true(pose.position_I.x() - centroid_I.x(), pose.position_I.y() - centroid_I.y(),
                           z_d_true - height_m);  // NED: UAV minus the point z_d above the target
  const Vec3 delta_v_true = pose.velocity_I - target_velocity;

  std::printf("uavtrack metrology, one frame: %d features at height %.3f m, rpy (%.3f, %.3f, %.3f) rad\n",
              static_cast<int>(n), height_m, pose.rpy.x(), pose.rpy.y(), pose.rpy.z());
  std::printf("  centroid (virtual image) (%+.4f, %+.4f) px, circle radius %.4f px\n", m.centroid_px.x(),
              m.centroid_px.y(), m.radius_px);
  bool ok = report("delta_xi", m.delta_xi_I, delta_xi_true, "m");
  const Scalar z_d_error = std::abs(m.desired_height_m - z_d_true);
  const bool z_d_ok = z_d_error <= kTolerance;
  std::printf("  z_d       estimated %.9f m, true %.9f m   error %.2e %s\n", m.desired_height_m, z_d_true,
              z_d_error, z_d_ok ? "ok" : "TOO LARGE");
  ok = report("delta_v", v.delta_v_I, delta_v_true, "m/s") && ok && z_d_ok;
  std::printf("  L_v: rank %d, condition number %.3g\n", v.rank, v.condition_number);
  std::printf("%s\n", ok ? "metrology and velocity agree with the truth" : "FAILED: estimates disagree");
  return ok ? 0 : 1;
}
