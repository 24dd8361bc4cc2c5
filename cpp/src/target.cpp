#include "uavtrack/target.hpp"

#include <algorithm>
#include <cmath>

namespace uavtrack {

Check TargetParams::validate() const noexcept {
  detail::Checker c;
  c.require(points_m.rows() >= 3, "points_m", "at least 3 points", static_cast<double>(points_m.rows()))
      .require(points_m.allFinite(), "points_m", "finite", 0.0)
      .require(!(points_m.cwiseAbs().maxCoeff() > Scalar(1e6)), "points_m", "within 1e6 m of the origin",
               points_m.cwiseAbs().maxCoeff())
      .require(points_m.col(2).cwiseAbs().maxCoeff() == 0, "points_m", "on the plane z = 0",
               points_m.col(2).cwiseAbs().maxCoeff())
      .require(static_cast<int>(path) >= 0 && static_cast<int>(path) <= 5, "path",
               "0..5 (static, circle, s, line, constant velocity, escape)",
               static_cast<double>(static_cast<int>(path)))
      .require(std::isfinite(escape_start_s), "escape_start_s", "finite", escape_start_s)
      .require(std::isfinite(escape_accel_mps2), "escape_accel_mps2", "finite", escape_accel_mps2)
      .require(std::isfinite(escape_time_s) && escape_time_s >= 0, "escape_time_s", "finite and >= 0",
               escape_time_s)
      .require(std::isfinite(escape_heading_rad), "escape_heading_rad", "finite", escape_heading_rad)
      .require(std::isfinite(speed_mps), "speed_mps", "finite", speed_mps)
      .require(std::isfinite(radius_m) && radius_m > 0, "radius_m", "finite and > 0", radius_m)
      .require(std::isfinite(amplitude_m), "amplitude_m", "finite", amplitude_m)
      .require(std::isfinite(angular_rate_rad_s), "angular_rate_rad_s", "finite", angular_rate_rad_s)
      .require(std::isfinite(turn_time_s), "turn_time_s", "finite", turn_time_s)
      .require(velocity_mps.allFinite(), "velocity_mps", "finite", velocity_mps.sum());
  return c.result;
}

void target_motion(const TargetParams& p, Scalar t, Vec3& offset, Vec3& velocity) noexcept {
  switch (p.path) {
    case TargetPath::kCircle: {
      const Scalar w = p.speed_mps / p.radius_m;
      offset = Vec3(p.radius_m * std::sin(w * t), p.radius_m * (1 - std::cos(w * t)), 0);
      velocity = Vec3(p.speed_mps * std::cos(w * t), p.speed_mps * std::sin(w * t), 0);
      return;
    }
    case TargetPath::kSPath: {
      const Scalar w = p.angular_rate_rad_s;
      offset = Vec3(p.speed_mps * t, p.amplitude_m * std::sin(w * t), 0);
      velocity = Vec3(p.speed_mps, p.amplitude_m * w * std::cos(w * t), 0);
      return;
    }
    case TargetPath::kLineTurn:
      if (t < p.turn_time_s) {
        offset = Vec3(p.speed_mps * t, 0, 0);
        velocity = Vec3(p.speed_mps, 0, 0);
      } else {
        offset = Vec3(p.speed_mps * p.turn_time_s, p.speed_mps * (t - p.turn_time_s), 0);
        velocity = Vec3(0, p.speed_mps, 0);
      }
      return;
    case TargetPath::kConstantVelocity:
      velocity = Vec3(p.velocity_mps.x(), p.velocity_mps.y(), 0);
      offset = velocity * t;
      return;
    case TargetPath::kEscape: {
      // Speed profile: a triangle of height a T/2 over [t0, t0 + T]; distance a T^2 / 4.
      const Scalar half = Scalar(0.5) * p.escape_time_s, a = p.escape_accel_mps2;
      const Scalar tau = std::clamp(t - p.escape_start_s, Scalar(0), p.escape_time_s);
      Scalar distance, speed;
      if (tau <= half) {
        distance = Scalar(0.5) * a * tau * tau;
        speed = a * tau;
      } else {
        const Scalar r = p.escape_time_s - tau;  // time left
        distance = a * half * half - Scalar(0.5) * a * r * r;
        speed = a * r;
      }
      if (t >= p.escape_start_s + p.escape_time_s) speed = 0;
      const Vec3 dir(std::cos(p.escape_heading_rad), std::sin(p.escape_heading_rad), 0);
      offset = distance * dir;
      velocity = speed * dir;
      return;
    }
    case TargetPath::kStatic:
      break;
  }
  offset.setZero();
  velocity.setZero();
}

}  // namespace uavtrack
