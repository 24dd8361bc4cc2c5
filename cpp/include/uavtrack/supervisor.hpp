#pragma once
// The supervisor around the outer loop: measurement gating and the behaviour when the target
// is lost (the paper leaves the field of view as future work; SPEC section 4.4).
//
// Each camera frame, supervised_outer_step():
//   1. gates the measurements: feature rows that are not finite, lie more than
//      gate_margin_px outside the image (when the camera enforces its field of view), move faster than max_flow_px_s, or land more than
//      max_feature_jump_px from where their last position and optic flow predict them (a gross
//      outlier; features are identified by their row, as a tracker reports them) are dropped; an
//      altimeter reading that is not finite, not positive, or jumps by more than
//      max_height_rate_mps * dt from the last accepted one is replaced by the prediction from
//      the last accepted height and the climb-rate estimate;
//   2. with at least 3 features left, runs outer_loop_step() (kTracking);
//   3. otherwise (or when the outer loop reports a degenerate geometry) the target counts as
//      lost: for hold_time_s the position loop flies on the last estimated position error with
//      the velocity error taken as zero (kHold: back toward where the target was last seen,
//      without building up speed), then the vehicle levels
//      (roll = pitch = 0, yaw kept at the set-point) and climbs at climb_rate_mps, up to
//      max_height_m, to widen the view (kSearch); thrust tracks the climb rate with a PI
//      loop on the altimeter-derived vertical speed. Without vision nothing measures the
//      horizontal velocity, so the vehicle drifts with whatever it had and with the wind;
//   4. tracking resumes on the first frame in which every feature is usable (or at least 3,
//      with reacquire_all_features off). A vehicle that has never seen the target starts in
//      kSearch.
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
  Scalar max_height_rate_mps = 5;      ///< altimeter jumps faster than this are rejected (m/s), > 0
  Scalar rate_filter_s = Scalar(0.1);  ///< time constant of the vertical-speed filter (s), > 0
  bool reacquire_all_features = true;  ///< take a lost target back only when all its features are usable
  Scalar reacquire_margin_px = 25;     ///< ... and (field of view enforced) this far inside the image (px), >= 0

  [[nodiscard]] Check validate() const noexcept;
};

enum class TrackingMode : int {
  kTracking = 0,  ///< the target is seen: the gain-switching PD outer loop flies
  kHold = 1,      ///< just lost: the position loop flies on the last position estimate
  kSearch = 2,    ///< lost for longer than hold_time_s: level, keep yaw, climb
};

const char* tracking_mode_name(TrackingMode mode) noexcept;

/// What the supervisor remembers between camera frames. Start from a default-constructed one.
struct SupervisorState {
  TrackingMode mode = TrackingMode::kTracking;
  PositionCommand command{};      ///< the command in force
  Vec3 last_delta_xi = Vec3::Zero();  ///< the last estimated error state (NED, m, m/s)
  Vec3 last_delta_v = Vec3::Zero();
  bool has_command = false;       ///< a command has been produced since start
  bool ever_tracked = false;      ///< the target has been tracked at least once
  Scalar time_lost_s = 0;         ///< time since the target was lost (s)
  Scalar height_m = 0;            ///< last accepted (or predicted) height (m)
  Scalar climb_rate_mps = 0;      ///< filtered vertical speed, up positive (m/s)
  bool has_height = false;
  Scalar climb_integral = 0;      ///< integral term of the climb-rate loop (m/s^2)
  Points2 predicted_px;           ///< N x 2 where each feature should be next frame (px)
  Mask has_prediction;            ///< N flags: row k of predicted_px is valid
};

/// What one supervised frame did, for logging.
struct SupervisorReport {
  Status outer_status = Status::kOk;  ///< of outer_loop_step (kTargetNotVisible when skipped)
  int features_used = 0;
  int features_rejected = 0;          ///< rows dropped by the gates this frame
  bool height_rejected = false;       ///< the altimeter reading was replaced by the prediction
  bool target_lost = false;           ///< event: tracking -> hold this frame
  bool target_reacquired = false;     ///< event: hold/search -> tracking this frame
  bool target_acquired = false;       ///< event: first sight of the target after a search from the start
};

/// One camera frame (period dt_s) through the gates, the outer loop and the loss logic.
/// `out` holds the outer loop's estimates when mode is kTracking; state.command is the command
/// to fly in every mode. The parameters are assumed valid: check ControllerParams::validate()
/// and SupervisorParams::validate() once, at configuration. Returns kOk; kInvalidArgument for
/// a non-positive dt_s or mismatched row counts; kTargetNotVisible while no valid altimeter
/// reading has ever arrived (there is nothing to fly on).
Status supervised_outer_step(const ControllerParams& params, const SupervisorParams& supervisor,
                             const VisionInput& input, Scalar dt_s, SupervisorState& state,
                             OuterLoopResult& out, SupervisorReport& report) noexcept;

}  // namespace uavtrack
