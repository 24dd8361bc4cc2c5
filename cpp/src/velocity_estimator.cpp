#include "uavtrack/velocity_estimator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "kernels.hpp"
#include "uavtrack/frames.hpp"
#include "uavtrack/virtual_camera.hpp"

namespace uavtrack {

Check VelocityEstimatorParams::validate() const noexcept {
  detail::Checker c;
  c.require(std::isfinite(rank_tol) && rank_tol >= 0 && rank_tol < 1, "rank_tol", "in [0, 1)",
            rank_tol);
  return c.result;
}

void interaction_matrix(const Camera& camera, const Vec2& v_px, Scalar height_m, Mat23& L_v,
                        Vec2& L_psi) noexcept {
  const Scalar inv_h = Scalar(1) / height_m;
  L_v << -camera.focal_px * inv_h, 0, v_px.x() * inv_h,
         0, -camera.focal_px * inv_h, v_px.y() * inv_h;
  L_psi << v_px.y(), -v_px.x();
}

Status estimate_relative_velocity(const Camera& camera, const VelocityEstimatorParams& params,
                                  const Points2& v_px, const Points2& v_px_rate, Scalar height_m,
                                  Scalar yaw, Scalar yaw_rate,
                                  VelocityEstimate& out) noexcept {
  out.bad_index = -1;
  if (!camera.validate().ok() || !params.validate().ok()) return Status::kInvalidArgument;
  if (!std::isfinite(yaw)) return Status::kNonFinite;
  if (v_px_rate.rows() != v_px.rows()) return Status::kInvalidArgument;
  for (Eigen::Index k = 0; k < v_px.rows(); ++k) {
    if (!v_px.row(k).allFinite() || !v_px_rate.row(k).allFinite()) {
      out.bad_index = static_cast<int>(k);
      return Status::kNonFinite;
    }
  }
  return detail::velocity_kernel(camera, params, v_px, v_px_rate, height_m, std::cos(yaw),
                                 std::sin(yaw), yaw_rate, out);
}

namespace detail {

Status velocity_kernel(const Camera& camera, const VelocityEstimatorParams& params,
                       const Points2& v_px, const Points2& v_px_rate, Scalar height_m,
                       Scalar cos_yaw, Scalar sin_yaw, Scalar yaw_rate,
                       VelocityEstimate& out) noexcept {
  out.bad_index = -1;
  const Eigen::Index n = v_px.rows();
  if (v_px_rate.rows() != n) return Status::kInvalidArgument;
  if (n < 2) return Status::kTooFewFeatures;
  if (!std::isfinite(height_m) || !std::isfinite(yaw_rate)) {
    return Status::kNonFinite;
  }
  if (!(height_m > 0)) return Status::kInvalidArgument;

  // b_k = d(vp_k)/dt - L_psik psi_dot. One pass of sums of the features shifted by the first
  // one, d_k = vp_k - vp_0 (the regression slope is invariant to the shift; coincident
  // features give exactly S = 0, and the shift keeps the one-pass sums well conditioned):
  //   S = sum |d_k|^2 - N |d_mean|^2,  cross = sum d_k.b_k - N d_mean.b_mean.
  const Vec2 origin = v_px.row(0).transpose();
  Vec2 d_sum = Vec2::Zero(), b_sum = Vec2::Zero();
  Scalar dd = 0, db = 0;
  for (Eigen::Index k = 0; k < n; ++k) {
    const Vec2 vp = v_px.row(k).transpose();
    const Vec2 b = v_px_rate.row(k).transpose() - yaw_rate * Vec2(vp.y(), -vp.x());
    const Vec2 d = vp - origin;
    d_sum += d;
    b_sum += b;
    dd += d.squaredNorm();
    db += d.dot(b);
  }
  const Scalar inv_n = Scalar(1) / static_cast<Scalar>(n);
  const Vec2 d_mean = d_sum * inv_n, b_mean = b_sum * inv_n;
  const Vec2 vp_mean = origin + d_mean;
  const Scalar spread = std::max(dd - static_cast<Scalar>(n) * d_mean.squaredNorm(), Scalar(0));
  const Scalar cross = db - static_cast<Scalar>(n) * d_mean.dot(b_mean);

  // Closed-form singular values of L_v (see header).
  const Scalar inv_h = Scalar(1) / height_m;
  const Scalar sqrt_n = std::sqrt(static_cast<Scalar>(n));
  const Scalar a = camera.focal_px * sqrt_n * inv_h;
  const Scalar beta = sqrt_n * vp_mean.norm() * inv_h;
  const Scalar c = std::sqrt(spread) * inv_h;
  const Scalar trace = a * a + beta * beta + c * c;
  const Scalar disc = std::sqrt(std::max(trace * trace - 4 * a * a * c * c, Scalar(0)));
  const Scalar sigma_max = std::sqrt(Scalar(0.5) * (trace + disc));
  const Scalar sigma_min = a * c / sigma_max;
  out.singular_values = Vec3(sigma_max, a, sigma_min);
  out.rank = 2 + (sigma_min > params.rank_tol * sigma_max ? 1 : 0);
  out.condition_number =
      sigma_min > 0 ? sigma_max / sigma_min : std::numeric_limits<Scalar>::infinity();
  if (out.rank < 3) return Status::kRankDeficient;

  const Scalar slope = cross / spread;                 // c = dv_z / h
  const Vec2 offset = b_mean - slope * vp_mean;        // a = -(f/h) dv_xy
  out.delta_v_V = Vec3(-offset.x() * height_m / camera.focal_px,
                       -offset.y() * height_m / camera.focal_px, slope * height_m);
  const Vec2 xy = yaw_rotate_xy(cos_yaw, sin_yaw, out.delta_v_V);
  out.delta_v_I = Vec3(xy.x(), xy.y(), out.delta_v_V.z());
  return Status::kOk;
}

}  // namespace detail

Status estimate_relative_velocity_from_image(const Camera& camera,
                                             const VelocityEstimatorParams& params,
                                             const Points2& px, const Points2& px_rate,
                                             const Vec3& rpy, const Vec3& omega_B,
                                             Scalar height_m, VelocityEstimate& out) noexcept {
  out.bad_index = -1;
  if (px.rows() < 2) return Status::kTooFewFeatures;
  Points2 v_px, v_px_rate;
  int bad = -1;
  const Status status =
      virtual_feature_velocities(camera, px, px_rate, rpy, omega_B, v_px, v_px_rate, &bad);
  if (status != Status::kOk) {
    out.bad_index = bad;
    return status;
  }
  const Scalar yaw_rate = euler_rate_matrix(rpy).row(2).dot(omega_B);
  return estimate_relative_velocity(camera, params, v_px, v_px_rate, height_m, rpy.z(), yaw_rate,
                                    out);
}

}  // namespace uavtrack
