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

// Sines and cosines of roll and pitch, and R_thetaphi = Ry(pitch) Rx(roll).
struct Tilt {
  Scalar sr, cr, sp, cp;
  Mat3 R;
};

Tilt make_tilt(Scalar roll, Scalar pitch) noexcept {
  Tilt t{std::sin(roll), std::cos(roll), std::sin(pitch), std::cos(pitch), Mat3()};
  t.R << t.cp, t.sp * t.sr, t.sp * t.cr,
         0, t.cr, -t.sr,
         -t.sp, t.cp * t.sr, t.cp * t.cr;
  return t;
}

// The reprojection of one pixel with its Jacobians. With r = Rx p~ and q = Ry r:
//   dq/d(u, n) = R e1, R e2;   dq/droll = Ry (e1 x r) = Ry (0, -r3, r2);   dq/dpitch = e2 x q
// and d(vu, vn) = (f / q3) (dq1 - (q1 / q3) dq3, dq2 - (q2 / q3) dq3).
Status project_with_jacobians(const Camera& camera, const Vec2& px, const Tilt& t,
                              VirtualProjection& out) noexcept {
  if (!px.allFinite()) return Status::kNonFinite;
  const Scalar p1 = px.x() - camera.u0_px, p2 = px.y() - camera.n0_px, p3 = camera.focal_px;
  const Scalar r2 = t.cr * p2 - t.sr * p3, r3 = t.sr * p2 + t.cr * p3;  // r = Rx p~ (r1 = p1)
  const Scalar q1 = t.cp * p1 + t.sp * r3, q2 = r2, q3 = -t.sp * p1 + t.cp * r3;
  if (!(q3 > 0)) return Status::kBehindCamera;
  const Scalar inv_q3 = Scalar(1) / q3;
  const Scalar a = camera.focal_px * inv_q3;
  const Scalar g1 = q1 * inv_q3, g2 = q2 * inv_q3;
  auto d = [&](Scalar dq1, Scalar dq2, Scalar dq3) { return Vec2(a * (dq1 - g1 * dq3), a * (dq2 - g2 * dq3)); };
  out.v_px = Vec2(a * q1, a * q2);
  out.J_v_px.col(0) = d(t.R(0, 0), t.R(1, 0), t.R(2, 0));
  out.J_v_px.col(1) = d(t.R(0, 1), t.R(1, 1), t.R(2, 1));
  // Ry (0, -r3, r2) = (sp r2, -r3, cp r2);  e2 x q = (q3, 0, -q1).
  out.J_v_rp.col(0) = d(t.sp * r2, -r3, t.cp * r2);
  out.J_v_rp.col(1) = d(q3, 0, -q1);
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
  return project_with_jacobians(camera, px, make_tilt(roll, pitch), out);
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
  Vec3 rpy_rate;
  const Status rate_status = euler_rates(rpy, omega_B, rpy_rate);
  if (rate_status != Status::kOk) return rate_status;
  return virtual_feature_velocities_from_euler_rates(camera, px, px_rate, rpy.x(), rpy.y(),
                                                     rpy_rate.x(), rpy_rate.y(), v_px, v_px_rate,
                                                     bad_index);
}

Status virtual_feature_velocities_from_euler_rates(const Camera& camera, const Points2& px,
                                                   const Points2& px_rate, Scalar roll,
                                                   Scalar pitch, Scalar roll_rate,
                                                   Scalar pitch_rate, Points2& v_px,
                                                   Points2& v_px_rate, int* bad_index) noexcept {
  if (px_rate.rows() != px.rows()) return Status::kInvalidArgument;
  if (!std::isfinite(roll) || !std::isfinite(pitch) || !std::isfinite(roll_rate) ||
      !std::isfinite(pitch_rate)) {
    return Status::kNonFinite;
  }
  v_px.resize(px.rows(), 2);
  v_px_rate.resize(px.rows(), 2);
  const Tilt tilt = make_tilt(roll, pitch);
  const Vec2 angle_rate(roll_rate, pitch_rate);
  for (Eigen::Index k = 0; k < px.rows(); ++k) {
    VirtualProjection proj;
    Status status = project_with_jacobians(camera, px.row(k).transpose(), tilt, proj);
    const Vec2 rate = px_rate.row(k).transpose();
    if (status == Status::kOk && !rate.allFinite()) status = Status::kNonFinite;
    if (status != Status::kOk) {
      if (bad_index != nullptr) *bad_index = static_cast<int>(k);
      return status;
    }
    v_px.row(k) = proj.v_px.transpose();
    v_px_rate.row(k) = (proj.J_v_px * rate + proj.J_v_rp * angle_rate).transpose();
  }
  return Status::kOk;
}

}  // namespace uavtrack
