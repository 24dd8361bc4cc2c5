#pragma once
// Status codes of the per-step functions, and the result of a parameter check.
//
// Per-step functions never throw and never allocate: they return a Status. Parameter
// structs have a validate() that returns a Check naming the first bad field.

#include "uavtrack/types.hpp"

namespace uavtrack {

enum class Status : int {
  kOk = 0,
  kInvalidArgument,    ///< a parameter is out of its valid range (see Check::field)
  kNonFinite,          ///< an input holds NaN or inf
  kTooFewFeatures,     ///< fewer features than the computation needs
  kTooManyFeatures,    ///< more features than kMaxFeatures
  kBehindCamera,       ///< a point (or reprojected ray) lies behind the camera
  kCollinearFeatures,  ///< the virtual features are (nearly) collinear
  kRankDeficient,      ///< the velocity-estimation matrix L_v is rank deficient
  kSingularAttitude,   ///< |cos(pitch)| too small: Euler rates undefined
  kTargetNotVisible,   ///< fewer than 3 target features visible
  kDiverged,           ///< a simulated state left its valid range
  kGroundContact,      ///< the UAV reached the target plane (height <= 0)
};

/// Short, stable identifier ("ok", "too_few_features", ...).
const char* status_name(Status status) noexcept;
/// One-line human-readable description.
const char* status_message(Status status) noexcept;

/// The result of validating a parameter struct: the first bad field and its value.
struct Check {
  Status status = Status::kOk;
  const char* field = "";        ///< name of the offending field ("" when ok)
  const char* requirement = "";  ///< what the field must satisfy, e.g. "> 0"
  double value = 0.0;            ///< the offending value
  const char* scope = "";        ///< enclosing parameter group, e.g. "position" ("" at top level)

  [[nodiscard]] constexpr bool ok() const noexcept { return status == Status::kOk; }
};

namespace detail {
/// Helper for validate(): first failing condition wins.
struct Checker {
  Check result{};
  constexpr Checker& require(bool condition, const char* field, const char* requirement,
                             double value) noexcept {
    if (result.ok() && !condition) {
      result = Check{Status::kInvalidArgument, field, requirement, value};
    }
    return *this;
  }
};
/// The check of a nested parameter struct, tagged with its group name (first failure wins).
constexpr Check in_scope(Check check, const char* scope) noexcept {
  if (!check.ok() && check.scope[0] == '\0') check.scope = scope;
  return check;
}
}  // namespace detail

}  // namespace uavtrack
