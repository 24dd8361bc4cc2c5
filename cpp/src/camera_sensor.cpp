#include "uavtrack/camera_sensor.hpp"

#include <cmath>
#include <limits>

#include "uavtrack/frames.hpp"

namespace uavtrack {

Check NoiseParams::validate() const noexcept {
  detail::Checker c;
  c.require(std::isfinite(pixel_std_px) && pixel_std_px >= 0, "pixel_std_px", "finite and >= 0", pixel_std_px)
      .require(std::isfinite(flow_std_px_s) && flow_std_px_s >= 0, "flow_std_px_s", "finite and >= 0",
               flow_std_px_s)
      .require(std::isfinite(gyro_std_rad_s) && gyro_std_rad_s >= 0, "gyro_std_rad_s", "finite and >= 0",
               gyro_std_rad_s)
      .require(std::isfinite(attitude_std_rad) && attitude_std_rad >= 0, "attitude_std_rad",
               "finite and >= 0", attitude_std_rad)
      .require(std::isfinite(altimeter_std_m) && altimeter_std_m >= 0, "altimeter_std_m",
               "finite and >= 0", altimeter_std_m);
  return c.result;
}

Check FaultParams::validate() const noexcept {
  auto probability = [](Scalar p) { return std::isfinite(p) && p >= 0 && p <= 1; };
  detail::Checker c;
  c.require(probability(frame_drop_probability), "frame_drop_probability", "in [0, 1]", frame_drop_probability)
      .require(std::isfinite(camera_latency_s) && camera_latency_s >= 0 && camera_latency_s <= 10,
               "camera_latency_s", "in [0, 10] s", camera_latency_s)
      .require(probability(feature_nan_probability), "feature_nan_probability", "in [0, 1]",
               feature_nan_probability)
      .require(probability(feature_outlier_probability), "feature_outlier_probability", "in [0, 1]",
               feature_outlier_probability)
      .require(std::isfinite(feature_outlier_px) && feature_outlier_px >= 0, "feature_outlier_px",
               "finite and >= 0", feature_outlier_px)
      .require(probability(altimeter_spike_probability), "altimeter_spike_probability", "in [0, 1]",
               altimeter_spike_probability)
      .require(std::isfinite(altimeter_spike_m), "altimeter_spike_m", "finite", altimeter_spike_m)
      .require(probability(altimeter_dropout_probability), "altimeter_dropout_probability", "in [0, 1]",
               altimeter_dropout_probability)
      .require(gyro_bias_rad_s.allFinite(), "gyro_bias_rad_s", "finite", gyro_bias_rad_s.sum())
      .require(std::isfinite(occlusion_start_s) && occlusion_start_s >= 0, "occlusion_start_s", "finite and >= 0",
               occlusion_start_s)
      .require(std::isfinite(occlusion_duration_s) && occlusion_duration_s >= 0, "occlusion_duration_s",
               "finite and >= 0", occlusion_duration_s);
  return c.result;
}

Check GroundParams::validate() const noexcept {
  detail::Checker c;
  c.require(features_per_image >= 0 && features_per_image <= kMaxFeatures, "features_per_image",
            "in [0, kMaxFeatures]", features_per_image);
  return c.result;
}

IdealCameraSensor::IdealCameraSensor(const Camera& camera, const TargetParams& target, const NoiseParams& noise,
                                     const FaultParams& faults, const GroundParams& ground,
                                     std::uint64_t stream) noexcept
    : camera_(camera),
      target_(target),
      noise_(noise),
      faults_(faults),
      ground_(ground),
      target_radius_m_((target.points_m.rowwise() - target.points_m.colwise().mean()).rowwise().norm().maxCoeff()),
      rng_pixel_(noise.seed, stream * 16 + kPixelStream),
      rng_flow_(noise.seed, stream * 16 + kFlowStream),
      rng_altimeter_(noise.seed, stream * 16 + kAltimeterStream),
      rng_fault_(noise.seed, stream * 16 + kFaultStream),
      rng_ground_(noise.seed, stream * 16 + kGroundStream) {}

bool IdealCameraSensor::happens(Scalar probability) noexcept {
  return probability > 0 && rng_fault_.uniform() < probability;
}

bool IdealCameraSensor::frame_dropped() noexcept { return happens(faults_.frame_drop_probability); }

void IdealCameraSensor::capture(const TruthSample& truth, VisionInput& frame) noexcept {
  constexpr Scalar kNaN = std::numeric_limits<Scalar>::quiet_NaN();
  const RigidBodyState& x = *truth.state;
  const int n = static_cast<int>(target_.points_m.rows());
  Points3 points_I(n, 3), points_vel(n, 3);
  for (int i = 0; i < n; ++i) {
    points_I.row(i) = target_.points_m.row(i) + truth.target_offset_I.transpose();
    points_vel.row(i) = truth.target_velocity_I.transpose();
  }
  ImageMeasurement image;
  observe(camera_, CameraPose{x.position_I, x.velocity_I, x.rpy, x.omega_B}, points_I, points_vel, image);
  for (int i = 0; i < n; ++i) {
    if (!image.visible(i)) continue;  // already NaN
    if (noise_.pixel_std_px > 0) {
      image.px(i, 0) += noise_.pixel_std_px * Scalar(rng_pixel_.normal());
      image.px(i, 1) += noise_.pixel_std_px * Scalar(rng_pixel_.normal());
    }
    if (noise_.flow_std_px_s > 0) {
      image.px_rate(i, 0) += noise_.flow_std_px_s * Scalar(rng_flow_.normal());
      image.px_rate(i, 1) += noise_.flow_std_px_s * Scalar(rng_flow_.normal());
    }
    if (happens(faults_.feature_nan_probability)) {
      image.px.row(i).setConstant(kNaN);
      image.px_rate.row(i).setConstant(kNaN);
    } else if (happens(faults_.feature_outlier_probability)) {
      const Scalar angle = Scalar(6.283185307179586) * Scalar(rng_fault_.uniform());
      image.px(i, 0) += faults_.feature_outlier_px * std::cos(angle);
      image.px(i, 1) += faults_.feature_outlier_px * std::sin(angle);
    }
  }
  const Scalar occluded_from = faults_.occlusion_start_s;
  if (faults_.occlusion_duration_s > 0 && truth.t_s >= occluded_from &&
      truth.t_s < occluded_from + faults_.occlusion_duration_s) {
    image.px.setConstant(kNaN);  // the target is hidden; the ground is not
    image.px_rate.setConstant(kNaN);
  }
  frame.features_px = image.px;
  frame.flow_px = image.px_rate;
  frame.rpy = truth.rpy_measured;
  frame.omega_B = truth.gyro_B;
  Scalar h = -x.position_I.z() +
             (noise_.altimeter_std_m > 0 ? noise_.altimeter_std_m * Scalar(rng_altimeter_.normal()) : 0);
  if (happens(faults_.altimeter_dropout_probability)) {
    h = kNaN;
  } else if (happens(faults_.altimeter_spike_probability)) {
    h += faults_.altimeter_spike_m;
  }
  frame.height_m = h;
  capture_ground(truth, frame);
}

void IdealCameraSensor::capture_ground(const TruthSample& truth, VisionInput& frame) noexcept {
  constexpr Scalar kNaN = std::numeric_limits<Scalar>::quiet_NaN();
  const int m = ground_.features_per_image;
  frame.ground_px.resize(m, 2);
  frame.ground_flow_px.resize(m, 2);
  if (m == 0) return;
  const RigidBodyState& x = *truth.state;
  const Mat3 R = rotation_from_euler(x.rpy);
  const Vec3 centroid = target_.points_m.colwise().mean().transpose() + truth.target_offset_I;
  Points3 points(m, 3);
  Mask valid(m);
  for (int j = 0; j < m; ++j) {
    // A pixel drawn uniformly over the image, and the ground point it sees (ray onto z = 0).
    const Scalar u = camera_.width_px * Scalar(rng_ground_.uniform());
    const Scalar n = camera_.height_px * Scalar(rng_ground_.uniform());
    const Vec3 d = R * Vec3((u - camera_.u0_px) / camera_.focal_px, (n - camera_.n0_px) / camera_.focal_px, 1);
    valid(j) = d.z() > Scalar(1e-6);
    const Vec3 P = valid(j) ? Vec3(x.position_I + (-x.position_I.z() / d.z()) * d) : Vec3::Zero();
    // The target covers the ground within its radius (with a 5 cm rim).
    if ((P - centroid).head<2>().norm() < target_radius_m_ + Scalar(0.05)) valid(j) = false;
    points.row(j) = P.transpose();
  }
  ImageMeasurement image;
  observe(camera_, CameraPose{x.position_I, x.velocity_I, x.rpy, x.omega_B}, points, Points3::Zero(m, 3), image);
  for (int j = 0; j < m; ++j) {
    if (!valid(j) || !image.visible(j)) {
      frame.ground_px.row(j).setConstant(kNaN);
      frame.ground_flow_px.row(j).setConstant(kNaN);
      continue;
    }
    Vec2 px = image.px.row(j).transpose(), flow = image.px_rate.row(j).transpose();
    if (noise_.pixel_std_px > 0) {
      px.x() += noise_.pixel_std_px * Scalar(rng_ground_.normal());
      px.y() += noise_.pixel_std_px * Scalar(rng_ground_.normal());
    }
    if (noise_.flow_std_px_s > 0) {
      flow.x() += noise_.flow_std_px_s * Scalar(rng_ground_.normal());
      flow.y() += noise_.flow_std_px_s * Scalar(rng_ground_.normal());
    }
    frame.ground_px.row(j) = px.transpose();
    frame.ground_flow_px.row(j) = flow.transpose();
  }
}

ImuModel::ImuModel(const NoiseParams& noise, const FaultParams& faults, std::uint64_t stream) noexcept
    : gyro_std_(noise.gyro_std_rad_s),
      attitude_std_(noise.attitude_std_rad),
      bias_(faults.gyro_bias_rad_s),
      rng_gyro_(noise.seed, stream * 16 + kGyroStream),
      rng_attitude_(noise.seed, stream * 16 + kAttitudeStream) {}

namespace {
// Three draws in a fixed order: z first, then y, then x. (The order the GCC builds of
// uavtrack 0.1 happened to use when the draws were constructor arguments, whose evaluation
// order C++ leaves unspecified; fixing it keeps every seeded run of 0.1 and makes it portable.)
Vec3 noise3(Rng& rng, Scalar std_dev) noexcept {
  if (!(std_dev > 0)) return Vec3::Zero();
  const Scalar z = std_dev * Scalar(rng.normal());
  const Scalar y = std_dev * Scalar(rng.normal());
  const Scalar x = std_dev * Scalar(rng.normal());
  return Vec3(x, y, z);
}
}  // namespace

void ImuModel::sample(const RigidBodyState& state, Vec3& gyro_B, Vec3& rpy) noexcept {
  gyro_B = state.omega_B + bias_ + noise3(rng_gyro_, gyro_std_);
  rpy = state.rpy + noise3(rng_attitude_, attitude_std_);
  rpy.z() = wrap_angle(rpy.z());
}

}  // namespace uavtrack
