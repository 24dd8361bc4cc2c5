#include "uavtrack/camera.hpp"

#include <cmath>
#include <limits>

#include "uavtrack/frames.hpp"

namespace uavtrack {

Check Camera::validate() const noexcept {
  detail::Checker c;
  c.require(std::isfinite(focal_px) && focal_px > 0, "focal_px", "finite and > 0", focal_px)
      .require(std::isfinite(width_px) && width_px > 0, "width_px", "finite and > 0", width_px)
      .require(std::isfinite(height_px) && height_px > 0, "height_px", "finite and > 0", height_px)
      .require(std::isfinite(u0_px), "u0_px", "finite", u0_px)
      .require(std::isfinite(n0_px), "n0_px", "finite", n0_px);
  return c.result;
}

Vec3 camera_point(const Vec3& P_I, const Vec3& xi_I, const Mat3& R_IB) noexcept {
  return R_IB.transpose() * (P_I - xi_I);
}

Vec3 camera_point_velocity(const Vec3& p_C, const Mat3& R_IB, const Vec3& omega_B,
                           const Vec3& v_I, const Vec3& Pdot_I) noexcept {
  return -omega_B.cross(p_C) + R_IB.transpose() * (Pdot_I - v_I);
}

Status project(const Camera& camera, const Vec3& p_C, Vec2& px) noexcept {
  if (!p_C.allFinite()) return Status::kNonFinite;
  if (!(p_C.z() > 0)) return Status::kBehindCamera;
  const Scalar inv_z = Scalar(1) / p_C.z();
  px = Vec2(camera.focal_px * p_C.x() * inv_z + camera.u0_px,
            camera.focal_px * p_C.y() * inv_z + camera.n0_px);
  return Status::kOk;
}

Vec2 pixel_velocity(const Camera& camera, const Vec3& p_C, const Vec3& pdot_C) noexcept {
  return projection_jacobian(camera, p_C) * pdot_C;
}

Mat23 projection_jacobian(const Camera& camera, const Vec3& p_C) noexcept {
  const Scalar inv_z = Scalar(1) / p_C.z();
  const Scalar f_z = camera.focal_px * inv_z;
  Mat23 J;
  J << f_z, 0, -f_z * p_C.x() * inv_z,
       0, f_z, -f_z * p_C.y() * inv_z;
  return J;
}

bool in_image(const Camera& camera, const Vec2& px) noexcept {
  return px.x() >= 0 && px.x() <= camera.width_px && px.y() >= 0 && px.y() <= camera.height_px;
}

Status observe(const Camera& camera, const CameraPose& pose, const Points3& P_I,
               const Points3& Pdot_I, ImageMeasurement& out) noexcept {
  const Eigen::Index n = P_I.rows();
  if (Pdot_I.rows() != n) return Status::kInvalidArgument;
  if (!P_I.allFinite() || !Pdot_I.allFinite() || !pose.position_I.allFinite() ||
      !pose.velocity_I.allFinite() || !pose.rpy.allFinite() || !pose.omega_B.allFinite()) {
    return Status::kNonFinite;
  }
  constexpr Scalar kNaN = std::numeric_limits<Scalar>::quiet_NaN();
  out.px.resize(n, 2);
  out.px_rate.resize(n, 2);
  out.visible.resize(n);
  out.visible_count = 0;
  const Mat3 R_IB = rotation_from_euler(pose.rpy);
  for (Eigen::Index k = 0; k < n; ++k) {
    const Vec3 P = P_I.row(k).transpose();
    const Vec3 p_C = camera_point(P, pose.position_I, R_IB);
    Vec2 px;
    bool visible = project(camera, p_C, px) == Status::kOk;
    if (visible && camera.enforce_fov) visible = in_image(camera, px);
    out.visible(k) = visible;
    if (visible) {
      const Vec3 pdot_C = camera_point_velocity(p_C, R_IB, pose.omega_B, pose.velocity_I,
                                                Pdot_I.row(k).transpose());
      out.px.row(k) = px.transpose();
      out.px_rate.row(k) = pixel_velocity(camera, p_C, pdot_C).transpose();
      ++out.visible_count;
    } else {
      out.px.row(k).setConstant(kNaN);
      out.px_rate.row(k).setConstant(kNaN);
    }
  }
  return Status::kOk;
}

int gather_visible(const ImageMeasurement& measurement, Points2& px, Points2& px_rate) noexcept {
  const Eigen::Index count = measurement.visible.count();
  px.resize(count, 2);
  px_rate.resize(count, 2);
  int j = 0;
  for (Eigen::Index k = 0; k < measurement.visible.size(); ++k) {
    if (!measurement.visible(k)) continue;
    px.row(j) = measurement.px.row(k);
    px_rate.row(j) = measurement.px_rate.row(k);
    ++j;
  }
  return j;
}

}  // namespace uavtrack
