#pragma once
// Virtual-camera reprojection (paper eq. (7), docs/model.md §4.1) and its exact derivative.
//
// The virtual camera frame V shares the camera's origin but is rotated by R_psi only: its
// image plane stays parallel to the ground. A real pixel (u, n) is reprojected through
//   p~ = [u - u0, n - n0, f]^T,  q = R_thetaphi p~,  (vu, vn) = f (q1, q2) / q3,
// giving centred virtual coordinates (virtual principal point (0, 0)). Defined for q3 > 0.
// For a given scene the virtual features do not change when only roll or pitch changes.

#include "uavtrack/camera.hpp"
#include "uavtrack/status.hpp"
#include "uavtrack/types.hpp"

namespace uavtrack {

/// A reprojected feature with the Jacobians of the reprojection map.
struct VirtualProjection {
  Vec2 v_px = Vec2::Zero();       ///< centred virtual pixel (vu, vn) (px)
  Mat2 J_v_px = Mat2::Zero();     ///< d(vu, vn) / d(u, n) (px/px)
  Mat2 J_v_rp = Mat2::Zero();     ///< d(vu, vn) / d(roll, pitch) (px/rad)
};

/// Reprojects one real pixel px (px) seen at (roll, pitch) (rad) onto the virtual image plane.
/// Returns kBehindCamera when q3 <= 0, kNonFinite on NaN/inf input.
Status reproject_to_virtual(const Camera& camera, const Vec2& px, Scalar roll, Scalar pitch,
                            Vec2& v_px) noexcept;

/// Same, with the exact Jacobians of the map (for optic-flow conversion).
Status reproject_to_virtual(const Camera& camera, const Vec2& px, Scalar roll, Scalar pitch,
                            VirtualProjection& out) noexcept;

/// Reprojects N real pixels (N x 2). On failure, *bad_index (if given) is the first bad row.
Status reproject_features(const Camera& camera, const Points2& px, Scalar roll, Scalar pitch,
                          Points2& v_px, int* bad_index = nullptr) noexcept;

/// Virtual features and their exact velocities from real pixels px (N x 2, px), their measured
/// velocities px_rate (N x 2, px/s), the attitude rpy (rad) and body rates omega_B (rad/s):
///   d(v_px)/dt = J_v_px * px_rate + J_v_rp * (roll_rate, pitch_rate),  (roll_rate, pitch_rate)
/// from W(Phi) omega_B. Returns kSingularAttitude at |cos(pitch)| ~ 0, kBehindCamera or
/// kNonFinite with *bad_index the first bad row, kInvalidArgument if row counts differ.
Status virtual_feature_velocities(const Camera& camera, const Points2& px, const Points2& px_rate,
                                  const Vec3& rpy, const Vec3& omega_B, Points2& v_px,
                                  Points2& v_px_rate, int* bad_index = nullptr) noexcept;

/// The same with the roll and pitch Euler rates (rad/s) given directly (e.g. by an AHRS, or
/// computed once per frame by the caller) instead of body rates.
Status virtual_feature_velocities_from_euler_rates(const Camera& camera, const Points2& px,
                                                   const Points2& px_rate, Scalar roll,
                                                   Scalar pitch, Scalar roll_rate,
                                                   Scalar pitch_rate, Points2& v_px,
                                                   Points2& v_px_rate,
                                                   int* bad_index = nullptr) noexcept;

}  // namespace uavtrack
