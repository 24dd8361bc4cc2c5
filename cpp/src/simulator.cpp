#include "uavtrack/simulator.hpp"

#include <cmath>
#include <limits>

#include "uavtrack/virtual_camera.hpp"

namespace uavtrack {

Simulator::Simulator(const SimulationParams& params, const OutputSet& outputs, CameraSensor* sensor)
    : p_(params),
      n_steps_(std::lround(static_cast<double>(params.duration_s) * static_cast<double>(params.plant_rate_hz))),
      att_div_(rate_divisor(params.plant_rate_hz, params.attitude_rate_hz)),
      cam_div_(rate_divisor(params.plant_rate_hz, params.camera_rate_hz)),
      rec_div_(rate_divisor(params.plant_rate_hz, params.record_rate_hz)),
      latency_(std::lround(static_cast<double>(params.faults.camera_latency_s) *
                           static_cast<double>(params.plant_rate_hz))),
      dt_(Scalar(1) / params.plant_rate_hz),
      camera_dt_(static_cast<Scalar>(cam_div_) * dt_),
      n_features_(static_cast<int>(params.target.points_m.rows())),
      ideal_(params.controller.camera, params.target, params.noise, params.faults, params.ground, params.stream),
      sensor_(sensor != nullptr ? sensor : &ideal_),
      imu_(params.noise, params.faults, params.stream),
      // Camera frame j is captured at plant step j * cam_div - latency.
      ring_(static_cast<std::size_t>(latency_ / cam_div_ + 2)),
      shape_centroid_(params.target.points_m.colwise().mean().transpose()),
      x_(params.initial) {
  if (p_.yaw_setpoint_from_initial) p_.controller.position.yaw_setpoint_rad = p_.initial.rpy.z();
  const std::size_t samples = static_cast<std::size_t>(n_steps_ / rec_div_ + 1);
  Recorder::reserve(out_, n_features_, samples, outputs);
  // At most one event per camera frame.
  out_.events.reserve(static_cast<std::size_t>(n_steps_ / cam_div_ + 1));
  out_.desired_height_m = true_desired_height(p_.controller, p_.target);
}

void Simulator::finish(Status status) noexcept {
  if (status == Status::kOk && supervisor_.mode != TrackingMode::kTracking) status = Status::kEndedTargetLost;
  status_ = status;
  out_.status = status;
  out_.last_frame_status = report_.outer_status;
  phase_ = Phase::kFinished;
}

void Simulator::begin_step() noexcept {
  const Scalar t = static_cast<Scalar>(k_) * dt_;
  target_motion(p_.target, t, offset_, target_vel_);
  imu_.sample(x_, gyro_, rpy_meas_);  // (1)
  // (2) captures: the camera sees the current state; the frame arrives `latency` steps later.
  const TruthSample truth{t, &x_, offset_, target_vel_, gyro_, rpy_meas_};
  if (k_ == 0) sensor_->capture(truth, capture0_);
  if ((k_ + latency_) % cam_div_ == 0 && k_ + latency_ > 0) {
    sensor_->capture(truth, ring_[static_cast<std::size_t>((k_ + latency_) / cam_div_) % ring_.size()]);
  }
  step_begun_ = true;
}

Status Simulator::advance() noexcept {
  while (phase_ == Phase::kRunning) {
    if (cancel_ != nullptr && cancel_->load(std::memory_order_relaxed)) {
      finish(Status::kCancelled);
      break;
    }
    if (!step_begun_) {
      if (!(-x_.position_I.z() > 0)) {
        finish(Status::kGroundContact);
        break;
      }
      begin_step();
      if (k_ % cam_div_ == 0) {
        phase_ = Phase::kAwaitingFrame;
        break;
      }
    }
    if (!finish_step()) break;
  }
  return status_;
}

const VisionInput& Simulator::sensor_frame() const noexcept {
  const long j = k_ / cam_div_;
  return (j * cam_div_ - latency_ <= 0) ? capture0_ : ring_[static_cast<std::size_t>(j) % ring_.size()];
}

Status Simulator::supervise(const VisionInput& frame) noexcept {
  const Status status =
      supervised_outer_step(p_.controller, p_.supervisor, frame, camera_dt_, supervisor_, outer_, report_);
  frame_dropped_ = false;
  if (status == Status::kNoAltimeter) {
    // Nothing to fly on yet (no plausible height ever): keep the level hover command.
    if (!has_frame_) {
      command_.thrust_N = p_.controller.position.nominal_mass_kg * kGravity;
      command_.attitude_rad = Vec3(0, 0, p_.controller.position.yaw_setpoint_rad);
    }
  } else if (status != Status::kOk) {
    finish(status);
    return status;
  } else {
    if (report_.logs_event) out_.events.push_back(Event{time_s(), report_.event});
    command_ = supervisor_.command;
  }
  has_frame_ = true;
  // What the recorder shows of this frame: the measured pixels and their virtual reprojection.
  last_px_ = frame.features_px;
  last_virtual_px_.resize(frame.features_px.rows(), 2);
  for (Eigen::Index i = 0; i < frame.features_px.rows(); ++i) {
    Vec2 v;
    if (reproject_to_virtual(p_.controller.camera, frame.features_px.row(i).transpose(), frame.rpy.x(),
                             frame.rpy.y(), v) == Status::kOk) {
      last_virtual_px_.row(i) = v.transpose();
    } else {
      last_virtual_px_.row(i).setConstant(std::numeric_limits<Scalar>::quiet_NaN());
    }
  }
  phase_ = Phase::kRunning;
  return status_;
}

Status Simulator::submit_sensor_frame() noexcept {
  if (phase_ != Phase::kAwaitingFrame) return Status::kInvalidArgument;
  if (sensor_->frame_dropped()) return skip_frame();
  return supervise(sensor_frame());
}

Status Simulator::submit_frame(const VisionInput& frame) noexcept {
  if (phase_ != Phase::kAwaitingFrame) return Status::kInvalidArgument;
  if (frame.features_px.rows() != n_features_ || frame.flow_px.rows() != n_features_) {
    return Status::kInvalidArgument;
  }
  return supervise(frame);
}

Status Simulator::skip_frame() noexcept {
  if (phase_ != Phase::kAwaitingFrame) return Status::kInvalidArgument;
  frame_dropped_ = true;
  if (!has_frame_) {
    // No frame yet at all: fly level at hover thrust until the first one arrives.
    command_.thrust_N = p_.controller.position.nominal_mass_kg * kGravity;
    command_.attitude_rad = Vec3(0, 0, p_.controller.position.yaw_setpoint_rad);
  }
  phase_ = Phase::kRunning;
  return status_;
}

void Simulator::record() noexcept {
  const bool tracking = supervisor_.mode == TrackingMode::kTracking;
  RecordSample s;
  s.t_s = time_s();
  s.state = &x_;
  const Vec3 target_pos = shape_centroid_ + offset_;
  s.target_position_I = target_pos;
  s.target_velocity_I = target_vel_;
  s.features_px = has_frame_ ? &last_px_ : nullptr;
  s.virtual_px = tracking ? &last_virtual_px_ : nullptr;
  s.outer = tracking ? &outer_ : nullptr;
  s.rel_position_true = x_.position_I - Vec3(target_pos.x(), target_pos.y(), -out_.desired_height_m);
  s.rel_velocity_true = x_.velocity_I - target_vel_;
  s.height_error_m = -x_.position_I.z() - out_.desired_height_m;
  s.command = &command_;
  s.torque = &torque_;
  s.rotor_speeds = rotor_speeds_;
  s.mode = supervisor_.mode;
  s.features_rejected = report_.features_rejected;
  s.height_rejected = report_.height_rejected;
  s.frame_dropped = frame_dropped_;
  s.ground_velocity = supervisor_.has_ground_velocity ? &supervisor_.ground_velocity_I : nullptr;
  Recorder::record(s, out_);
}

bool Simulator::finish_step() noexcept {
  const Scalar t = static_cast<Scalar>(k_) * dt_;
  // (4) attitude loop.
  if (k_ % att_div_ == 0) {
    const Status status = attitude_step(p_.controller, rpy_meas_, gyro_, command_, torque_);
    if (status != Status::kOk) {
      finish(status);
      return false;
    }
  }
  // The run starts airborne: the rotors are spun up to the first command.
  if (k_ == 0 && p_.actuator.model == ActuatorModel::kRotors) {
    rotor_speeds_ = mix(p_.actuator.rotors, command_.thrust_N, torque_.torque_Nm);
  }
  // (5) record.
  if (k_ % rec_div_ == 0) record();
  out_.end_time_s = time_s();
  if (k_ == n_steps_) {
    finish(Status::kOk);
    return false;
  }
  // (6) plant step.
  Scalar thrust = command_.thrust_N;
  Vec3 tau = torque_.torque_Nm;
  if (p_.actuator.model == ActuatorModel::kRotors) {
    rotor_speeds_ = motor_lag_step(p_.actuator.rotors, rotor_speeds_, mix(p_.actuator.rotors, thrust, tau), dt_);
    rotor_wrench(p_.actuator.rotors, rotor_speeds_, thrust, tau);
  }
  const Status status = rk4_step(p_.vehicle, p_.disturbance, t, dt_, thrust, tau, x_);
  if (status != Status::kOk) {
    finish(status);
    return false;
  }
  if (x_.position_I.norm() > Scalar(1e6) || x_.omega_B.norm() > Scalar(1e4)) {
    finish(Status::kDiverged);
    return false;
  }
  ++k_;
  step_begun_ = false;
  return true;
}

Trajectory Simulator::take_trajectory() noexcept { return std::move(out_); }

void simulate(const SimulationParams& params, Trajectory& out, const OutputSet& outputs,
              const std::atomic<bool>* cancel) {
  Simulator sim(params, outputs);
  sim.set_cancel_flag(cancel);
  while (true) {
    sim.advance();
    if (sim.finished()) break;
    sim.submit_sensor_frame();
  }
  out = sim.take_trajectory();
}

}  // namespace uavtrack
