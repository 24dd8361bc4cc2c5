#include "uavtrack/supervisor.hpp"

#include <algorithm>
#include <cmath>

namespace uavtrack {

Check SupervisorParams::validate() const noexcept {
  detail::Checker c;
  c.require(std::isfinite(hold_time_s) && hold_time_s >= 0, "hold_time_s", "finite and >= 0", hold_time_s)
      .require(std::isfinite(climb_rate_mps) && climb_rate_mps > 0, "climb_rate_mps", "finite and > 0",
               climb_rate_mps)
      .require(std::isfinite(max_height_m) && max_height_m > 0, "max_height_m", "finite and > 0", max_height_m)
      .require(std::isfinite(climb_gain) && climb_gain > 0, "climb_gain", "finite and > 0", climb_gain)
      .require(std::isfinite(climb_gain_i) && climb_gain_i >= 0, "climb_gain_i", "finite and >= 0", climb_gain_i)
      .require(std::isfinite(gate_margin_px) && gate_margin_px >= 0, "gate_margin_px", "finite and >= 0",
               gate_margin_px)
      .require(max_flow_px_s > 0, "max_flow_px_s", "> 0", max_flow_px_s)
      .require(max_feature_jump_px > 0, "max_feature_jump_px", "> 0", max_feature_jump_px)
      .require(max_height_rate_mps > 0, "max_height_rate_mps", "> 0", max_height_rate_mps)
      .require(std::isfinite(rate_filter_s) && rate_filter_s > 0, "rate_filter_s", "finite and > 0",
               rate_filter_s)
      .require(std::isfinite(reacquire_margin_px) && reacquire_margin_px >= 0, "reacquire_margin_px",
               "finite and >= 0", reacquire_margin_px);
  return c.result;
}

const char* tracking_mode_name(TrackingMode mode) noexcept {
  switch (mode) {
    case TrackingMode::kTracking: return "tracking";
    case TrackingMode::kHold: return "hold";
    case TrackingMode::kSearch: return "search";
  }
  return "unknown";
}

namespace {

bool usable_feature(const Camera& camera, const SupervisorParams& sp, const VisionInput& in,
                    const SupervisorState& s, Eigen::Index k) noexcept {
  const Scalar u = in.features_px(k, 0), n = in.features_px(k, 1);
  const Scalar du = in.flow_px(k, 0), dn = in.flow_px(k, 1);
  if (!std::isfinite(u) || !std::isfinite(n) || !std::isfinite(du) || !std::isfinite(dn)) return false;
  const Scalar m = sp.gate_margin_px;
  if (camera.enforce_fov && (u < -m || u > camera.width_px + m || n < -m || n > camera.height_px + m)) {
    return false;  // a real image has no pixels there (without a field of view, any pixel is real)
  }
  if (du * du + dn * dn > sp.max_flow_px_s * sp.max_flow_px_s) return false;
  if (k < s.has_prediction.size() && s.has_prediction(k)) {
    const Scalar eu = u - s.predicted_px(k, 0), en = n - s.predicted_px(k, 1);
    if (eu * eu + en * en > sp.max_feature_jump_px * sp.max_feature_jump_px) return false;
  }
  return true;
}

// The altimeter after its gate; updates the filtered climb rate.
bool gate_height(const SupervisorParams& sp, Scalar measured, Scalar dt, SupervisorState& s) noexcept {
  const bool plausible = std::isfinite(measured) && measured > 0 &&
                         (!s.has_height || std::abs(measured - s.height_m) <= sp.max_height_rate_mps * dt);
  if (!s.has_height) {
    if (!plausible) return false;
    s.height_m = measured;
    s.has_height = true;
    return true;
  }
  const Scalar predicted = s.height_m + s.climb_rate_mps * dt;
  const Scalar h = plausible ? measured : predicted;
  const Scalar alpha = dt / (sp.rate_filter_s + dt);
  s.climb_rate_mps += alpha * ((h - s.height_m) / dt - s.climb_rate_mps);
  s.height_m = h;
  return plausible;
}

// Level, keep yaw, climb at the search rate (until max_height_m): a PI loop on the
// altimeter-derived climb rate (the integral absorbs the mass mismatch; it is bounded).
PositionCommand search_command(const ControllerParams& params, const SupervisorParams& sp, Scalar dt,
                               SupervisorState& s) noexcept {
  if (!std::isfinite(s.climb_rate_mps)) s.climb_rate_mps = 0;
  const PositionLoopParams& pl = params.position;
  const Scalar target_rate = s.height_m < sp.max_height_m ? sp.climb_rate_mps : Scalar(0);
  const Scalar error = target_rate - s.climb_rate_mps;
  const Scalar limit = Scalar(0.5) * kGravity;  // the integral may add at most g/2
  s.climb_integral = std::clamp(s.climb_integral + sp.climb_gain_i * error * dt, -limit, limit);
  const Scalar thrust = pl.nominal_mass_kg * (kGravity + sp.climb_gain * error + s.climb_integral);
  PositionCommand c = s.command;  // an overflowing thrust keeps the last one
  if (!std::isfinite(thrust)) return c;
  c.thrust_N = std::clamp(thrust, pl.min_vertical_N, pl.max_thrust_N);
  c.attitude_rad = Vec3(0, 0, pl.yaw_setpoint_rad);
  c.force_I_N = Vec3(0, 0, -c.thrust_N);
  c.limited = c.thrust_N != thrust;
  return c;
}

bool degenerate(Status s) noexcept {
  return s == Status::kTooFewFeatures || s == Status::kCollinearFeatures ||
         s == Status::kRankDeficient || s == Status::kBehindCamera || s == Status::kNonFinite;
}

}  // namespace

Status supervised_outer_step(const ControllerParams& params, const SupervisorParams& supervisor,
                             const VisionInput& input, Scalar dt_s, SupervisorState& state,
                             OuterLoopResult& out, SupervisorReport& report) noexcept {
  report = SupervisorReport{};
  if (!std::isfinite(dt_s) || !(dt_s > 0)) return Status::kInvalidArgument;
  if (input.flow_px.rows() != input.features_px.rows()) return Status::kInvalidArgument;

  // 1. Gates.
  report.height_rejected = !gate_height(supervisor, input.height_m, dt_s, state);
  VisionInput gated;
  gated.rpy = input.rpy;
  gated.omega_B = input.omega_B;
  gated.height_m = state.height_m;
  const Eigen::Index n = input.features_px.rows();
  gated.features_px.resize(n, 2);
  gated.flow_px.resize(n, 2);
  Eigen::Index used = 0;
  Mask accepted(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    accepted(k) = usable_feature(params.camera, supervisor, input, state, k);
    if (!accepted(k)) continue;
    gated.features_px.row(used) = input.features_px.row(k);
    gated.flow_px.row(used) = input.flow_px.row(k);
    ++used;
  }
  // Predictions for the next frame, from the accepted features only: a rejected feature has
  // no prediction next frame and is judged by the other gates alone (so one outlier cannot
  // lock a feature out for good).
  state.predicted_px.resize(n, 2);
  state.has_prediction.resize(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    state.has_prediction(k) = accepted(k);
    if (accepted(k)) state.predicted_px.row(k) = input.features_px.row(k) + dt_s * input.flow_px.row(k);
  }
  gated.features_px.conservativeResize(used, 2);
  gated.flow_px.conservativeResize(used, 2);
  report.features_used = static_cast<int>(used);
  report.features_rejected = static_cast<int>(n - used);

  // 2. The outer loop, when it has something to work with.
  // Tracking goes on with any 3 usable features; a lost (or never seen) target is taken back
  // only when every feature is usable (with reacquire_all_features): a partial view biases the
  // centroid and the radius, and the correction it commands tilts the camera off the target.
  // With the field of view enforced, it must also lie reacquire_margin_px inside the image: the
  // correction tilts the camera by up to max_tilt_rad, which moves the image by f tan(tilt).
  const bool tracking = state.mode == TrackingMode::kTracking && state.ever_tracked;
  bool ready = used >= 3;
  if (!tracking && supervisor.reacquire_all_features) {
    ready = used == n && n >= 3;
    const Scalar m = supervisor.reacquire_margin_px;
    for (Eigen::Index k = 0; ready && params.camera.enforce_fov && k < used; ++k) {
      const Scalar u = gated.features_px(k, 0), v = gated.features_px(k, 1);
      ready = u >= m && u <= params.camera.width_px - m && v >= m && v <= params.camera.height_px - m;
    }
  }
  Status status = Status::kTargetNotVisible;
  if (ready && state.has_height && input.rpy.allFinite() && input.omega_B.allFinite()) {
    status = outer_loop_step(params, gated, out);
  }
  report.outer_status = status;
  if (status == Status::kOk) {
    report.target_reacquired = state.has_command && state.mode != TrackingMode::kTracking && state.ever_tracked;
    report.target_acquired = !state.ever_tracked && state.has_command;
    state.ever_tracked = true;
    state.mode = TrackingMode::kTracking;
    state.command = out.command;
    state.has_command = true;
    state.time_lost_s = 0;
    state.last_delta_xi = out.metrology.delta_xi_I;
    state.last_delta_v = out.velocity.delta_v_I;
    return Status::kOk;
  }
  if (status != Status::kTargetNotVisible && !degenerate(status) && status != Status::kSingularAttitude) {
    return status;  // invalid parameters: a configuration error, not a lost target
  }
  // 3. Lost: hold, then search. Never seen: search from the start.
  if (!state.ever_tracked) {
    state.mode = TrackingMode::kSearch;
    state.time_lost_s += state.has_command ? dt_s : Scalar(0);
    if (!state.has_height) return Status::kTargetNotVisible;  // not even a height: nothing to fly on
  } else if (state.mode == TrackingMode::kTracking) {
    state.mode = TrackingMode::kHold;
    state.time_lost_s = 0;
    report.target_lost = true;
  } else {
    state.time_lost_s += dt_s;
  }
  if (state.mode == TrackingMode::kHold && state.time_lost_s >= supervisor.hold_time_s) {
    state.mode = TrackingMode::kSearch;
    state.climb_integral = 0;
  }
  if (state.mode == TrackingMode::kHold) {
    // The position loop on the last estimate of the position error, with the velocity error
    // taken as zero: steer toward where the target was last seen without building up speed
    // (a propagated estimate accelerates the vehicle into a fast drift once it levels off).
    position_loop(params.position, state.last_delta_xi, Vec3::Zero(), state.command);
  } else if (state.mode == TrackingMode::kSearch) {
    state.command = search_command(params, supervisor, dt_s, state);
  }
  state.has_command = true;
  return Status::kOk;
}

}  // namespace uavtrack
