#include "uavtrack/virtual_camera.hpp"

#include <cmath>

#include "kernels.hpp"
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

Tilt make_tilt(Scalar sr, Scalar cr, Scalar sp, Scalar cp) noexcept {
  Tilt t{sr, cr, sp, cp, Mat3()};
  t.R << cp, sp * sr, sp * cr,
         0, cr, -sr,
         -sp, cp * sr, cp * cr;
  return t;
}

Tilt make_tilt(Scalar roll, Scalar pitch) noexcept {
  return make_tilt(std::sin(roll), std::cos(roll), std::sin(pitch), std::cos(pitch));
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
  return detail::virtual_velocities_kernel(camera, px, px_rate, std::sin(roll), std::cos(roll),
                                           std::sin(pitch), std::cos(pitch), roll_rate,
                                           pitch_rate, v_px, v_px_rate, bad_index);
}

namespace detail {

Status virtual_velocities_kernel(const Camera& camera, const Points2& px, const Points2& px_rate,
                                 Scalar sin_roll, Scalar cos_roll, Scalar sin_pitch,
                                 Scalar cos_pitch, Scalar roll_rate, Scalar pitch_rate,
                                 Points2& v_px, Points2& v_px_rate, int* bad_index) noexcept {
  v_px.resize(px.rows(), 2);
  v_px_rate.resize(px.rows(), 2);
  const Tilt t = make_tilt(sin_roll, cos_roll, sin_pitch, cos_pitch);
  for (Eigen::Index k = 0; k < px.rows(); ++k) {
    // As project_with_jacobians(), but the time derivative of q is formed directly:
    //   dq/dt = R (du, dn, 0) + roll_rate Ry (0, -r3, r2) + pitch_rate (q3, 0, -q1),
    // so d(vu, vn)/dt = (f / q3) (dq1 - (q1 / q3) dq3, dq2 - (q2 / q3) dq3) in one step.
    const Scalar u = px(k, 0), nn = px(k, 1), du = px_rate(k, 0), dn = px_rate(k, 1);
    if (!std::isfinite(u) || !std::isfinite(nn) || !std::isfinite(du) || !std::isfinite(dn)) {
      if (bad_index != nullptr) *bad_index = static_cast<int>(k);
      return Status::kNonFinite;
    }
    const Scalar p1 = u - camera.u0_px, p2 = nn - camera.n0_px, p3 = camera.focal_px;
    const Scalar r2 = t.cr * p2 - t.sr * p3, r3 = t.sr * p2 + t.cr * p3;
    const Scalar q1 = t.cp * p1 + t.sp * r3, q2 = r2, q3 = -t.sp * p1 + t.cp * r3;
    if (!(q3 > 0)) {
      if (bad_index != nullptr) *bad_index = static_cast<int>(k);
      return Status::kBehindCamera;
    }
    const Scalar inv_q3 = Scalar(1) / q3;
    const Scalar a = camera.focal_px * inv_q3;
    const Scalar dq1 = t.R(0, 0) * du + t.R(0, 1) * dn + roll_rate * t.sp * r2 + pitch_rate * q3;
    const Scalar dq2 = t.R(1, 1) * dn - roll_rate * r3;
    const Scalar dq3 = t.R(2, 0) * du + t.R(2, 1) * dn + roll_rate * t.cp * r2 - pitch_rate * q1;
    v_px(k, 0) = a * q1;
    v_px(k, 1) = a * q2;
    v_px_rate(k, 0) = a * (dq1 - q1 * inv_q3 * dq3);
    v_px_rate(k, 1) = a * (dq2 - q2 * inv_q3 * dq3);
  }
  return Status::kOk;
}

}  // namespace detail

}  // namespace uavtrack
