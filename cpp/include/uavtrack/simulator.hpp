#pragma once
// The steppable closed-loop simulation: the multi-rate scheduler (docs/model.md §3) around
// the plant, a camera sensor model, the supervised controller and the recorder.
//
// Within plant step k (t_k = k dt): (1) sample the IMU; (2) capture a camera frame at capture
// instants (a frame arrives `latency` plant steps after it is captured); (3) at camera instants,
// hand the frame that arrives to the supervisor (gates, outer loop, target-loss behaviour) and
// hold its command until the next camera instant; (4) at attitude-loop instants, run the
// attitude loop and hold tau; (5) record at recording instants; (6) one RK4 step with the
// inputs held and the disturbance at the stage times.
//
// A Simulator pauses at every camera instant, before step (3): the caller reads the true state
// and either lets the built-in sensor model deliver its frame (submit_sensor_frame()) or hands
// in a frame of its own (submit_frame(), e.g. features from a rendered image and a front end),
// or reports the frame lost (skip_frame()). simulate() (simulation.hpp) is this loop with the
// built-in sensor model, entirely in C++.
//
// Buffers are allocated by the constructor; advancing does not allocate (the recorder's
// columns and the event log are reserved for the whole run).

#include <atomic>
#include <cstdint>
#include <vector>

#include "uavtrack/camera_sensor.hpp"
#include "uavtrack/recorder.hpp"
#include "uavtrack/simulation.hpp"

namespace uavtrack {

class Simulator {
 public:
  /// Prepares a run; `params` must be valid (SimulationParams::validate()). `sensor` replaces the
  /// built-in IdealCameraSensor for submit_sensor_frame() (not owned; nullptr: built-in).
  /// Throws std::bad_alloc only, when the buffers cannot be allocated.
  explicit Simulator(const SimulationParams& params, const OutputSet& outputs = all_outputs(),
                     CameraSensor* sensor = nullptr);
  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;

  /// Runs plant steps up to the next camera instant (then awaiting_frame() is true) or to the
  /// end of the run (then finished() is true). Returns the run's status so far.
  Status advance() noexcept;
  /// The frame the sensor model delivers at this camera instant (latency included).
  const VisionInput& sensor_frame() const noexcept;
  /// Hands the sensor model's frame to the supervisor (or drops it, as its fault model says).
  Status submit_sensor_frame() noexcept;
  /// Hands an external frame to the supervisor. Its rows are the target features (at most
  /// kMaxFeatures). Returns kInvalidArgument when no frame is awaited or the rows differ.
  Status submit_frame(const VisionInput& frame) noexcept;
  /// The frame of this camera instant is lost: the command in force is held.
  Status skip_frame() noexcept;

  bool awaiting_frame() const noexcept { return phase_ == Phase::kAwaitingFrame; }
  bool finished() const noexcept { return phase_ == Phase::kFinished; }
  Status status() const noexcept { return status_; }
  double time_s() const noexcept { return static_cast<double>(k_) * static_cast<double>(dt_); }
  long step_index() const noexcept { return k_; }
  const RigidBodyState& state() const noexcept { return x_; }
  const Vec3& target_offset() const noexcept { return offset_; }
  const Vec3& target_velocity() const noexcept { return target_vel_; }
  const SupervisorState& supervisor() const noexcept { return supervisor_; }
  const SupervisorReport& last_report() const noexcept { return report_; }
  const PositionCommand& command() const noexcept { return command_; }
  const Trajectory& trajectory() const noexcept { return out_; }
  /// Moves the recorded run out (call once finished; the Simulator is spent afterwards).
  Trajectory take_trajectory() noexcept;

  /// A flag another thread may set to stop the run at the next plant step (status kCancelled).
  void set_cancel_flag(const std::atomic<bool>* flag) noexcept { cancel_ = flag; }

 private:
  enum class Phase { kRunning, kAwaitingFrame, kFinished };

  void begin_step() noexcept;          // steps (1)-(2) of plant step k_
  bool finish_step() noexcept;         // steps (4)-(6); false when the run ended
  Status supervise(const VisionInput& frame) noexcept;
  void record() noexcept;
  void finish(Status status) noexcept;

  SimulationParams p_;
  long n_steps_, att_div_, cam_div_, rec_div_, latency_;
  Scalar dt_, camera_dt_;
  int n_features_;
  IdealCameraSensor ideal_;
  CameraSensor* sensor_;
  ImuModel imu_;
  std::vector<VisionInput> ring_;      // frames in flight (latency)
  VisionInput capture0_;               // serves the frames that would have been captured before t = 0
  Vec3 shape_centroid_;
  RigidBodyState x_;
  Vec3 offset_ = Vec3::Zero(), target_vel_ = Vec3::Zero();
  Vec3 gyro_ = Vec3::Zero(), rpy_meas_ = Vec3::Zero();
  OuterLoopResult outer_;
  SupervisorState supervisor_;
  SupervisorReport report_;
  PositionCommand command_;
  TorqueCommand torque_;
  Vec4 rotor_speeds_ = Vec4::Zero();
  Points2 last_px_, last_virtual_px_;  // the last frame handed to the supervisor
  bool has_frame_ = false;             // a frame has been handed in
  bool frame_dropped_ = false;
  Trajectory out_;
  const std::atomic<bool>* cancel_ = nullptr;
  Status status_ = Status::kOk;
  Phase phase_ = Phase::kRunning;
  long k_ = 0;
  bool step_begun_ = false;
};

}  // namespace uavtrack
