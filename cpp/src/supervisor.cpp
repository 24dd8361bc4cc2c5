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
      .require(height_reset_frames >= 1, "height_reset_frames", ">= 1", height_reset_frames)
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

const char* event_kind_name(EventKind kind) noexcept {
  switch (kind) {
    case EventKind::kTargetLost: return "target_lost";
    case EventKind::kTargetReacquired: return "target_reacquired";
    case EventKind::kTargetAcquired: return "target_acquired";
  }
  return "unknown";
}

Transition next_mode(TrackingMode from, FrameEvent event, bool ever_tracked, bool first_frame,
                     bool hold_expired) noexcept {
  const bool seen = event == FrameEvent::kTargetSeen;
  switch (from) {
    case TrackingMode::kTracking:
      if (seen) return {TrackingMode::kTracking, false, EventKind::kTargetLost};
      return {hold_expired ? TrackingMode::kSearch : TrackingMode::kHold, true, EventKind::kTargetLost};
    case TrackingMode::kHold:
      if (seen) return {TrackingMode::kTracking, true, EventKind::kTargetReacquired};
      return {hold_expired ? TrackingMode::kSearch : TrackingMode::kHold, false, EventKind::kTargetLost};
    case TrackingMode::kSearch:
      if (!seen) return {TrackingMode::kSearch, false, EventKind::kTargetLost};
      if (ever_tracked) return {TrackingMode::kTracking, true, EventKind::kTargetReacquired};
      return {TrackingMode::kTracking, !first_frame, EventKind::kTargetAcquired};
  }
  return {TrackingMode::kSearch, false, EventKind::kTargetLost};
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

// The feature gates: the accepted rows of `input` into `gated` (same order), and the
// predictions for the next frame from the accepted rows only (a rejected feature has no
// prediction next frame and is judged by the other gates alone, so one outlier cannot lock a
// feature out for good). Returns the number of accepted rows.
Eigen::Index gate_features(const Camera& camera, const SupervisorParams& sp, const VisionInput& input,
                           Scalar dt_s, SupervisorState& s, VisionInput& gated) noexcept {
  const Eigen::Index n = input.features_px.rows();
  gated.features_px.resize(n, 2);
  gated.flow_px.resize(n, 2);
  Mask accepted(n);
  Eigen::Index used = 0;
  for (Eigen::Index k = 0; k < n; ++k) {
    accepted(k) = usable_feature(camera, sp, input, s, k);
    if (!accepted(k)) continue;
    gated.features_px.row(used) = input.features_px.row(k);
    gated.flow_px.row(used) = input.flow_px.row(k);
    ++used;
  }
  s.predicted_px.resize(n, 2);
  s.has_prediction.resize(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    s.has_prediction(k) = accepted(k);
    if (accepted(k)) s.predicted_px.row(k) = input.features_px.row(k) + dt_s * input.flow_px.row(k);
  }
  gated.features_px.conservativeResize(used, 2);
  gated.flow_px.conservativeResize(used, 2);
  return used;
}

// Whether the gated features may be flown on. Tracking goes on with any 3 usable features; a
// lost (or never seen) target is taken back only when every feature is usable (with
// reacquire_all_features): a partial view biases the centroid and the radius, and the
// correction it commands tilts the camera off the target. With the field of view enforced, it
// must also lie reacquire_margin_px inside the image: the correction tilts the camera by up to
// max_tilt_rad, which moves the image by f tan(tilt).
bool features_ready(const Camera& camera, const SupervisorParams& sp, const SupervisorState& s,
                    const VisionInput& gated, Eigen::Index total) noexcept {
  const Eigen::Index used = gated.features_px.rows();
  if (s.mode == TrackingMode::kTracking || !sp.reacquire_all_features) return used >= 3;
  if (used != total || total < 3) return false;
  if (!camera.enforce_fov) return true;
  const Scalar m = sp.reacquire_margin_px;
  for (Eigen::Index k = 0; k < used; ++k) {
    const Scalar u = gated.features_px(k, 0), v = gated.features_px(k, 1);
    if (u < m || u > camera.width_px - m || v < m || v > camera.height_px - m) return false;
  }
  return true;
}

// Level, keep yaw, climb at the search rate (until max_height_m): a PI loop on the
// altimeter-derived climb rate (the integral absorbs the mass mismatch; it is bounded).
PositionCommand climb_command(const ControllerParams& params, const SupervisorParams& sp, Scalar dt,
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

// The search: level and climb, and with a velocity over ground also hold the horizontal position
// of the point where the target was last seen (the start point if it never was).
PositionCommand search_command(const ControllerParams& params, const SupervisorParams& sp, Scalar dt,
                               SupervisorState& s) noexcept {
  PositionCommand c = climb_command(params, sp, dt, s);
  if (!s.has_ground_velocity) return c;
  const PositionLoopParams& pl = params.position;
  const Vec3 e = (s.ever_tracked ? s.last_delta_xi : Vec3::Zero()) + s.displacement_I;
  const Scalar m = pl.nominal_mass_kg;
  const Vec3 F(-m * (pl.K_P.x() * e.x() + pl.K_D.x() * s.ground_velocity_I.x()),
               -m * (pl.K_P.y() * e.y() + pl.K_D.y() * s.ground_velocity_I.y()), -c.thrust_N);
  PositionCommand held = c;
  if (command_from_force(pl, F, Vec3::Zero(), held) == Status::kOk) {
    held.limited = held.limited || c.limited;
    return held;
  }
  return c;
}

// Statuses of outer_loop_step that mean "this view cannot be flown on" (the target counts as
// not seen), as opposed to a configuration error.
bool unusable_view(Status s) noexcept {
  return s == Status::kTooFewFeatures || s == Status::kCollinearFeatures || s == Status::kDegenerateView ||
         s == Status::kRankDeficient || s == Status::kBehindCamera || s == Status::kNonFinite ||
         s == Status::kSingularAttitude;
}

// Runs the outer loop when the frame has what it needs; the status says why not otherwise.
Status try_outer_loop(const ControllerParams& params, const SupervisorParams& sp, const VisionInput& input,
                      const SupervisorState& s, const VisionInput& gated, OuterLoopResult& out) noexcept {
  if (!features_ready(params.camera, sp, s, gated, input.features_px.rows())) return Status::kTargetNotVisible;
  if (!s.has_height) return Status::kNoAltimeter;
  if (!input.rpy.allFinite() || !input.omega_B.allFinite()) return Status::kNonFinite;
  return outer_loop_step(params, gated, out);
}

// The command of the mode the transition entered (tracking: the outer loop's).
void fly_mode(const ControllerParams& params, const SupervisorParams& sp, Scalar dt_s,
              const OuterLoopResult& out, SupervisorState& s, SupervisorReport& report) noexcept {
  switch (s.mode) {
    case TrackingMode::kTracking:
      s.command = out.command;
      s.last_delta_xi = out.metrology.delta_xi_I;
      s.last_delta_v = out.velocity.delta_v_I;
      break;
    case TrackingMode::kHold:
      // The position loop on the last estimate of the position error, with the velocity error
      // taken as zero: steer toward where the target was last seen without building up speed
      // (a propagated estimate accelerates the vehicle into a fast drift once it levels off).
      // On overflow the loop leaves the command as it was; the report says so.
      if (s.has_ground_velocity || params.view.keep_in_view) {
        Vec3 xi = s.last_delta_xi + Vec3(s.displacement_I.x(), s.displacement_I.y(), 0);
        if (params.view.keep_in_view) {  // the approach speed limit of visibility.hpp, measure 1
          const PositionLoopParams& pl = params.position;
          const Scalar max_xy = std::min(pl.K_D.x() / pl.K_P.x(), pl.K_D.y() / pl.K_P.y()) *
                                params.view.approach_rate_per_s * s.height_m;
          const Scalar xy = xi.head<2>().norm();
          if (xy > max_xy) xi.head<2>() *= max_xy / xy;
        }
        const Vec3 v = s.has_ground_velocity ? Vec3(s.ground_velocity_I.x(), s.ground_velocity_I.y(), 0) : Vec3::Zero();
        report.position_status = position_loop(params.position, xi, v, s.command);
      } else {
        report.position_status = position_loop(params.position, s.last_delta_xi, Vec3::Zero(), s.command);
      }
      break;
    case TrackingMode::kSearch:
      s.command = search_command(params, sp, dt_s, s);
      break;
  }
}

}  // namespace

bool gate_height(const SupervisorParams& sp, Scalar measured, Scalar dt, SupervisorState& s,
                 bool& reset) noexcept {
  reset = false;
  const bool sane = std::isfinite(measured) && measured > 0;
  if (!s.has_height) {  // no height known (never, or the prediction left the valid range)
    if (!sane) return false;
    reset = s.height_m != 0;  // 0 only before the first reading
    s.height_m = measured;
    s.climb_rate_mps = 0;
    s.has_height = true;
    s.height_rejections = 0;
    return true;
  }
  const Scalar predicted = s.height_m + s.climb_rate_mps * dt;
  const bool plausible = sane && std::abs(measured - predicted) <= sp.max_height_rate_mps * dt;
  if (!plausible && sane) {
    if (s.height_rejections == 0) s.first_rejected_height_m = measured;
    ++s.height_rejections;
    if (s.height_rejections >= sp.height_reset_frames) {
      // Re-initialise from the measurement; the climb rate from the readings rejected meanwhile.
      const Scalar span_s = static_cast<Scalar>(s.height_rejections - 1) * dt;
      s.climb_rate_mps = span_s > 0 ? (measured - s.first_rejected_height_m) / span_s : Scalar(0);
      if (!std::isfinite(s.climb_rate_mps)) s.climb_rate_mps = 0;
      s.height_m = measured;
      s.has_height = true;
      s.height_rejections = 0;
      reset = true;
      return false;
    }
  } else if (plausible) {
    s.height_rejections = 0;
  }
  const Scalar h = plausible ? measured : predicted;
  const Scalar alpha = dt / (sp.rate_filter_s + dt);
  s.climb_rate_mps += alpha * ((h - s.height_m) / dt - s.climb_rate_mps);
  s.height_m = h;
  // A prediction that is not positive (or not finite) is no height: vision waits for a reading.
  s.has_height = std::isfinite(h) && h > 0;
  if (!std::isfinite(s.climb_rate_mps)) s.climb_rate_mps = 0;
  return plausible;
}

namespace {

// The velocity over ground of this frame from its ground features (state.has_ground_velocity).
void update_ground_velocity(const ControllerParams& params, const VisionInput& input, VisionInput& gated,
                            SupervisorState& state, SupervisorReport& report) noexcept {
  state.has_ground_velocity = false;
  if (input.ground_px.rows() == 0 || !state.has_height) return;
  gated.ground_px = input.ground_px;
  gated.ground_flow_px = input.ground_flow_px;
  VelocityEstimate ground;
  report.ground_status = ground_velocity(params, gated, ground);
  if (report.ground_status == Status::kOk && ground.delta_v_I.allFinite()) {
    state.ground_velocity_I = ground.delta_v_I;
    state.has_ground_velocity = true;
  }
}

// Applies next_mode() and what a transition does to the clocks, the climb integral and the
// dead-reckoned displacement. The hold timer counts frames flown without the target; leaving
// tracking the clock starts at 0 (with hold_time_s = 0 the loss goes straight to search).
void apply_transition(const SupervisorParams& supervisor, Scalar dt_s, SupervisorState& state,
                      SupervisorReport& report) noexcept {
  const Scalar lost_for_s = state.mode == TrackingMode::kTracking ? Scalar(0) : state.time_lost_s + dt_s;
  const bool hold_expired = state.mode != TrackingMode::kSearch && lost_for_s >= supervisor.hold_time_s;
  const Transition tr = next_mode(state.mode, report.frame, state.ever_tracked, !state.has_command, hold_expired);
  report.logs_event = tr.logs_event;
  report.event = tr.event;
  if (tr.to == TrackingMode::kTracking) {
    state.ever_tracked = true;
    state.time_lost_s = 0;
    state.displacement_I.setZero();
  } else {
    if (state.mode == TrackingMode::kTracking) {
      state.time_lost_s = 0;  // just lost
    } else if (state.has_command) {
      state.time_lost_s += dt_s;
    }
    if (state.has_ground_velocity) state.displacement_I += dt_s * state.ground_velocity_I;  // dead reckoning
  }
  if (tr.to == TrackingMode::kSearch && state.mode != TrackingMode::kSearch) state.climb_integral = 0;
  state.mode = tr.to;
}

}  // namespace

Status supervised_outer_step(const ControllerParams& params, const SupervisorParams& supervisor,
                             const VisionInput& input, Scalar dt_s, SupervisorState& state,
                             OuterLoopResult& out, SupervisorReport& report) noexcept {
  report = SupervisorReport{};
  if (!std::isfinite(dt_s) || !(dt_s > 0)) return Status::kInvalidArgument;
  if (input.flow_px.rows() != input.features_px.rows()) return Status::kInvalidArgument;

  // 1. Gates.
  report.height_rejected = !gate_height(supervisor, input.height_m, dt_s, state, report.height_reset);
  VisionInput gated;
  gated.rpy = input.rpy;
  gated.omega_B = input.omega_B;
  gated.height_m = state.height_m;
  const Eigen::Index used = gate_features(params.camera, supervisor, input, dt_s, state, gated);
  report.features_used = static_cast<int>(used);
  report.features_rejected = static_cast<int>(input.features_px.rows() - used);
  update_ground_velocity(params, input, gated, state, report);

  // 2. The event of this frame.
  const Status status = try_outer_loop(params, supervisor, input, state, gated, out);
  report.outer_status = status;
  if (status != Status::kOk && status != Status::kTargetNotVisible && status != Status::kNoAltimeter &&
      !unusable_view(status)) {
    return status;  // invalid parameters: a configuration error, not a lost target
  }
  report.frame = status == Status::kOk ? FrameEvent::kTargetSeen : FrameEvent::kTargetMissing;

  // 3. The transition.
  apply_transition(supervisor, dt_s, state, report);

  // 4. What the new mode flies. Never seen and no height: nothing to fly on.
  if (!state.ever_tracked && !state.has_height) return Status::kNoAltimeter;
  fly_mode(params, supervisor, dt_s, out, state, report);
  state.has_command = true;
  return Status::kOk;
}

}  // namespace uavtrack
