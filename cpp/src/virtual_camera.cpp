#include "uavtrack/virtual_camera.hpp"

#include <cmath>

#include "kernels.hpp"
#include "uavtrack/frames.hpp"

namespace uavtrack {
namespace {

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

// The ray of pixel (u, n): p~ = (u - u0, n - n0, f), r = Rx p~ (r1 = p1) and q = Ry r, eq. (7).
// Every function of this file goes through it.
struct TiltedRay {
  Scalar r2, r3;      // r = Rx p~
  Scalar q1, q2, q3;  // q = R_thetaphi p~
};

TiltedRay tilted_ray(const Camera& camera, const Tilt& t, Scalar u, Scalar n) noexcept {
  const Scalar p1 = u - camera.u0_px, p2 = n - camera.n0_px, p3 = camera.focal_px;
  const Scalar r2 = t.cr * p2 - t.sr * p3, r3 = t.sr * p2 + t.cr * p3;
  return TiltedRay{r2, r3, t.cp * p1 + t.sp * r3, r2, -t.sp * p1 + t.cp * r3};
}

Vec2 virtual_point(const Camera& camera, const TiltedRay& q) noexcept {
  const Scalar a = camera.focal_px / q.q3;
  return Vec2(a * q.q1, a * q.q2);
}

// The change of (vu, vn) = f (q1, q2) / q3 for a change dq of q:
//   (f / q3) (dq1 - (q1 / q3) dq3, dq2 - (q2 / q3) dq3).
// Derivatives of q: dq/d(u, n) = R e1, R e2;  dq/droll = Ry (e1 x r) = (sp r2, -r3, cp r2);
// dq/dpitch = e2 x q = (q3, 0, -q1).
Vec2 virtual_change(const Camera& camera, const TiltedRay& q, Scalar dq1, Scalar dq2,
                    Scalar dq3) noexcept {
  const Scalar inv_q3 = Scalar(1) / q.q3;
  const Scalar a = camera.focal_px * inv_q3;
  return Vec2(a * (dq1 - q.q1 * inv_q3 * dq3), a * (dq2 - q.q2 * inv_q3 * dq3));
}

Status reproject_row(const Camera& camera, const Tilt& t, const Points2& px, Eigen::Index k,
                     Points2& v_px) noexcept {
  if (!px.row(k).allFinite()) return Status::kNonFinite;
  const TiltedRay q = tilted_ray(camera, t, px(k, 0), px(k, 1));
  if (!(q.q3 > 0)) return Status::kBehindCamera;
  v_px.row(k) = virtual_point(camera, q).transpose();
  return Status::kOk;
}

Status project_with_jacobians(const Camera& camera, const Vec2& px, const Tilt& t,
                              VirtualProjection& out) noexcept {
  if (!px.allFinite()) return Status::kNonFinite;
  const TiltedRay q = tilted_ray(camera, t, px.x(), px.y());
  if (!(q.q3 > 0)) return Status::kBehindCamera;
  out.v_px = virtual_point(camera, q);
  out.J_v_px.col(0) = virtual_change(camera, q, t.R(0, 0), t.R(1, 0), t.R(2, 0));
  out.J_v_px.col(1) = virtual_change(camera, q, t.R(0, 1), t.R(1, 1), t.R(2, 1));
  out.J_v_rp.col(0) = virtual_change(camera, q, t.sp * q.r2, -q.r3, t.cp * q.r2);
  out.J_v_rp.col(1) = virtual_change(camera, q, q.q3, 0, -q.q1);
  return Status::kOk;
}

}  // namespace

Status reproject_to_virtual(const Camera& camera, const Vec2& px, Scalar roll, Scalar pitch,
                            Vec2& v_px) noexcept {
  if (!std::isfinite(roll) || !std::isfinite(pitch)) return Status::kNonFinite;
  if (!px.allFinite()) return Status::kNonFinite;
  const TiltedRay q = tilted_ray(camera, make_tilt(roll, pitch), px.x(), px.y());
  if (!(q.q3 > 0)) return Status::kBehindCamera;
  v_px = virtual_point(camera, q);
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
  const Tilt tilt = make_tilt(roll, pitch);
  v_px.resize(px.rows(), 2);
  for (Eigen::Index k = 0; k < px.rows(); ++k) {
    const Status status = reproject_row(camera, tilt, px, k, v_px);
    if (status != Status::kOk) {
      if (bad_index != nullptr) *bad_index = static_cast<int>(k);
      return status;
    }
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
    // As project_with_jacobians(), but the time derivative of q is formed directly,
    //   dq/dt = R (du, dn, 0) + roll_rate (sp r2, -r3, cp r2) + pitch_rate (q3, 0, -q1),
    // and mapped to d(vu, vn)/dt in one step (R(1, 0) = 0).
    const Scalar u = px(k, 0), nn = px(k, 1), du = px_rate(k, 0), dn = px_rate(k, 1);
    if (!std::isfinite(u) || !std::isfinite(nn) || !std::isfinite(du) || !std::isfinite(dn)) {
      if (bad_index != nullptr) *bad_index = static_cast<int>(k);
      return Status::kNonFinite;
    }
    const TiltedRay q = tilted_ray(camera, t, u, nn);
    if (!(q.q3 > 0)) {
      if (bad_index != nullptr) *bad_index = static_cast<int>(k);
      return Status::kBehindCamera;
    }
    const Vec2 v = virtual_point(camera, q);
    const Vec2 rate = virtual_change(
        camera, q, t.R(0, 0) * du + t.R(0, 1) * dn + roll_rate * t.sp * q.r2 + pitch_rate * q.q3,
        t.R(1, 1) * dn - roll_rate * q.r3,
        t.R(2, 0) * du + t.R(2, 1) * dn + roll_rate * t.cp * q.r2 - pitch_rate * q.q1);
    v_px(k, 0) = v.x();
    v_px(k, 1) = v.y();
    v_px_rate(k, 0) = rate.x();
    v_px_rate(k, 1) = rate.y();
  }
  return Status::kOk;
}

}  // namespace detail

}  // namespace uavtrack
