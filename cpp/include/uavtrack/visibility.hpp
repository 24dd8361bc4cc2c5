#pragma once
// The visibility-aware outer loop (docs/model.md §10): keep every target feature a margin
// inside the real image while the position loop moves the vehicle.
//
// A body-fixed downward camera tilts with the thrust: to accelerate toward a target the vehicle
// tilts toward it and the optical axis swings the other way, pushing the target out of the
// image. The virtual image does not depend on roll and pitch, so the real image at any tilt is
// known before the vehicle tilts: for a virtual feature q = [vu, vn, f] (centred virtual
// pixels, frame V) and a tilt R_tp (roll and pitch), the camera ray is c = R_tp^T q and the
// pixel u = f c1 / c3 + u0, n = f c2 / c3 + n0 (the inverse of eq. (7)). The tilt of a
// commanded thrust u = -F is the one whose body z axis is u / |u| (eq. (43)), expressed here
// without trigonometry: for b = R_psi^T u / |u|, sin(phi) = -b2, cos(phi) = sqrt(1 - b2^2),
// sin(theta) = b1 / cos(phi), cos(theta) = b3 / cos(phi).
//
// Three measures, each inactive when the target is centred (then the command is the paper's
// law exactly):
//   1. approach speed limited with height: the horizontal position error the loop sees is
//      capped at |dxi_xy| <= (K_D / K_P) * approach_rate_per_s * h, so that the approach speed
//      the PD loop settles to (K_P dxi + K_D dv = 0) is at most approach_rate_per_s * h;
//   2. a height reference above z_d while the target is off-centre: z_ref = max(z_d,
//      min(h (|vp_g| + r) / (min(W, H) / 2 - margin), max_height_m)), the height at which the
//      target's offset plus its observation radius fits the image (a higher camera sees a wider
//      ground patch); it equals z_d when centred if sigma r_opt <= min(W, H) / 2 - margin;
//   3. the horizontal part of the force F of eq. (20) (never the vertical part) scaled by the
//      largest lambda in [0, 1] for which every feature, predicted at the commanded tilt and
//      half-way to it from the current tilt, lies margin_px inside the image -- or, when the
//      image at the current tilt is already beyond that box, no further beyond it than now (so
//      commands that bring it back stay allowed): lambda = 1 when that holds, else a bisection
//      of fixed length (bisection_steps), else 0.
// Bounded time: at most (bisection_steps + 2) * 2 * N predictions; no allocation.

#include "uavtrack/camera.hpp"
#include "uavtrack/position_loop.hpp"
#include "uavtrack/status.hpp"
#include "uavtrack/types.hpp"

namespace uavtrack {

struct ViewParams {
  bool keep_in_view = false;          ///< off: the paper's outer loop
  Scalar margin_px = 2;               ///< features are kept this far inside the image (px), >= 0
  Scalar approach_rate_per_s = Scalar(0.5);  ///< max horizontal approach speed per metre of height (1/s), > 0
  Scalar max_height_m = 10;           ///< the raised height reference stays below this (m), > 0
  int bisection_steps = 8;            ///< iterations of the search for lambda, in [1, 30]

  [[nodiscard]] Check validate() const noexcept;
};

/// What the loop knows of the image this frame.
struct ViewGeometry {
  const Points2* virtual_px = nullptr;  ///< N x 2 centred virtual features (px)
  Vec2 centroid_px = Vec2::Zero();      ///< their centroid (px)
  Scalar radius_px = 0;                 ///< observation radius r (px)
  Scalar height_m = 0;                  ///< altimeter (m), > 0
  Scalar cos_yaw = 1, sin_yaw = 0;      ///< of the current yaw (the virtual frame)
  Vec3 tilt_axis = Vec3::UnitZ();       ///< current body z axis in V: R_tp e3 = (c_phi s_theta, -s_phi, c_phi c_theta)
};

/// How far (px) the worst virtual feature, seen at the tilt whose body z axis in V is `b`
/// (unit), lies beyond the box `margin_px` inside the image: <= 0 when all are inside, 1e9 when
/// one is behind the camera.
Scalar view_violation_px(const Camera& camera, const Points2& virtual_px, const Vec3& b, Scalar margin_px) noexcept;

/// Whether every virtual feature, seen at the tilt whose body z axis in V is `b` (unit), lies
/// `margin_px` inside the image (and in front of the camera).
bool features_in_view(const Camera& camera, const Points2& virtual_px, const Vec3& b, Scalar margin_px) noexcept;

/// The height reference of measure 2 (m).
Scalar view_height_reference(const Camera& camera, const ViewParams& view, const ViewGeometry& g,
                             Scalar desired_height_m) noexcept;

/// The position loop with measures 1-3 for an error state (dxi, dv) whose z component uses the
/// paper's z_d (`desired_height_m`). out.view_scale is lambda. Returns kOk or kNonFinite (out
/// untouched), as position_loop().
Status view_aware_position_loop(const PositionLoopParams& position, const Camera& camera, const ViewParams& view,
                                const ViewGeometry& g, Scalar desired_height_m, const Vec3& delta_xi_I,
                                const Vec3& delta_v_I, PositionCommand& out) noexcept;

}  // namespace uavtrack
