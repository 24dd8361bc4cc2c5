// flight_loop.cpp: the uavtrack controller as flight software runs it.
//
// A fixed-rate loop with two tasks:
//   1 kHz  attitude task: read the IMU (gyro + attitude reference), attitude_step() -> body
//          torques; mix thrust and torques into rotor speeds for the ESCs.
//   100 Hz vision task:   read the camera (target feature pixels + their optic flow) and the
//          altimeter, outer_loop_step() -> thrust and attitude set-point, held until the next
//          frame.
// The "hardware" is simulated with the library's own plant and camera (World below: RK4 of the
// paper's quadrotor, eqs. (1)-(3), with its disturbance and mass mismatch, and the pinhole
// camera, eqs. (5)-(6)); replace World with the drivers and the FlightController stays as it
// is. Everything in the loop is allocation-free and exception-free.
//
// It flies the paper's Scenario 1 (hover above a 0.4 m x 0.5 m rectangle from [1, 0.8, -4] m)
// for 20 s with the paper's parameters and checks that it settled above the target: the
// horizontal error stays below 0.10 m and the height within 0.30 m of z_d = 1.7048 m over the
// last 5 s. Those are the honest bounds for these defaults: the paper's disturbance keeps the
// horizontal error oscillating with an amplitude of about 0.07 m, and the vector-switching
// robust term cancels only part of the mass mismatch, leaving the vehicle about 0.25 m low
// (docs/model.md §9 item 5). Exit status 0 when both hold.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "uavtrack/uavtrack.hpp"

namespace {

namespace ut = uavtrack;
using ut::Scalar;
using ut::Vec3;
using ut::Vec4;

// ---------------------------------------------------------------------------
// Sensor and actuator interfaces: what the drivers fill and read.
// ---------------------------------------------------------------------------

/// One frame of the feature tracker: target features and their optic flow (real image).
struct CameraFrame {
  ut::Points2 features_px;  ///< N x 2 (px)
  ut::Points2 flow_px;      ///< N x 2 (px/s)
};

/// Gyro and attitude reference (AHRS), sampled together.
struct ImuSample {
  Vec3 gyro_B = Vec3::Zero();  ///< body rates, FRD (rad/s)
  Vec3 rpy = Vec3::Zero();     ///< ZYX Euler angles (rad)
};

/// Altimeter (the paper's ultrasonic sensor): camera height above the target plane.
struct AltimeterSample {
  Scalar height_m = 0;
};

/// What goes to the ESCs, with the wrench it stands for.
struct ActuatorCommand {
  Scalar thrust_N = 0;
  Vec3 torque_Nm = Vec3::Zero();
  Vec4 rotor_speeds_rad_s = Vec4::Zero();
};

// ---------------------------------------------------------------------------
// Flight software: the controller tasks.
// ---------------------------------------------------------------------------
class FlightController {
 public:
  /// Camera frames without a usable estimate before the vision task gives up on the target.
  static constexpr int kMaxHeldFrames = 50;  // 0.5 s at 100 Hz

  FlightController(const ut::ControllerParams& params, const ut::RotorParams& rotors) noexcept
      : params_(params), rotors_(rotors) {}

  /// 100 Hz vision task.
  void on_camera_frame(const CameraFrame& frame, const ImuSample& imu,
                       const AltimeterSample& altimeter) noexcept {
    vision_.features_px = frame.features_px;  // bounded types: copies, no allocation
    vision_.flow_px = frame.flow_px;
    vision_.rpy = imu.rpy;
    vision_.omega_B = imu.gyro_B;
    vision_.height_m = altimeter.height_m;
    const ut::Status status = ut::outer_loop_step(params_, vision_, outer_);
    if (status == ut::Status::kOk) {
      command_ = outer_.command;
      held_frames_ = 0;
      return;
    }
    // No usable estimate this frame (target lost or degenerate: kTooFewFeatures,
    // kCollinearFeatures, kRankDeficient, kBehindCamera; a bad sensor sample: kNonFinite,
    // kInvalidArgument; pitch near +-90 deg: kSingularAttitude). outer_.command is untouched:
    // hold the last set-point.
    ++failed_frames_;
    if (++held_frames_ > kMaxHeldFrames) {
      // Target lost for good: level out at the nominal hover thrust. A real vehicle would now
      // climb to re-acquire or hand over to its position hold.
      command_.thrust_N = params_.position.nominal_mass_kg * ut::kGravity;
      command_.attitude_rad = Vec3(0, 0, params_.position.yaw_setpoint_rad);
    }
  }

  /// 1 kHz attitude task.
  ActuatorCommand on_imu_sample(const ImuSample& imu) noexcept {
    const ut::Status status = ut::attitude_step(params_, imu.rpy, imu.gyro_B, command_, torque_);
    if (status != ut::Status::kOk) ++failed_imu_samples_;  // kNonFinite: hold the last torque
    ActuatorCommand out;
    out.rotor_speeds_rad_s = ut::mix(rotors_, command_.thrust_N, torque_.torque_Nm);
    out.thrust_N = command_.thrust_N;
    out.torque_Nm = torque_.torque_Nm;
    const Scalar max_speed = rotors_.max_speed_rad_s;
    if ((out.rotor_speeds_rad_s.array() <= 0).any() ||
        (out.rotor_speeds_rad_s.array() >= max_speed).any()) {
      ++saturated_samples_;
    }
    return out;
  }

  const ut::OuterLoopResult& last_outer() const noexcept { return outer_; }
  long failed_frames() const noexcept { return failed_frames_; }
  long failed_imu_samples() const noexcept { return failed_imu_samples_; }
  long saturated_samples() const noexcept { return saturated_samples_; }

 private:
  const ut::ControllerParams params_;
  const ut::RotorParams rotors_;
  ut::VisionInput vision_{};
  ut::OuterLoopResult outer_{};
  ut::PositionCommand command_{};  // held between camera frames
  ut::TorqueCommand torque_{};     // held if an attitude step fails
  int held_frames_ = 0;
  long failed_frames_ = 0;
  long failed_imu_samples_ = 0;
  long saturated_samples_ = 0;
};

// ---------------------------------------------------------------------------
// The world: simulated vehicle, rotors, target and sensors (stands in for the hardware).
// ---------------------------------------------------------------------------
class World {
 public:
  World(const ut::Camera& camera, const ut::RotorParams& rotors) noexcept
      : camera_(camera), rotors_(rotors), target_(ut::TargetParams{}.points_m) {
    target_vel_.setZero(target_.rows(), 3);
    state_.position_I = Vec3(1, Scalar(0.8), -4);  // paper Scenario 1
    state_.rpy = Vec3(0, 0, Scalar(0.2));
  }

  ImuSample read_imu() const noexcept { return ImuSample{state_.omega_B, state_.rpy}; }

  AltimeterSample read_altimeter() const noexcept { return AltimeterSample{-state_.position_I.z()}; }

  /// The features the tracker reports: the visible target corners, in order.
  ut::Status read_camera(CameraFrame& frame) noexcept {
    const ut::CameraPose pose{state_.position_I, state_.velocity_I, state_.rpy, state_.omega_B};
    const ut::Status status = ut::observe(camera_, pose, target_, target_vel_, image_);
    if (status != ut::Status::kOk) return status;
    ut::gather_visible(image_, frame.features_px, frame.flow_px);
    return ut::Status::kOk;
  }

  /// The rotors turn at the commanded speeds for dt; the vehicle moves (RK4, eqs. (1)-(3)).
  ut::Status step(const ActuatorCommand& command, Scalar dt_s) noexcept {
    Scalar thrust_N = 0;
    Vec3 torque_Nm;
    ut::rotor_wrench(rotors_, command.rotor_speeds_rad_s, thrust_N, torque_Nm);
    const ut::Status status = ut::rk4_step(vehicle_, disturbance_, t_s_, dt_s, thrust_N, torque_Nm, state_);
    t_s_ += dt_s;
    return status;
  }

  /// Ground truth for the summary: UAV minus target centroid (m), NED.
  Vec3 relative_position() const noexcept {
    return state_.position_I - target_.colwise().mean().transpose();
  }
  Scalar height_m() const noexcept { return -state_.position_I.z(); }

 private:
  ut::Camera camera_;
  ut::RotorParams rotors_;
  ut::VehicleParams vehicle_{};          // true mass 2.245 kg, true inertia (docs/model.md §7)
  ut::DisturbanceParams disturbance_{};  // the paper's sinusoidal F_d, tau_d
  ut::Points3 target_;                   // the paper's rectangle, static
  ut::Points3 target_vel_;
  ut::ImageMeasurement image_{};
  ut::RigidBodyState state_{};
  Scalar t_s_ = 0;
};

double elapsed_us(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

int main() {
  constexpr long kInnerRateHz = 1000;
  constexpr long kCameraDivider = 10;  // 100 Hz
  constexpr Scalar kDuration_s = 20;
  constexpr Scalar kSettle_s = 15;     // statistics over the last 5 s
  constexpr Scalar kMaxHorizontalError_m = Scalar(0.10);
  constexpr Scalar kMaxHeightError_m = Scalar(0.30);

  // Configuration: the paper's gains, camera and observation circle (all defaults). Validate
  // once, before the loop; the step functions assume valid parameters.
  const ut::ControllerParams params{};
  const ut::RotorParams rotors{};
  const ut::Check check = params.validate();
  if (!check.ok()) {
    std::printf("invalid controller parameter %s.%s = %g: must be %s\n", check.scope, check.field,
                check.value, check.requirement);
    return 2;
  }
  const Scalar z_d = ut::true_desired_height(params, ut::TargetParams{});

  FlightController controller(params, rotors);
  World world(params.camera, rotors);
  CameraFrame frame;
  const Scalar dt_s = Scalar(1) / kInnerRateHz;
  const long steps = std::lround(kDuration_s * kInnerRateHz);

  Scalar max_horizontal_m = 0, min_height_m = 1e9, max_height_m = 0;
  double max_outer_us = 0, max_inner_us = 0, total_outer_us = 0, total_inner_us = 0;
  long outer_calls = 0;
  long camera_failures = 0;
  ActuatorCommand command;
  for (long k = 0; k <= steps; ++k) {
    const Scalar t_s = static_cast<Scalar>(k) * dt_s;
    const ImuSample imu = world.read_imu();
    if (k % kCameraDivider == 0) {
      if (world.read_camera(frame) == ut::Status::kOk) {
        const auto start = std::chrono::steady_clock::now();
        controller.on_camera_frame(frame, imu, world.read_altimeter());
        const double us = elapsed_us(start);
        max_outer_us = std::max(max_outer_us, us);
        total_outer_us += us;
        ++outer_calls;
      } else {
        ++camera_failures;
      }
    }
    const auto start = std::chrono::steady_clock::now();
    command = controller.on_imu_sample(imu);
    const double us = elapsed_us(start);
    max_inner_us = std::max(max_inner_us, us);
    total_inner_us += us;

    if (t_s >= kSettle_s) {
      const Vec3 e = world.relative_position();
      max_horizontal_m = std::max(max_horizontal_m, std::hypot(e.x(), e.y()));
      min_height_m = std::min(min_height_m, world.height_m());
      max_height_m = std::max(max_height_m, world.height_m());
    }
    if (k == steps) break;
    const ut::Status status = world.step(command, dt_s);
    if (status != ut::Status::kOk) {
      std::printf("the simulated vehicle stopped at t = %.3f s: %s\n", static_cast<double>(t_s),
                  ut::status_message(status));
      return 1;
    }
  }

  const ut::OuterLoopResult& last = controller.last_outer();
  const Vec3 e = world.relative_position();
  std::printf("uavtrack flight loop: %g s at %ld Hz (attitude) / %ld Hz (vision)\n",
              static_cast<double>(kDuration_s), kInnerRateHz, kInnerRateHz / kCameraDivider);
  std::printf("  final position error (true)      x %+.4f  y %+.4f m, height %.4f m (z_d %.4f m)\n",
              e.x(), e.y(), world.height_m(), z_d);
  std::printf("  final error state (estimated)    dxi = (%+.4f, %+.4f, %+.4f) m, z_d %.4f m\n",
              last.metrology.delta_xi_I.x(), last.metrology.delta_xi_I.y(),
              last.metrology.delta_xi_I.z(), last.metrology.desired_height_m);
  std::printf("  last %g s: max |horizontal error| %.4f m (limit %.2f), height in [%.4f, %.4f] m "
              "(limit z_d +- %.2f)\n",
              static_cast<double>(kDuration_s - kSettle_s), max_horizontal_m, kMaxHorizontalError_m,
              min_height_m, max_height_m, kMaxHeightError_m);
  std::printf("  thrust %.3f N, rotor speeds (%.0f, %.0f, %.0f, %.0f) rad/s, saturated on %ld of %ld "
              "samples\n",
              command.thrust_N, command.rotor_speeds_rad_s(0), command.rotor_speeds_rad_s(1),
              command.rotor_speeds_rad_s(2), command.rotor_speeds_rad_s(3),
              controller.saturated_samples(), steps + 1);
  std::printf("  failed frames: camera %ld, outer loop %ld; failed attitude steps %ld\n", camera_failures,
              controller.failed_frames(), controller.failed_imu_samples());
  std::printf("  step time on this machine (mean / worst): vision task %.1f / %.1f us, attitude task "
              "%.2f / %.1f us\n",
              total_outer_us / static_cast<double>(std::max(outer_calls, 1L)), max_outer_us,
              total_inner_us / static_cast<double>(steps + 1), max_inner_us);

  const bool ok = max_horizontal_m < kMaxHorizontalError_m &&
                  std::abs(min_height_m - z_d) < kMaxHeightError_m &&
                  std::abs(max_height_m - z_d) < kMaxHeightError_m && controller.failed_frames() == 0 &&
                  camera_failures == 0;
  std::printf("%s\n", ok ? "converged above the target" : "FAILED to converge above the target");
  return ok ? 0 : 1;
}
