#include "uavtrack/visibility.hpp"

#include <algorithm>
#include <cmath>

namespace uavtrack {

Check ViewParams::validate() const noexcept {
  detail::Checker c;
  c.require(std::isfinite(margin_px) && margin_px >= 0, "margin_px", "finite and >= 0", margin_px)
      .require(std::isfinite(approach_rate_per_s) && approach_rate_per_s > 0, "approach_rate_per_s",
               "finite and > 0", approach_rate_per_s)
      .require(std::isfinite(max_height_m) && max_height_m > 0, "max_height_m", "finite and > 0", max_height_m)
      .require(bisection_steps >= 1 && bisection_steps <= 30, "bisection_steps", "in [1, 30]", bisection_steps);
  return c.result;
}

Scalar view_violation_px(const Camera& camera, const Points2& v_px, const Vec3& b, Scalar margin) noexcept {
  constexpr Scalar kBehind = Scalar(1e9);  // a feature behind the camera: as bad as it gets
  // R_tp = Ry(theta) Rx(phi) from its third column b (see the header).
  const Scalar sp = -b.y();
  const Scalar cp2 = Scalar(1) - sp * sp;
  if (!(cp2 > 0)) return kBehind;
  const Scalar cp = std::sqrt(cp2);
  const Scalar st = b.x() / cp, ct = b.z() / cp;
  const Scalar f = camera.focal_px;
  const Scalar u_lo = margin, u_hi = camera.width_px - margin;
  const Scalar n_lo = margin, n_hi = camera.height_px - margin;
  Scalar worst = 0;
  for (Eigen::Index k = 0; k < v_px.rows(); ++k) {
    const Scalar qx = v_px(k, 0), qy = v_px(k, 1), qz = f;
    // c = R_tp^T q, rows of R_tp^T = columns of R_tp:
    // R_tp = [[ct, st sp, st cp], [0, cp, -sp], [-st, ct sp, ct cp]].
    const Scalar c1 = ct * qx - st * qz;
    const Scalar c2 = st * sp * qx + cp * qy + ct * sp * qz;
    const Scalar c3 = st * cp * qx - sp * qy + ct * cp * qz;
    if (!(c3 > 0)) return kBehind;
    const Scalar u = f * c1 / c3 + camera.u0_px, n = f * c2 / c3 + camera.n0_px;
    worst = std::max({worst, u_lo - u, u - u_hi, n_lo - n, n - n_hi});
  }
  return worst;
}

bool features_in_view(const Camera& camera, const Points2& v_px, const Vec3& b, Scalar margin) noexcept {
  return !(view_violation_px(camera, v_px, b, margin) > 0);
}

Scalar view_height_reference(const Camera& camera, const ViewParams& view, const ViewGeometry& g,
                             Scalar desired_height_m) noexcept {
  const Scalar half = std::min(camera.width_px, camera.height_px) / 2 - view.margin_px;
  if (!(half > 0)) return std::max(desired_height_m, view.max_height_m);
  const Scalar fit = g.height_m * (g.centroid_px.norm() + g.radius_px) / half;
  return std::max(desired_height_m, std::min(fit, view.max_height_m));
}

namespace {

// Whether the command keeps the image within `allowed_px` of the margin box, at the commanded
// tilt (the body z axis u / |u| in V, current yaw) and half-way to it from the current tilt.
bool path_in_view(const PositionLoopParams& position, const Camera& camera, const ViewParams& view,
                  const ViewGeometry& g, const Vec3& F, Scalar allowed_px) noexcept {
  bool limited = false;
  Scalar u1 = 0;
  const Vec3 u = limited_thrust_vector(position, F, u1, limited);
  const Vec3 b(g.cos_yaw * u.x() + g.sin_yaw * u.y(), -g.sin_yaw * u.x() + g.cos_yaw * u.y(), u.z());
  const Vec3 end = b / b.norm();
  if (view_violation_px(camera, *g.virtual_px, end, view.margin_px) > allowed_px) return false;
  const Vec3 mid = (end + g.tilt_axis).normalized();
  return view_violation_px(camera, *g.virtual_px, mid, view.margin_px) <= allowed_px;
}

}  // namespace

Status view_aware_position_loop(const PositionLoopParams& position, const Camera& camera, const ViewParams& view,
                                const ViewGeometry& g, Scalar desired_height_m, const Vec3& delta_xi_I,
                                const Vec3& delta_v_I, PositionCommand& out) noexcept {
  if (!delta_xi_I.allFinite() || !delta_v_I.allFinite() || g.virtual_px == nullptr) return Status::kNonFinite;
  Vec3 dxi = delta_xi_I;
  // 1. Approach speed limited with height.
  const Scalar ratio = std::min(position.K_D.x() / position.K_P.x(), position.K_D.y() / position.K_P.y());
  const Scalar max_xy = ratio * view.approach_rate_per_s * g.height_m;
  const Scalar xy = dxi.head<2>().norm();
  if (xy > max_xy) dxi.head<2>() *= max_xy / xy;
  // 2. Height reference: dxi_z = z_ref - h instead of z_d - h.
  dxi.z() += view_height_reference(camera, view, g, desired_height_m) - desired_height_m;
  // 3. Scale the horizontal force until the predicted image stays inside.
  Vec3 s;
  const Vec3 F = position_force(position, dxi, delta_v_I, s);
  // A command may not push the image further out than it is at the current tilt (when the
  // target is already beyond the margin, commands that bring it back stay allowed). The usual
  // case, the command keeps the image inside, is checked first and costs two predictions.
  Scalar lambda = 1;
  Scalar allowed = 0;
  if (!path_in_view(position, camera, view, g, F, 0) &&
      !((allowed = std::max(Scalar(0), view_violation_px(camera, *g.virtual_px, g.tilt_axis, view.margin_px))) > 0 &&
        path_in_view(position, camera, view, g, F, allowed))) {
    auto scaled = [&F](Scalar l) { return Vec3(l * F.x(), l * F.y(), F.z()); };
    if (!path_in_view(position, camera, view, g, scaled(0), allowed)) {
      lambda = 0;
    } else {
      Scalar lo = 0, hi = 1;  // lo feasible, hi not
      for (int i = 0; i < view.bisection_steps; ++i) {
        const Scalar mid = Scalar(0.5) * (lo + hi);
        (path_in_view(position, camera, view, g, scaled(mid), allowed) ? lo : hi) = mid;
      }
      lambda = lo;
    }
  }
  const Status status = command_from_force(position, Vec3(lambda * F.x(), lambda * F.y(), F.z()), s, out);
  if (status == Status::kOk) out.view_scale = lambda;
  return status;
}

}  // namespace uavtrack
