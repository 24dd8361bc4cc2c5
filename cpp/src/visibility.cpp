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

namespace {

// sin and cos of roll (sp, cp) and pitch (st, ct) of the tilt R_tp = Ry(theta) Rx(phi) whose
// third column is the unit vector b (see the header); false when cos(roll) vanishes.
bool tilt_from_axis(const Vec3& b, Scalar& sp, Scalar& cp, Scalar& st, Scalar& ct) noexcept {
  sp = -b.y();
  const Scalar cp2 = Scalar(1) - sp * sp;
  if (!(cp2 > 0)) return false;
  cp = std::sqrt(cp2);
  st = b.x() / cp;
  ct = b.z() / cp;
  return true;
}

}  // namespace

Scalar view_violation_px(const Camera& camera, const Points2& v_px, const Vec3& b, Scalar margin) noexcept {
  constexpr Scalar kBehind = Scalar(1e9);  // a feature behind the camera: as bad as it gets
  Scalar sp, cp, st, ct;
  if (!tilt_from_axis(b, sp, cp, st, ct)) return kBehind;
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
    const Scalar scale = f / c3;
    const Scalar u = scale * c1 + camera.u0_px, n = scale * c2 + camera.n0_px;
    worst = std::max({worst, u_lo - u, u - u_hi, n_lo - n, n - n_hi});
  }
  return worst;
}

bool features_in_view(const Camera& camera, const Points2& v_px, const Vec3& b, Scalar margin) noexcept {
  // The same prediction as view_violation_px, tested without a division per feature:
  // u_lo <= u0 + f c1 / c3 <= u_hi  <=>  (u_lo - u0) c3 <= f c1 <= (u_hi - u0) c3 for c3 > 0.
  Scalar sp, cp, st, ct;
  if (!tilt_from_axis(b, sp, cp, st, ct)) return false;
  const Scalar f = camera.focal_px;
  const Scalar du_lo = margin - camera.u0_px, du_hi = camera.width_px - margin - camera.u0_px;
  const Scalar dn_lo = margin - camera.n0_px, dn_hi = camera.height_px - margin - camera.n0_px;
  for (Eigen::Index k = 0; k < v_px.rows(); ++k) {
    const Scalar qx = v_px(k, 0), qy = v_px(k, 1), qz = f;
    const Scalar c1 = f * (ct * qx - st * qz);
    const Scalar c2 = f * (st * sp * qx + cp * qy + ct * sp * qz);
    const Scalar c3 = st * cp * qx - sp * qy + ct * cp * qz;
    if (!(c3 > 0) || !(c1 >= du_lo * c3 && c1 <= du_hi * c3 && c2 >= dn_lo * c3 && c2 <= dn_hi * c3)) return false;
  }
  return true;
}

Scalar view_height_reference(const Camera& camera, const ViewParams& view, const ViewGeometry& g,
                             Scalar desired_height_m) noexcept {
  const Scalar half = std::min(camera.width_px, camera.height_px) / 2 - view.margin_px;
  if (!(half > 0)) return std::max(desired_height_m, view.max_height_m);
  const Scalar fit = g.height_m * (g.centroid_px.norm() + g.radius_px) / half;
  return std::max(desired_height_m, std::min(fit, view.max_height_m));
}

namespace {

// Whether the thrust vector u (after the limits) keeps the image within `allowed_px` of the
// margin box, at its tilt (body z axis u / |u| in V, current yaw) and half-way to it from the
// current tilt.
bool tilt_in_view(const Camera& camera, const ViewParams& view, const ViewGeometry& g, const Vec3& u,
                  Scalar allowed_px) noexcept {
  const Vec3 b(g.cos_yaw * u.x() + g.sin_yaw * u.y(), -g.sin_yaw * u.x() + g.cos_yaw * u.y(), u.z());
  const Vec3 end = b / b.norm();
  const Vec3 mid = (end + g.tilt_axis).normalized();
  if (allowed_px == 0) {  // the usual case: inside the box, no violation to measure
    return features_in_view(camera, *g.virtual_px, end, view.margin_px) &&
           features_in_view(camera, *g.virtual_px, mid, view.margin_px);
  }
  return view_violation_px(camera, *g.virtual_px, end, view.margin_px) <= allowed_px &&
         view_violation_px(camera, *g.virtual_px, mid, view.margin_px) <= allowed_px;
}

// The same for a force F (the limits applied first).
bool path_in_view(const PositionLoopParams& position, const Camera& camera, const ViewParams& view,
                  const ViewGeometry& g, const Vec3& F, Scalar allowed_px) noexcept {
  bool limited = false;
  Scalar u1 = 0;
  return tilt_in_view(camera, view, g, limited_thrust_vector(position, F, u1, limited), allowed_px);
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
  // 3. Scale the horizontal force until the predicted image stays inside. The usual case, the
  // unscaled command keeps the image inside, costs two predictions and no second extraction.
  Vec3 s;
  const Vec3 F = position_force(position, dxi, delta_v_I, s);
  PositionCommand full = out;
  Vec3 u = Vec3::Zero();
  const Status status = command_from_force(position, F, s, full, &u);
  if (status != Status::kOk) return status;
  if (tilt_in_view(camera, view, g, u, 0)) {
    out = full;
    return Status::kOk;  // view_scale = 1
  }
  // A command may not push the image further out than it is at the current tilt (when the
  // target is already beyond the margin, commands that bring it back stay allowed).
  const Scalar allowed = std::max(Scalar(0), view_violation_px(camera, *g.virtual_px, g.tilt_axis, view.margin_px));
  if (allowed > 0 && tilt_in_view(camera, view, g, u, allowed)) {
    out = full;
    return Status::kOk;
  }
  auto scaled = [&F](Scalar l) { return Vec3(l * F.x(), l * F.y(), F.z()); };
  Scalar lambda = 0;
  if (path_in_view(position, camera, view, g, scaled(0), allowed)) {
    Scalar lo = 0, hi = 1;  // lo feasible, hi not
    for (int i = 0; i < view.bisection_steps; ++i) {
      const Scalar mid = Scalar(0.5) * (lo + hi);
      (path_in_view(position, camera, view, g, scaled(mid), allowed) ? lo : hi) = mid;
    }
    lambda = lo;
  }
  const Status scaled_status = command_from_force(position, scaled(lambda), s, out);
  if (scaled_status == Status::kOk) out.view_scale = lambda;
  return scaled_status;
}

}  // namespace uavtrack
