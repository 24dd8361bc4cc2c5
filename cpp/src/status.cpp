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
    case Status::kTargetNotVisible: return "the target is not tracked: fewer than 3 usable features, or a degenerate (collinear, coincident) view";
    case Status::kDiverged: return "the simulated state diverged";
    case Status::kGroundContact: return "the UAV reached the target plane (height <= 0)";
  }
  return "unknown status";
}

}  // namespace uavtrack
