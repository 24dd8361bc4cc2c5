#include "uavtrack/metrology.hpp"

#include <algorithm>
#include <cmath>

#include "kernels.hpp"
#include "uavtrack/virtual_camera.hpp"

namespace uavtrack {

Check MetrologyParams::validate() const noexcept {
  detail::Checker c;
  c.require(std::isfinite(r_opt_px) && r_opt_px > 0, "r_opt_px", "finite and > 0", r_opt_px)
      .require(std::isfinite(sigma) && sigma > 0 && sigma <= 1, "sigma", "in (0, 1]", sigma)
      .require(height_mode == HeightMode::kObservationCircle ||
                   height_mode == HeightMode::kConstantHeight,
               "height_mode", "0 (observation circle) or 1 (constant height)",
               static_cast<double>(static_cast<int>(height_mode)))
      .require(std::isfinite(height_setpoint_m) && height_setpoint_m > 0, "height_setpoint_m",
               "finite and > 0", height_setpoint_m)
      .require(std::isfinite(collinearity_tol) && collinearity_tol >= 0, "collinearity_tol",
               "finite and >= 0", collinearity_tol);
  return c.result;
}

Vec2 feature_centroid(const Points2& v_px) noexcept {
  // A plain loop: Eigen's colwise().mean() on a bounded matrix costs ~20 ns more per step.
  Vec2 sum = Vec2::Zero();
  for (Eigen::Index k = 0; k < v_px.rows(); ++k) sum += v_px.row(k).transpose();
  return sum / static_cast<Scalar>(v_px.rows());
}

Scalar observation_radius(const Points2& v_px, const Vec2& centroid_px) noexcept {
  return (v_px.rowwise() - centroid_px.transpose()).rowwise().norm().maxCoeff();
}

Vec3 relative_position_virtual(const Camera& camera, const Vec2& centroid_px,
                               Scalar height_m) noexcept {
  const Scalar scale = height_m / camera.focal_px;
  return Vec3(scale * centroid_px.x(), scale * centroid_px.y(), height_m);
}

Vec2 horizontal_error_inertial(const Vec3& rho_V, Scalar yaw) noexcept {
  return -detail::yaw_rotate_xy(std::cos(yaw), std::sin(yaw), rho_V);
}

Scalar desired_height(Scalar height_m, Scalar radius_px, const MetrologyParams& params) noexcept {
  return height_m * radius_px / (params.sigma * params.r_opt_px);
}

namespace {

// Smaller over larger principal standard deviation of a 2 x 2 feature scatter (0 when collinear).
Scalar spread_ratio(const Mat2& scatter) noexcept {
  const Scalar half_trace = Scalar(0.5) * scatter.trace();
  const Scalar det = scatter(0, 0) * scatter(1, 1) - scatter(0, 1) * scatter(1, 0);
  const Scalar disc = std::sqrt(std::max(half_trace * half_trace - det, Scalar(0)));
  const Scalar lambda_max = half_trace + disc;
  if (!(lambda_max > 0)) return 0;
  const Scalar lambda_min = std::max(det / lambda_max, Scalar(0));  // stable small root
  return std::sqrt(lambda_min / lambda_max);
}

}  // namespace

Status measure_virtual(const Camera& camera, const MetrologyParams& params, const Points2& v_px,
                       Scalar height_m, Scalar yaw, Metrology& out) noexcept {
  out.bad_index = -1;
  if (!camera.validate().ok() || !params.validate().ok()) return Status::kInvalidArgument;
  if (!std::isfinite(yaw)) return Status::kNonFinite;
  for (Eigen::Index k = 0; k < v_px.rows(); ++k) {
    if (!v_px.row(k).allFinite()) {
      out.bad_index = static_cast<int>(k);
      return Status::kNonFinite;
    }
  }
  return detail::metrology_kernel(camera, params, v_px, height_m, std::cos(yaw), std::sin(yaw), out);
}

namespace detail {

Status metrology_kernel(const Camera& camera, const MetrologyParams& params, const Points2& v_px,
                        Scalar height_m, Scalar cos_yaw, Scalar sin_yaw, Metrology& out) noexcept {
  out.bad_index = -1;
  const Eigen::Index n = v_px.rows();
  if (n < 3) return Status::kTooFewFeatures;
  if (!std::isfinite(height_m)) return Status::kNonFinite;
  if (!(height_m > 0)) return Status::kInvalidArgument;
  out.virtual_px = v_px;
  out.centroid_px = feature_centroid(v_px);
  // One pass for the scatter (collinearity) and the radius (10).
  Mat2 scatter = Mat2::Zero();
  Scalar radius_sq = 0;
  for (Eigen::Index k = 0; k < n; ++k) {
    const Vec2 d = v_px.row(k).transpose() - out.centroid_px;
    scatter += d * d.transpose();
    radius_sq = std::max(radius_sq, d.squaredNorm());
  }
  if (!(spread_ratio(scatter) > params.collinearity_tol)) return Status::kCollinearFeatures;
  out.radius_px = std::sqrt(radius_sq);
  out.rho_V = relative_position_virtual(camera, out.centroid_px, height_m);
  out.desired_height_m = params.height_mode == HeightMode::kObservationCircle
                             ? desired_height(height_m, out.radius_px, params)
                             : params.height_setpoint_m;
  // A radius that underflows (features too close for the scale) has no observation circle.
  if (!(out.desired_height_m > 0) || !std::isfinite(out.desired_height_m)) return Status::kDegenerateView;
  out.height_error_m = height_m - out.desired_height_m;
  const Vec2 xy = -detail::yaw_rotate_xy(cos_yaw, sin_yaw, out.rho_V);
  out.delta_xi_I = Vec3(xy.x(), xy.y(), -out.height_error_m);
  return Status::kOk;
}

}  // namespace detail

Status measure(const Camera& camera, const MetrologyParams& params, const Points2& px,
               const Vec3& rpy, Scalar height_m, Metrology& out) noexcept {
  out.bad_index = -1;
  if (!camera.validate().ok()) return Status::kInvalidArgument;
  if (px.rows() < 3) return Status::kTooFewFeatures;
  if (!rpy.allFinite()) return Status::kNonFinite;
  Points2 v_px;
  int bad = -1;
  const Status status = reproject_features(camera, px, rpy.x(), rpy.y(), v_px, &bad);
  if (status != Status::kOk) {
    out.bad_index = bad;
    return status;
  }
  return measure_virtual(camera, params, v_px, height_m, rpy.z(), out);
}

}  // namespace uavtrack
