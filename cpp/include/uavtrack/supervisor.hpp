#pragma once
// The supervisor around the outer loop: measurement gates and the behaviour when the target is
// lost (the paper leaves the field of view as future work; docs/model.md §13).
//
// It is an explicit state machine. Its states are the TrackingMode values; once per camera
// frame the gates and the outer loop turn the frame into one FrameEvent (the target was seen,
// or it was not), and next_mode() -- the transition function, a table in docs/model.md §13 --
// gives the new mode and the event to log:
//
//   from      event / condition                      to        logged
//   search    seen (never tracked before)            tracking  target_acquired (none on frame 0)
//   search    seen (tracked before)                  tracking  target_reacquired
//   search    not seen                               search    -
//   tracking  seen                                   tracking  -
//   tracking  not seen                               hold      target_lost (search if hold_time_s = 0)
//   hold      seen                                   tracking  target_reacquired
//   hold      not seen, lost for < hold_time_s       hold      -
//   hold      not seen, lost for >= hold_time_s      search    -
//
// A vehicle that has never seen the target starts in search. "Seen" means: the gates left at
// least 3 features (every feature, inside reacquire_margin_px, when taking a lost or never-seen
// target back with reacquire_all_features), a plausible height is known, and outer_loop_step()
// succeeded on them.
//
// What each mode flies:
//   tracking  the outer loop's command (metrology, velocity estimate, GS-PD position loop);
//   hold      the position loop on the last estimated position error with the velocity error
//             taken as zero (back toward where the target was last seen without building up
//             speed);
//   search    level (roll = pitch = 0), yaw at its set-point, climb at climb_rate_mps up to
//             max_height_m with a PI loop on the altimeter-derived climb rate, to widen the view.
// With ground features in the frames (VisionInput::ground_px), the velocity over ground they
// give (ground_velocity()) is dead-reckoned from the moment the target is lost: hold then flies
// the position loop on the last position error plus that displacement, with the velocity over
// ground as the velocity error, and search holds the point where the target was last seen (the
// start point if it never was) while it climbs, instead of drifting with the wind.
//
// The gates, every frame:
//   features  a row is dropped when it is not finite, lies more than gate_margin_px outside the
//             image (field of view enforced), moves faster than max_flow_px_s, or lands more
//             than max_feature_jump_px from where its last accepted position and flow predict it
//             (features are identified by their row, as a tracker reports them);
//   altimeter a reading is accepted when it is finite, positive and within max_height_rate_mps
//             * dt of the prediction (last height + filtered climb rate * dt); otherwise the
//             prediction is used. After height_reset_frames consecutive rejections of finite,
//             positive readings the height is re-initialised from the measurement (as PX4's EKF
//             resets a height source), so a healthy sensor is never locked out for good. A
//             prediction that is not positive is no height at all: the frame cannot be flown
//             on vision until the altimeter is accepted again.
// A pure function of (parameters, measurements, state); no allocation, no exceptions.

#include "uavtrack/controller.hpp"
#include "uavtrack/status.hpp"
#include "uavtrack/types.hpp"

namespace uavtrack {

struct SupervisorParams {
  Scalar hold_time_s = Scalar(0.5);    ///< steer back on the last estimate this long after a loss (s), >= 0
  Scalar climb_rate_mps = Scalar(0.5); ///< search climb rate (m/s), > 0
  Scalar max_height_m = 15;            ///< the search climbs no higher (m), > 0
  Scalar climb_gain = 2;               ///< thrust per (m/s) of climb-rate error, over m-bar (1/s), > 0
  Scalar climb_gain_i = 2;             ///< integral gain of the climb-rate loop, over m-bar (1/s^2), >= 0
  Scalar gate_margin_px = 20;          ///< with the field of view enforced, features further outside the image are rejected (px), >= 0
  Scalar max_flow_px_s = 2000;         ///< optic flow above this is rejected (px/s), > 0
  Scalar max_feature_jump_px = 20;     ///< distance from the predicted pixel above which a feature is rejected (px), > 0
  Scalar max_height_rate_mps = 5;      ///< altimeter innovations faster than this are rejected (m/s), > 0
  int height_reset_frames = 10;        ///< consecutive rejected (finite, positive) readings after which the height resets to the measurement, >= 1
  Scalar rate_filter_s = Scalar(0.1);  ///< time constant of the vertical-speed filter (s), > 0
  bool reacquire_all_features = true;  ///< take a lost target back only when all its features are usable
  Scalar reacquire_margin_px = 25;     ///< ... and (field of view enforced) this far inside the image (px), >= 0

  [[nodiscard]] Check validate() const noexcept;
};

/// The states of the supervisor.
enum class TrackingMode : int {
  kTracking = 0,  ///< the target is seen: the gain-switching PD outer loop flies
  kHold = 1,      ///< just lost: the position loop flies on the last position estimate
  kSearch = 2,    ///< never seen, or lost for longer than hold_time_s: level, keep yaw, climb
};

const char* tracking_mode_name(TrackingMode mode) noexcept;

/// What one camera frame showed the supervisor: the input of its transition function.
enum class FrameEvent : int {
  kTargetSeen = 0,     ///< the gated features were enough and the outer loop succeeded
  kTargetMissing = 1,  ///< too few usable features, no plausible height, or a degenerate view
};

/// What the supervisor logs on a transition.
enum class EventKind : int {
  kTargetLost = 0,        ///< tracking -> hold
  kTargetReacquired = 1,  ///< hold/search -> tracking, after the target had been tracked
  kTargetAcquired = 2,    ///< search -> tracking, first sight after a search from the start
};

const char* event_kind_name(EventKind kind) noexcept;

/// The outcome of one transition.
struct Transition {
  TrackingMode to = TrackingMode::kSearch;
  bool logs_event = false;                  ///< whether `event` is to be logged
  EventKind event = EventKind::kTargetLost;
};

/// The transition function of the supervisor (the table above, docs/model.md §13).
/// \param from          the current mode
/// \param event         what this frame showed
/// \param ever_tracked  the target has been tracked before this frame
/// \param first_frame   no command has been produced yet (frame 0: an acquisition is not logged)
/// \param hold_expired  the target has been lost for at least hold_time_s (counted from 0 on
///                      the frame it is lost, so hold_time_s = 0 skips hold)
Transition next_mode(TrackingMode from, FrameEvent event, bool ever_tracked, bool first_frame,
                     bool hold_expired) noexcept;

/// What the supervisor remembers between camera frames. Start from a default-constructed one.
struct SupervisorState {
  TrackingMode mode = TrackingMode::kSearch;  ///< a vehicle that has never seen the target searches
  PositionCommand command{};      ///< the command in force
  Vec3 last_delta_xi = Vec3::Zero();  ///< the last estimated error state (NED, m, m/s)
  Vec3 last_delta_v = Vec3::Zero();
  bool has_command = false;       ///< a command has been produced since start
  bool ever_tracked = false;      ///< the target has been tracked at least once
  Scalar time_lost_s = 0;         ///< time since the target was lost (s)
  Scalar height_m = 0;            ///< last accepted (or predicted) height (m)
  Scalar climb_rate_mps = 0;      ///< filtered vertical speed, up positive (m/s)
  bool has_height = false;        ///< height_m is a plausible height (> 0)
  int height_rejections = 0;      ///< consecutive rejected finite, positive altimeter readings
  Scalar first_rejected_height_m = 0;  ///< the first of them (m), for the climb rate at a reset
  Scalar climb_integral = 0;      ///< integral term of the climb-rate loop (m/s^2)
  Vec3 ground_velocity_I = Vec3::Zero();  ///< velocity over ground from the ground features (NED, m/s)
  bool has_ground_velocity = false;       ///< ground_velocity_I is from this frame
  Vec3 displacement_I = Vec3::Zero();     ///< dead-reckoned from it since the target was lost (m)
  Points2 predicted_px;           ///< N x 2 where each feature should be next frame (px)
  Mask has_prediction;            ///< N flags: row k of predicted_px is valid
};

/// What one supervised frame did, for logging.
struct SupervisorReport {
  FrameEvent frame = FrameEvent::kTargetMissing;
  /// of outer_loop_step(); kTargetNotVisible when it was not called for lack of features,
  /// kNoAltimeter when it was not called for lack of a plausible height
  Status outer_status = Status::kOk;
  Status position_status = Status::kOk;  ///< of the hold-mode position loop (kOk in other modes)
  Status ground_status = Status::kTooFewFeatures;  ///< of ground_velocity() on the ground features
  int features_used = 0;
  int features_rejected = 0;          ///< rows dropped by the gates this frame
  bool height_rejected = false;       ///< the altimeter reading was replaced by the prediction
  bool height_reset = false;          ///< the height was re-initialised from the measurement
  bool logs_event = false;            ///< a transition event happened this frame ...
  EventKind event = EventKind::kTargetLost;  ///< ... this one
};

/// The altimeter gate alone (see the header comment); updates state.height_m, climb rate and
/// the rejection count. Returns whether the reading was accepted; `reset` tells whether it
/// re-initialised the height.
bool gate_height(const SupervisorParams& params, Scalar measured_m, Scalar dt_s, SupervisorState& state,
                 bool& reset) noexcept;

/// One camera frame (period dt_s) through the gates, the outer loop and the state machine.
/// `out` holds the outer loop's estimates when the frame was seen (report.frame); state.command
/// is the command to fly in every mode. The parameters are assumed valid: check
/// ControllerParams::validate() and SupervisorParams::validate() once, at configuration.
/// Returns kOk; kInvalidArgument for a non-positive dt_s or mismatched row counts, or when the
/// outer loop reports invalid parameters; kNoAltimeter while no plausible altimeter reading
/// has ever arrived (there is nothing to fly on: keep the vehicle's own failsafe in charge).
Status supervised_outer_step(const ControllerParams& params, const SupervisorParams& supervisor,
                             const VisionInput& input, Scalar dt_s, SupervisorState& state,
                             OuterLoopResult& out, SupervisorReport& report) noexcept;

}  // namespace uavtrack
