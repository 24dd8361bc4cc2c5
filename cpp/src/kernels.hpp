#pragma once
// Internal per-step kernels shared by the public functions (which validate their parameters
// first) and by outer_loop_step (whose parameters are validated once, at configuration).
// Not installed; not part of the API.

#include "uavtrack/metrology.hpp"
#include "uavtrack/velocity_estimator.hpp"

namespace uavtrack::detail {

/// measure_virtual() without parameter validation and without the per-feature finiteness
/// check (the inputs must be finite); yaw given by its cosine and sine.
Status metrology_kernel(const Camera& camera, const MetrologyParams& params, const Points2& v_px,
                        Scalar height_m, Scalar cos_yaw, Scalar sin_yaw, Metrology& out) noexcept;

/// estimate_relative_velocity() without parameter validation and without the per-feature
/// finiteness check (the inputs must be finite); yaw given by its cosine and sine.
Status velocity_kernel(const Camera& camera, const VelocityEstimatorParams& params,
                       const Points2& v_px, const Points2& v_px_rate, Scalar height_m,
                       Scalar cos_yaw, Scalar sin_yaw, Scalar yaw_rate,
                       VelocityEstimate& out) noexcept;

/// The horizontal part of R_psi v (V to I) for yaw given by its cosine and sine.
inline Vec2 yaw_rotate_xy(Scalar cos_yaw, Scalar sin_yaw, const Vec3& v) noexcept {
  return Vec2(cos_yaw * v.x() - sin_yaw * v.y(), sin_yaw * v.x() + cos_yaw * v.y());
}

/// Euler rates (W(Phi) omega, paper eq. (2)) from the sines and cosines of roll and pitch.
inline Vec3 euler_rates_from_trig(Scalar sin_roll, Scalar cos_roll, Scalar sin_pitch,
                                  Scalar cos_pitch, const Vec3& omega_B) noexcept {
  const Scalar t = sin_pitch / cos_pitch, sec = Scalar(1) / cos_pitch;
  const Scalar q_s = sin_roll * omega_B.y(), r_c = cos_roll * omega_B.z();
  return Vec3(omega_B.x() + t * (q_s + r_c), cos_roll * omega_B.y() - sin_roll * omega_B.z(),
              sec * (q_s + r_c));
}

/// virtual_feature_velocities_from_euler_rates() with the sines and cosines of roll and pitch
/// given; the pixels and rates must be finite.
Status virtual_velocities_kernel(const Camera& camera, const Points2& px, const Points2& px_rate,
                                 Scalar sin_roll, Scalar cos_roll, Scalar sin_pitch,
                                 Scalar cos_pitch, Scalar roll_rate, Scalar pitch_rate,
                                 Points2& v_px, Points2& v_px_rate, int* bad_index) noexcept;

}  // namespace uavtrack::detail
