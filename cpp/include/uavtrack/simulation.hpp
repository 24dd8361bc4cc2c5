#pragma once
// The parameters of a closed-loop simulation and the whole-run entry point simulate()
// (docs/model.md §2, §3, §8). The scheduler itself is the Simulator (simulator.hpp); the sensor
// models are in camera_sensor.hpp, the recorded outputs in recorder.hpp.

#include <atomic>
#include <cstdint>
#include <vector>

#include "uavtrack/actuator.hpp"
#include "uavtrack/camera_sensor.hpp"
#include "uavtrack/controller.hpp"
#include "uavtrack/gain_design.hpp"
#include "uavtrack/quadrotor.hpp"
#include "uavtrack/recorder.hpp"
#include "uavtrack/status.hpp"
#include "uavtrack/supervisor.hpp"
#include "uavtrack/target.hpp"

namespace uavtrack {

struct SimulationParams {
  Scalar duration_s = 20;
  Scalar plant_rate_hz = 1000;     ///< RK4 step rate
  Scalar attitude_rate_hz = 1000;  ///< attitude loop; divides the plant rate
  Scalar camera_rate_hz = 100;     ///< camera, estimator, position loop; divides the plant rate
  Scalar record_rate_hz = 100;     ///< output sampling; divides the plant rate
  VehicleParams vehicle{};
  DisturbanceParams disturbance{};
  ActuatorParams actuator{};
  ControllerParams controller{};
  TargetParams target{};
  NoiseParams noise{};
  SupervisorParams supervisor{};   ///< gating and target-loss behaviour (supervisor.hpp)
  FaultParams faults{};
  GroundParams ground{};           ///< ground texture for the velocity over ground (camera_sensor.hpp)
  RigidBodyState initial{};        ///< paper Scenario 1 by default (set in the constructor)
  std::uint64_t stream = 0;        ///< run index for batches: noise streams come from (seed, stream)
  /// The yaw set-point is the initial yaw (overrides controller.position.yaw_setpoint_rad): a
  /// vehicle that keeps the heading it had when the run started (the paper sets both to 0.2).
  bool yaw_setpoint_from_initial = false;

  SimulationParams() noexcept;

  /// First invalid field (Check::scope names the group). Rates must be positive and divide
  /// the plant rate; the recorded sample count is capped at kMaxSamples.
  [[nodiscard]] Check validate() const noexcept;

  /// The recording may take at most this much memory (MB), checked by validate() before a
  /// run starts (estimated_record_bytes(): every output, at record_rate_hz for duration_s).
  Scalar record_memory_limit_mb = 2048;

  /// Bytes the recorded outputs of a run take (every output recorded).
  [[nodiscard]] double estimated_record_bytes() const noexcept;

  static constexpr double kMaxSamples = 5e7;
  static constexpr double kMaxSteps = 1e10;  ///< about 3 hours of CPU time
};

/// plant_rate / rate as an integer >= 1, or 0 when `rate_hz` does not divide `plant_rate_hz`.
long rate_divisor(Scalar plant_rate_hz, Scalar rate_hz) noexcept;

/// Desired height (m) for a target: f R_max / (sigma r_opt) in circle mode (R_max the largest
/// distance of a point from the points' centroid), the set-point in constant-height mode.
Scalar true_desired_height(const ControllerParams& controller, const TargetParams& target) noexcept;

/// The uncertainty bounds a scenario implies for the gain check (check_gains()): the plant's
/// mass error |m - m-bar| and true inertia, and the largest disturbance force and torque; the
/// other bounds are 0.
UncertaintyBounds scenario_uncertainty_bounds(const SimulationParams& params) noexcept;

/// Runs one simulation with the built-in sensor model (a Simulator run to the end). Parameters
/// must be valid (SimulationParams::validate()). The result status tells how the run ended:
/// kOk; kEndedTargetLost when the run ends with the target lost (hold or search mode, see the
/// events); or the failure that stopped it at end_time_s (kGroundContact, kSingularAttitude,
/// kDiverged; kCancelled when `cancel` was set). A lost target does not stop the run: the
/// supervisor holds, then levels and climbs, and tracking resumes when the target is seen
/// again. Estimates (centroid, radius, rel_*_est, virtual features) are NaN in samples where
/// the target is not tracked. Samples recorded up to the end are kept. Throws only
/// std::bad_alloc when the buffers cannot be allocated.
void simulate(const SimulationParams& params, Trajectory& out, const OutputSet& outputs = all_outputs(),
              const std::atomic<bool>* cancel = nullptr);

}  // namespace uavtrack
