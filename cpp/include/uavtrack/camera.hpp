#pragma once
// The downward-looking pinhole camera (paper eqs. (5)-(6), docs/model.md §3).
//
// The camera frame C coincides with the body frame B: the optical axis is +Z_b, the image
// axis u runs along X_b and the image axis n along Y_b. Pixels are (u, n).

#include "uavtrack/status.hpp"
#include "uavtrack/types.hpp"

namespace uavtrack {

/// Camera intrinsics. Defaults: the paper's camera (f = 213 px, 160 x 120, centre (80, 60)).
struct Camera {
  Scalar focal_px = 213;    ///< focal length divided by pixel size (px), > 0
  Scalar width_px = 160;    ///< image width (px), > 0
  Scalar height_px = 120;   ///< image height (px), > 0
  Scalar u0_px = 80;        ///< principal point, u (px)
  Scalar n0_px = 60;        ///< principal point, n (px)
  bool enforce_fov = false; ///< drop points outside the image (off in the paper presets)

  /// First invalid field, or ok.
  [[nodiscard]] Check validate() const noexcept;
};

/// Camera coordinates (m) of an inertial point P_I (NED, m) seen from a camera at xi_I (NED, m)
/// with attitude R_IB, eq. (5): p_C = R_IB^T (P_I - xi_I).
Vec3 camera_point(const Vec3& P_I, const Vec3& xi_I, const Mat3& R_IB) noexcept;

/// Velocity of p_C for a camera at xi_I moving with v_I and rotating with omega_B (rad/s,
/// body frame), seeing a point moving with Pdot_I: pdot_C = -omega_B x p_C + R_IB^T (Pdot_I - v_I).
Vec3 camera_point_velocity(const Vec3& p_C, const Mat3& R_IB, const Vec3& omega_B,
                           const Vec3& v_I, const Vec3& Pdot_I) noexcept;

/// Pixel of a camera-frame point, eq. (6): u = f x/z + u0, n = f y/z + n0.
/// Returns kBehindCamera when z <= 0 (px untouched), kNonFinite on NaN/inf.
Status project(const Camera& camera, const Vec3& p_C, Vec2& px) noexcept;

/// Exact pixel velocity (px/s) of a point at p_C (m) moving with pdot_C (m/s): the time
/// derivative of eq. (6). Requires p_C.z() > 0.
Vec2 pixel_velocity(const Camera& camera, const Vec3& p_C, const Vec3& pdot_C) noexcept;

/// Jacobian d(px)/d(p_C) of eq. (6) (2 x 3, px/m). Requires p_C.z() > 0.
Mat23 projection_jacobian(const Camera& camera, const Vec3& p_C) noexcept;

/// Whether a pixel (px) lies inside the image [0, width] x [0, height].
bool in_image(const Camera& camera, const Vec2& px) noexcept;

/// Kinematic state of the camera (= body) needed to image a scene.
struct CameraPose {
  Vec3 position_I = Vec3::Zero();  ///< xi, NED (m)
  Vec3 velocity_I = Vec3::Zero();  ///< v, NED (m/s)
  Vec3 rpy = Vec3::Zero();         ///< (roll, pitch, yaw), rad
  Vec3 omega_B = Vec3::Zero();     ///< body rates (rad/s)
};

/// What a camera sees of N points: pixels, exact pixel velocities and visibility.
/// Entries of points that are not visible are NaN.
struct ImageMeasurement {
  Points2 px;        ///< N x 2 pixel coordinates (px)
  Points2 px_rate;   ///< N x 2 pixel velocities, optic flow (px/s)
  Mask visible;      ///< N flags: in front of the camera (and inside the image if enforced)
  int visible_count = 0;
};

/// Images N points P_I (N x 3, m) moving with velocities Pdot_I (N x 3, m/s).
/// A point is visible when it is in front of the camera and, if camera.enforce_fov, inside
/// the image. Returns kNonFinite on NaN/inf input, kInvalidArgument when the row counts differ.
Status observe(const Camera& camera, const CameraPose& pose, const Points3& P_I,
               const Points3& Pdot_I, ImageMeasurement& out) noexcept;

/// Copies the visible rows of a measurement into px and px_rate (compacted, in order);
/// returns how many.
int gather_visible(const ImageMeasurement& measurement, Points2& px, Points2& px_rate) noexcept;

}  // namespace uavtrack
