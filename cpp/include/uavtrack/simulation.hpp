#pragma once
// The multi-rate closed-loop simulation (SPEC sections 2, 3, 8).
//
// Within plant step k (t_k = k dt): (1) sample the gyro; (2) at camera instants, image the
// target, read the altimeter and run the outer loop (metrology, velocity estimation, position
// loop) on the state at t_k, holding (u1, phi_d, theta_d) until the next camera instant;
// (3) at attitude-loop instants, run the attitude loop and hold tau; (4) record at recording
// instants; (5) one RK4 step with the inputs held and the disturbance at the stage times.
// All buffers are allocated before the loop; the loop itself does not allocate.

#include <cstdint>
#include <vector>

#include "uavtrack/actuator.hpp"
#include "uavtrack/controller.hpp"
#include "uavtrack/quadrotor.hpp"
#include "uavtrack/status.hpp"
#include "uavtrack/supervisor.hpp"
#include "uavtrack/target.hpp"

namespace uavtrack {

/// Sensor noise: white Gaussian, standard deviations (0 = noise-free). The paper's values
/// (section 5.2): pixel variance 0.5 px^2 -> 0.7071 px, flow 0.7071 px/s, gyro variance
/// 1e-4 (rad/s)^2 -> 0.01 rad/s.
struct NoiseParams {
  Scalar pixel_std_px = 0;        ///< on feature pixels, per camera frame
  Scalar flow_std_px_s = 0;       ///< on optic flow, per camera frame
  Scalar gyro_std_rad_s = 0;      ///< on body rates, per plant step
  Scalar attitude_std_rad = 0;    ///< on the attitude reference, per plant step
  Scalar altimeter_std_m = 0;     ///< on the height, per camera frame
  std::uint64_t seed = 0;         ///< every draw comes from generators seeded from (seed, stream)

  [[nodiscard]] Check validate() const noexcept;
};

/// Sensor faults injected by the simulation (all off by default). Probabilities are per camera
/// frame (per feature for the feature faults), drawn from their own seeded stream.
struct FaultParams {
  Scalar frame_drop_probability = 0;      ///< the whole camera frame is lost; the command is held
  Scalar camera_latency_s = 0;            ///< image, altimeter and the IMU sample paired with them arrive this late (s), rounded to plant steps
  Scalar feature_nan_probability = 0;     ///< a feature (pixel and flow) reads NaN
  Scalar feature_outlier_probability = 0; ///< a feature jumps by feature_outlier_px in a random direction
  Scalar feature_outlier_px = 50;         ///< size of an outlier jump (px), >= 0
  Scalar altimeter_spike_probability = 0; ///< the altimeter reads altimeter_spike_m too much
  Scalar altimeter_spike_m = 3;           ///< size of a spike (m)
  Scalar altimeter_dropout_probability = 0;  ///< the altimeter reads NaN
  Vec3 gyro_bias_rad_s = Vec3::Zero();    ///< constant gyro bias (rad/s)

  [[nodiscard]] Check validate() const noexcept;
};

/// Why a run logs an event.
enum class EventKind : int {
  kTargetLost = 0,        ///< tracking -> hold
  kTargetReacquired = 1,  ///< hold/search -> tracking
  kTargetAcquired = 2,    ///< first sight of the target after a search from the start
};

const char* event_kind_name(EventKind kind) noexcept;

struct Event {
  double t_s = 0;
  EventKind kind = EventKind::kTargetLost;
};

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
  RigidBodyState initial{};        ///< paper Scenario 1 by default (set in the constructor)
  std::uint64_t stream = 0;        ///< run index for batches: noise streams come from (seed, stream)

  SimulationParams() noexcept;

  /// First invalid field (Check::scope names the group). Rates must be positive and divide
  /// the plant rate; the recorded sample count is capped at kMaxSamples.
  [[nodiscard]] Check validate() const noexcept;

  static constexpr double kMaxSamples = 5e7;
  static constexpr double kMaxSteps = 1e10;  ///< about 3 hours of CPU time
};

/// A recorded run, structure of arrays (row-major, first axis time), always in double.
/// Widths: 3 for vectors, 2*N for features, 1 for scalars.
struct Trajectory {
  int feature_count = 0;
  std::size_t samples = 0;
  std::vector<double> t;                      ///< (T) s
  std::vector<double> position;               ///< (T, 3) NED m
  std::vector<double> velocity;               ///< (T, 3) NED m/s
  std::vector<double> attitude;               ///< (T, 3) roll, pitch, yaw rad
  std::vector<double> body_rates;             ///< (T, 3) rad/s
  std::vector<double> target_position;        ///< (T, 3) centroid of the target points, NED m
  std::vector<double> target_velocity;        ///< (T, 3) m/s
  std::vector<double> features_px;            ///< (T, N, 2) measured real pixels, NaN if not visible
  std::vector<double> virtual_features_px;    ///< (T, N, 2) centred virtual pixels, NaN if not visible
  std::vector<double> centroid_px;            ///< (T, 2)
  std::vector<double> radius_px;              ///< (T)
  std::vector<double> rel_position_est;       ///< (T, 3) estimated dxi, UAV minus desired
  std::vector<double> rel_position_true;      ///< (T, 3) true dxi
  std::vector<double> rel_velocity_est;       ///< (T, 3) estimated dv
  std::vector<double> rel_velocity_true;      ///< (T, 3) true dv
  std::vector<double> height_error;           ///< (T) true e_h = h - z_d
  std::vector<double> thrust;                 ///< (T) commanded u1, N
  std::vector<double> torque;                 ///< (T, 3) commanded tau, N m
  std::vector<double> attitude_cmd;           ///< (T, 3) phi_d, theta_d, psi_d rad
  std::vector<double> rotor_speeds;           ///< (T, 4) rad/s (zeros with the ideal actuator)
  std::vector<std::uint8_t> switching_outer;  ///< (T) |s| < eps
  std::vector<std::uint8_t> switching_inner;  ///< (T) |s'| < eps'
  std::vector<std::uint8_t> tracking_mode;    ///< (T) TrackingMode of the supervisor
  std::vector<std::uint8_t> features_rejected;  ///< (T) feature rows dropped by the gates (last frame)
  std::vector<std::uint8_t> height_rejected;  ///< (T) the last altimeter reading was rejected
  std::vector<std::uint8_t> frame_dropped;    ///< (T) the last camera frame was lost
  std::vector<Event> events;                  ///< target lost / reacquired, in time order
  double desired_height_m = 0;                ///< true z_d from the target geometry
  Status status = Status::kOk;
  double end_time_s = 0;                      ///< time of the last simulated instant
};

/// Desired height (m) for a target: f R_max / (sigma r_opt) in circle mode (R_max the largest
/// distance of a point from the points' centroid), the set-point in constant-height mode.
Scalar true_desired_height(const ControllerParams& controller, const TargetParams& target) noexcept;

/// Runs one simulation. Parameters must be valid (SimulationParams::validate()). The result
/// status tells how the run ended: kOk; kTargetNotVisible when the run ends with the target
/// lost (hold or search mode, see the events); or the failure that stopped it at end_time_s
/// (kGroundContact, kSingularAttitude, kDiverged). A lost target does not stop the run: the
/// supervisor holds, then levels and climbs, and tracking resumes when the target is seen
/// again. Estimates (centroid, radius, rel_*_est, virtual features) are NaN in samples where
/// the target is not tracked. Samples recorded up to the end are kept. Throws only
/// std::bad_alloc when the buffers cannot be allocated.
void simulate(const SimulationParams& params, Trajectory& out);

}  // namespace uavtrack
