#pragma once
// Status codes of the per-step functions, and the result of a parameter check.
//
// Per-step functions never throw and never allocate: they return a Status. Parameter
// structs have a validate() that returns a Check naming the first bad field.
//
// What a caller does on each status is in docs/cpp.md ("Status codes"). In short: kOk, use the
// output; any other status from a per-step function, the output is not valid and the caller
// holds its previous command (the functions leave their command outputs untouched on failure).

#include "uavtrack/types.hpp"

namespace uavtrack {

/// Outcome of a per-step function or of a parameter check. The numeric values are stable
/// (they cross the Python boundary); status_name() gives the identifier without the k.
enum class Status : int {
  kOk = 0,             ///< success: the outputs are valid
  kInvalidArgument,    ///< a parameter is out of its valid range (see Check::field), or sizes differ
  kNonFinite,          ///< an input holds NaN or inf
  kTooFewFeatures,     ///< fewer features than the computation needs
  /// more features than kMaxFeatures (reported by the Python bindings; in C++ the bounded
  /// types cannot hold more, so the caller must not pass more than kMaxFeatures rows)
  kTooManyFeatures,
  kBehindCamera,       ///< a point (or reprojected ray) lies behind the camera
  kCollinearFeatures,  ///< the virtual features are (nearly) collinear
  kRankDeficient,      ///< the velocity-estimation matrix L_v is rank deficient
  kSingularAttitude,   ///< |cos(pitch)| too small: Euler rates undefined
  kTargetNotVisible,   ///< this frame has fewer than 3 usable target features (the frame is skipped)
  kDiverged,           ///< a simulated state left its valid range (simulation only)
  kGroundContact,      ///< the UAV reached the target plane, height <= 0 (simulation only)
  /// the observation circle is degenerate: its radius vanishes, or the desired height
  /// z_d = h r / (sigma r_opt) under- or overflows (a target far too small or too large)
  kDegenerateView,
  kNoAltimeter,        ///< no plausible altimeter reading has arrived yet: nothing to fly on
  kEndedTargetLost,    ///< the run ended with the target lost (supervisor in hold or search; simulation only)
  kCancelled,          ///< the run was cancelled by its caller (e.g. Ctrl-C; simulation only)
};

/// Short, stable identifier ("ok", "too_few_features", ...): a static string, never null.
const char* status_name(Status status) noexcept;
/// One-line human-readable description: a static string, never null.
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
