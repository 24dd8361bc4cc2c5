#pragma once
// Sensor models of the simulation: what the camera and the altimeter deliver for one frame,
// given the true state. The scheduler (simulator.hpp) calls a CameraSensor at capture instants
// and hands the captured frame to the supervisor at the camera instant it arrives (latency).
// IdealCameraSensor is the paper's sensor: exact projections of the target points with white
// Gaussian noise (docs/model.md §3) and the injected faults; a rendered camera with a front end
// is another CameraSensor, or feeds the Simulator frame by frame from outside.

#include <cstdint>

#include "uavtrack/controller.hpp"
#include "uavtrack/quadrotor.hpp"
#include "uavtrack/random.hpp"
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
  Scalar occlusion_start_s = 0;           ///< the target (not the ground) is hidden from this time (s), >= 0
  Scalar occlusion_duration_s = 0;        ///< ... for this long (s), >= 0 (0: no occlusion)

  [[nodiscard]] Check validate() const noexcept;
};

/// The textured ground around the target (docs/model.md §10): static points on z = 0 that the
/// camera images beside the target, for the velocity over ground.
struct GroundParams {
  /// Ground points per frame (0: none), at most kMaxFeatures: each frame draws this many pixels
  /// uniformly over the image and images the ground point seen there (so they are inside the
  /// field of view and on the plane z = 0), except where the target covers the ground.
  int features_per_image = 0;

  [[nodiscard]] Check validate() const noexcept;
};

/// The true situation at one plant instant, as the sensors see it.
struct TruthSample {
  Scalar t_s = 0;
  const RigidBodyState* state = nullptr;  ///< true vehicle state
  Vec3 target_offset_I = Vec3::Zero();    ///< displacement of the target points from their definition (m)
  Vec3 target_velocity_I = Vec3::Zero();  ///< target velocity (m/s)
  Vec3 gyro_B = Vec3::Zero();             ///< the IMU's gyro sample at this instant (rad/s)
  Vec3 rpy_measured = Vec3::Zero();       ///< the attitude reference's sample (rad)
};

/// A camera + altimeter model. capture() fills one frame (all N target rows, NaN where a
/// feature is not seen); frame_dropped() says whether the frame delivered at a camera instant
/// is lost. Implementations must not allocate and must be deterministic.
class CameraSensor {
 public:
  virtual ~CameraSensor() = default;
  virtual void capture(const TruthSample& truth, VisionInput& frame) noexcept = 0;
  virtual bool frame_dropped() noexcept = 0;
};

/// The paper's camera: exact projection of the target points, Gaussian pixel/flow/altimeter
/// noise, and the feature/altimeter/frame faults of FaultParams. Each noise source has its own
/// generator seeded from (noise.seed, 16 * stream + source), so changing one level leaves the
/// other sequences unchanged.
class IdealCameraSensor final : public CameraSensor {
 public:
  IdealCameraSensor(const Camera& camera, const TargetParams& target, const NoiseParams& noise,
                    const FaultParams& faults, const GroundParams& ground, std::uint64_t stream) noexcept;
  void capture(const TruthSample& truth, VisionInput& frame) noexcept override;
  bool frame_dropped() noexcept override;

 private:
  bool happens(Scalar probability) noexcept;
  void capture_ground(const TruthSample& truth, VisionInput& frame) noexcept;

  Camera camera_;
  TargetParams target_;
  NoiseParams noise_;
  FaultParams faults_;
  GroundParams ground_;
  Scalar target_radius_m_;  ///< largest distance of a target point from the points' centroid
  Rng rng_pixel_, rng_flow_, rng_altimeter_, rng_fault_, rng_ground_;
};

/// The IMU of the simulation: gyro = omega + bias + noise, attitude = truth + noise (yaw
/// wrapped), drawn every plant step from the gyro and attitude streams.
class ImuModel {
 public:
  ImuModel(const NoiseParams& noise, const FaultParams& faults, std::uint64_t stream) noexcept;
  void sample(const RigidBodyState& state, Vec3& gyro_B, Vec3& rpy) noexcept;

 private:
  Scalar gyro_std_, attitude_std_;
  Vec3 bias_;
  Rng rng_gyro_, rng_attitude_;
};

/// Noise stream numbers within a run's block of 16 (stable: they fix every seeded sequence).
enum NoiseStream : std::uint64_t { kGyroStream = 1, kAttitudeStream = 2, kPixelStream = 3, kFlowStream = 4,
                                   kAltimeterStream = 5, kFaultStream = 6, kGroundStream = 7 };

}  // namespace uavtrack
