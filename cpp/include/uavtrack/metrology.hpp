#pragma once
// Vision metrology on the virtual image plane (paper eqs. (8)-(13), docs/model.md §4.2-§4.4).
//
// From N >= 3 non-collinear target features, the altimeter height h and the attitude:
//   centroid (8)            vp_g = mean_k vp_k                                   (px)
//   relative position (9)   rho_V = (h vu_g / f, h vn_g / f, h): target relative to UAV in V (m)
//   horizontal error        dxi_xy = -(R_psi rho_V)_xy: UAV minus target, inertial (m)
//   circle radius (10)      r = max_k |vp_k - vp_g|                              (px)
//   desired height (12)     z_d = h r / (sigma r_opt)                            (m)
//   height error            e_h = h - z_d (positive when too high); dxi_z = -e_h (NED)
// The constant-height alternative (the paper's third criterion) uses z_d = a set-point.

#include "uavtrack/camera.hpp"
#include "uavtrack/status.hpp"
#include "uavtrack/types.hpp"

namespace uavtrack {

/// How the height reference is formed.
enum class HeightMode : int {
  kObservationCircle = 0,  ///< z_d from the observation circle, eqs. (10)-(13)
  kConstantHeight = 1,     ///< z_d = height_setpoint_m
};

/// Metrology parameters. Defaults: the paper's Scenario 1 (r_opt = 40 px, sigma = 1).
struct MetrologyParams {
  Scalar r_opt_px = 40;           ///< optimal observation radius (px), > 0
  Scalar sigma = 1;               ///< radius scaling, 0 < sigma <= 1; r_d = sigma r_opt
  HeightMode height_mode = HeightMode::kObservationCircle;
  Scalar height_setpoint_m = 2;   ///< height reference in kConstantHeight mode (m), > 0
  /// Features count as collinear when the smaller principal spread of the virtual features is
  /// below collinearity_tol times the larger one (ratio of standard deviations), >= 0.
  Scalar collinearity_tol = Scalar(1e-6);

  [[nodiscard]] Check validate() const noexcept;
};

/// Everything the metrology derives from one image.
struct Metrology {
  Points2 virtual_px;                   ///< N x 2 centred virtual features (px)
  Vec2 centroid_px = Vec2::Zero();      ///< vp_g, eq. (8) (px)
  Scalar radius_px = 0;                 ///< r, eq. (10) (px)
  Vec3 rho_V = Vec3::Zero();            ///< target centroid relative to the UAV, in V, eq. (9) (m)
  Vec3 delta_xi_I = Vec3::Zero();       ///< error state: UAV minus desired point, NED (m)
  Scalar desired_height_m = 0;          ///< z_d (m)
  Scalar height_error_m = 0;            ///< e_h = h - z_d (m)
  int bad_index = -1;                   ///< first offending feature row on failure, else -1
};

/// Centroid (8) of N >= 1 virtual features (px).
Vec2 feature_centroid(const Points2& v_px) noexcept;

/// Radius (10): largest distance of a feature from the centroid (px).
Scalar observation_radius(const Points2& v_px, const Vec2& centroid_px) noexcept;

/// Eq. (9): the target centroid relative to the UAV in V (m) from the virtual centroid (px)
/// and the height above the target plane (m).
Vec3 relative_position_virtual(const Camera& camera, const Vec2& centroid_px,
                               Scalar height_m) noexcept;

/// Horizontal error state, UAV minus target, inertial (m): -(R_psi rho_V)_xy.
Vec2 horizontal_error_inertial(const Vec3& rho_V, Scalar yaw) noexcept;

/// Desired height (12) for the observation circle: z_d = h r / (sigma r_opt) (m).
Scalar desired_height(Scalar height_m, Scalar radius_px, const MetrologyParams& params) noexcept;

/// Metrology from centred virtual features v_px (N x 2), height h (m) and yaw (rad).
/// Status: kTooFewFeatures (N < 3), kNonFinite, kInvalidArgument (h <= 0 or bad params),
/// kCollinearFeatures. On failure `out` holds no valid estimate.
Status measure_virtual(const Camera& camera, const MetrologyParams& params, const Points2& v_px,
                       Scalar height_m, Scalar yaw, Metrology& out) noexcept;

/// Metrology from real-image pixels px (N x 2) seen at attitude rpy (rad) and height h (m):
/// reprojects with eq. (7), then measure_virtual(). Adds kBehindCamera (out.bad_index set).
Status measure(const Camera& camera, const MetrologyParams& params, const Points2& px,
               const Vec3& rpy, Scalar height_m, Metrology& out) noexcept;

}  // namespace uavtrack
