#include "uavtrack/status.hpp"

namespace uavtrack {

const char* status_name(Status status) noexcept {
  switch (status) {
    case Status::kOk: return "ok";
    case Status::kInvalidArgument: return "invalid_argument";
    case Status::kNonFinite: return "non_finite";
    case Status::kTooFewFeatures: return "too_few_features";
    case Status::kTooManyFeatures: return "too_many_features";
    case Status::kBehindCamera: return "behind_camera";
    case Status::kCollinearFeatures: return "collinear_features";
    case Status::kRankDeficient: return "rank_deficient";
    case Status::kSingularAttitude: return "singular_attitude";
    case Status::kTargetNotVisible: return "target_not_visible";
    case Status::kDiverged: return "diverged";
    case Status::kGroundContact: return "ground_contact";
    case Status::kDegenerateView: return "degenerate_view";
    case Status::kNoAltimeter: return "no_altimeter";
    case Status::kEndedTargetLost: return "target_lost";
    case Status::kCancelled: return "cancelled";
  }
  return "unknown";
}

const char* status_message(Status status) noexcept {
  switch (status) {
    case Status::kOk: return "ok";
    case Status::kInvalidArgument: return "a parameter is out of its valid range";
    case Status::kNonFinite: return "an input is not finite (NaN or inf)";
    case Status::kTooFewFeatures: return "too few features for this computation";
    case Status::kTooManyFeatures: return "more features than the compile-time maximum";
    case Status::kBehindCamera: return "a point lies behind the camera";
    case Status::kCollinearFeatures: return "the target features are collinear";
    case Status::kRankDeficient: return "the velocity-estimation matrix is rank deficient";
    case Status::kSingularAttitude: return "attitude at the Euler singularity (|cos pitch| ~ 0)";
    case Status::kTargetNotVisible: return "fewer than 3 usable target features in this frame";
    case Status::kDiverged: return "the simulated state diverged";
    case Status::kGroundContact: return "the UAV reached the target plane (height <= 0)";
    case Status::kDegenerateView: return "the observation circle is degenerate (vanishing radius, or a desired height out of range)";
    case Status::kNoAltimeter: return "no plausible altimeter reading yet";
    case Status::kEndedTargetLost: return "the run ended with the target lost (hold or search)";
    case Status::kCancelled: return "the run was cancelled";
  }
  return "unknown status";
}

}  // namespace uavtrack
