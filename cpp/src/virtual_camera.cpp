#include "uavtrack/virtual_camera.hpp"

#include <cmath>

#include "uavtrack/frames.hpp"

namespace uavtrack {
namespace {

// q = R_thetaphi p~ and the reprojected point; shared by both overloads.
struct Ray {
  Vec3 p_tilde;
  Vec3 q;
};

Status make_ray(const Camera& camera, const Vec2& px, const Mat3& R_tilt, Ray& ray) noexcept {
  if (!px.allFinite()) return Status::kNonFinite;
  ray.p_tilde = Vec3(px.x() - camera.u0_px, px.y() - camera.n0_px, camera.focal_px);
  ray.q = R_tilt * ray.p_tilde;
  if (!(ray.q.z() > 0)) return Status::kBehindCamera;
  return Status::kOk;
}

Vec2 project_ray(const Camera& camera, const Vec3& q) noexcept {
  return camera.focal_px / q.z() * q.head<2>();
}

// d(vu, vn)/dq (2 x 3).
Mat23 d_v_d_q(const Camera& camera, const Vec3& q) noexcept {
  const Scalar f_q3 = camera.focal_px / q.z();
  Mat23 J;
  J << f_q3, 0, -f_q3 * q.x() / q.z(),
       0, f_q3, -f_q3 * q.y() / q.z();
  return J;
}

Status project_with_jacobians(const Camera& camera, const Vec2& px, Scalar roll, Scalar pitch,
                              VirtualProjection& out) noexcept {
  const Scalar sr = std::sin(roll), cr = std::cos(roll);
  const Scalar sp = std::sin(pitch), cp = std::cos(pitch);
  const Mat3 Rx = rot_x(roll), Ry = rot_y(pitch);
  Ray ray;
  const Status status = make_ray(camera, px, Ry * Rx, ray);
  if (status != Status::kOk) return status;
  Mat3 dRx, dRy;  // derivatives of the elementary rotations
  dRx << 0, 0, 0,
         0, -sr, -cr,
         0, cr, -sr;
  dRy << -sp, 0, cp,
         0, 0, 0,
         -cp, 0, -sp;
  const Mat23 Jq = d_v_d_q(camera, ray.q);
  out.v_px = project_ray(camera, ray.q);
  out.J_v_px = Jq * (Ry * Rx).leftCols<2>();
  out.J_v_rp.col(0) = Jq * (Ry * dRx * ray.p_tilde);
  out.J_v_rp.col(1) = Jq * (dRy * Rx * ray.p_tilde);
  return Status::kOk;
}

}  // namespace

Status reproject_to_virtual(const Camera& camera, const Vec2& px, Scalar roll, Scalar pitch,
                            Vec2& v_px) noexcept {
  if (!std::isfinite(roll) || !std::isfinite(pitch)) return Status::kNonFinite;
  Ray ray;
  const Status status = make_ray(camera, px, tilt_rotation(roll, pitch), ray);
  if (status != Status::kOk) return status;
  v_px = project_ray(camera, ray.q);
  return Status::kOk;
}

Status reproject_to_virtual(const Camera& camera, const Vec2& px, Scalar roll, Scalar pitch,
                            VirtualProjection& out) noexcept {
  if (!std::isfinite(roll) || !std::isfinite(pitch)) return Status::kNonFinite;
  return project_with_jacobians(camera, px, roll, pitch, out);
}

Status reproject_features(const Camera& camera, const Points2& px, Scalar roll, Scalar pitch,
                          Points2& v_px, int* bad_index) noexcept {
  if (!std::isfinite(roll) || !std::isfinite(pitch)) return Status::kNonFinite;
  const Mat3 R_tilt = tilt_rotation(roll, pitch);
  v_px.resize(px.rows(), 2);
  for (Eigen::Index k = 0; k < px.rows(); ++k) {
    Ray ray;
    const Status status = make_ray(camera, px.row(k).transpose(), R_tilt, ray);
    if (status != Status::kOk) {
      if (bad_index != nullptr) *bad_index = static_cast<int>(k);
      return status;
    }
    v_px.row(k) = project_ray(camera, ray.q).transpose();
  }
  return Status::kOk;
}

Status virtual_feature_velocities(const Camera& camera, const Points2& px, const Points2& px_rate,
                                  const Vec3& rpy, const Vec3& omega_B, Points2& v_px,
                                  Points2& v_px_rate, int* bad_index) noexcept {
  if (px_rate.rows() != px.rows()) return Status::kInvalidArgument;
  Vec3 rpy_rate;
  const Status rate_status = euler_rates(rpy, omega_B, rpy_rate);
  if (rate_status != Status::kOk) return rate_status;
  v_px.resize(px.rows(), 2);
  v_px_rate.resize(px.rows(), 2);
  for (Eigen::Index k = 0; k < px.rows(); ++k) {
    VirtualProjection proj;
    Status status = project_with_jacobians(camera, px.row(k).transpose(), rpy.x(), rpy.y(), proj);
    const Vec2 rate = px_rate.row(k).transpose();
    if (status == Status::kOk && !rate.allFinite()) status = Status::kNonFinite;
    if (status != Status::kOk) {
      if (bad_index != nullptr) *bad_index = static_cast<int>(k);
      return status;
    }
    v_px.row(k) = proj.v_px.transpose();
    v_px_rate.row(k) = (proj.J_v_px * rate + proj.J_v_rp * rpy_rate.head<2>()).transpose();
  }
  return Status::kOk;
}

}  // namespace uavtrack
