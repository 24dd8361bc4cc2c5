#pragma once
// The ground target: a rigid set of points on the plane z = 0 that translates (no rotation)
// along a path (docs/model.md §7, Scenario 2).

#include "uavtrack/status.hpp"
#include "uavtrack/types.hpp"

namespace uavtrack {

/// How the target moves on the ground (docs/model.md §7, Scenario 2).
enum class TargetPath : int {
  kStatic = 0,             ///< does not move (Scenario 1)
  kCircle = 1,             ///< (R sin wt, R (1 - cos wt)), w = speed / R
  kSPath = 2,              ///< (speed t, A sin wt)
  kLineTurn = 3,           ///< speed along +x, then along +y from turn_time_s
  kConstantVelocity = 4,   ///< velocity_mps t
  kEscape = 5,             ///< at rest; from escape_start_s it accelerates along escape_heading_rad
                           ///< for half of escape_time_s, brakes for the other half, and stops
};

/// The target's shape and motion. Defaults: the paper's static rectangle.
struct TargetParams {
  /// N x 3 feature points at t = 0 (NED, m, z = 0). Default: the paper's rectangle.
  Points3 points_m = (Points3(4, 3) << Scalar(0.2), Scalar(0.25), 0, Scalar(-0.2), Scalar(0.25), 0,
                      Scalar(-0.2), Scalar(-0.25), 0, Scalar(0.2), Scalar(-0.25), 0).finished();
  TargetPath path = TargetPath::kStatic;
  Scalar speed_mps = Scalar(0.4);        ///< circle, S path, line
  Scalar radius_m = 2;                   ///< circle
  Scalar amplitude_m = Scalar(1.5);      ///< S path lateral amplitude
  Scalar angular_rate_rad_s = Scalar(0.2);  ///< S path
  Scalar turn_time_s = 20;               ///< line with turn
  Vec3 velocity_mps = Vec3::Zero();      ///< constant velocity (z ignored)
  Scalar escape_start_s = 5;             ///< escape: when it starts moving (s)
  Scalar escape_accel_mps2 = Scalar(1);  ///< escape: acceleration, then braking (m/s^2)
  Scalar escape_time_s = 3;              ///< escape: total time of the dash (s)
  Scalar escape_heading_rad = 0;         ///< escape: direction in the NED plane (0 = north)

  [[nodiscard]] Check validate() const noexcept;
};

/// Displacement of the target from its t = 0 position (m) and its velocity (m/s), NED.
void target_motion(const TargetParams& params, Scalar t_s, Vec3& offset_m,
                   Vec3& velocity_mps) noexcept;

}  // namespace uavtrack
