#include "uavtrack/simulation.hpp"

#include <cmath>
#include <limits>

#include "uavtrack/frames.hpp"
#include "uavtrack/random.hpp"
#include "uavtrack/virtual_camera.hpp"

namespace uavtrack {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Noise streams: one generator per sensor, so changing one noise level leaves the others'
// sequences unchanged.
enum Stream : std::uint64_t { kGyro = 1, kAttitude = 2, kPixel = 3, kFlow = 4, kAltimeter = 5, kFault = 6 };

// plant_rate / rate as an integer >= 1, or 0 when it is not one.
long divisor(Scalar plant_rate, Scalar rate) noexcept {
  if (!(rate > 0) || !std::isfinite(rate)) return 0;
  const double ratio = static_cast<double>(plant_rate) / static_cast<double>(rate);
  const double rounded = std::round(ratio);
  if (rounded < 1 || std::abs(ratio - rounded) > 1e-9 * rounded) return 0;
  return static_cast<long>(rounded);
}

void push3(std::vector<double>& v, const Vec3& x) {
  v.push_back(x.x());
  v.push_back(x.y());
  v.push_back(x.z());
}

}  // namespace

Check NoiseParams::validate() const noexcept {
  detail::Checker c;
  c.require(std::isfinite(pixel_std_px) && pixel_std_px >= 0, "pixel_std_px", "finite and >= 0", pixel_std_px)
      .require(std::isfinite(flow_std_px_s) && flow_std_px_s >= 0, "flow_std_px_s", "finite and >= 0",
               flow_std_px_s)
      .require(std::isfinite(gyro_std_rad_s) && gyro_std_rad_s >= 0, "gyro_std_rad_s", "finite and >= 0",
               gyro_std_rad_s)
      .require(std::isfinite(attitude_std_rad) && attitude_std_rad >= 0, "attitude_std_rad",
               "finite and >= 0", attitude_std_rad)
      .require(std::isfinite(altimeter_std_m) && altimeter_std_m >= 0, "altimeter_std_m",
               "finite and >= 0", altimeter_std_m);
  return c.result;
}

Check FaultParams::validate() const noexcept {
  auto probability = [](Scalar p) { return std::isfinite(p) && p >= 0 && p <= 1; };
  detail::Checker c;
  c.require(probability(frame_drop_probability), "frame_drop_probability", "in [0, 1]", frame_drop_probability)
      .require(std::isfinite(camera_latency_s) && camera_latency_s >= 0 && camera_latency_s <= 10,
               "camera_latency_s", "in [0, 10] s", camera_latency_s)
      .require(probability(feature_nan_probability), "feature_nan_probability", "in [0, 1]",
               feature_nan_probability)
      .require(probability(feature_outlier_probability), "feature_outlier_probability", "in [0, 1]",
               feature_outlier_probability)
      .require(std::isfinite(feature_outlier_px) && feature_outlier_px >= 0, "feature_outlier_px",
               "finite and >= 0", feature_outlier_px)
      .require(probability(altimeter_spike_probability), "altimeter_spike_probability", "in [0, 1]",
               altimeter_spike_probability)
      .require(std::isfinite(altimeter_spike_m), "altimeter_spike_m", "finite", altimeter_spike_m)
      .require(probability(altimeter_dropout_probability), "altimeter_dropout_probability", "in [0, 1]",
               altimeter_dropout_probability)
      .require(gyro_bias_rad_s.allFinite(), "gyro_bias_rad_s", "finite", gyro_bias_rad_s.sum());
  return c.result;
}

const char* event_kind_name(EventKind kind) noexcept {
  switch (kind) {
    case EventKind::kTargetLost: return "target_lost";
    case EventKind::kTargetReacquired: return "target_reacquired";
    case EventKind::kTargetAcquired: return "target_acquired";
  }
  return "unknown";
}

SimulationParams::SimulationParams() noexcept {
  initial.position_I = Vec3(1, Scalar(0.8), -4);
  initial.rpy = Vec3(0, 0, Scalar(0.2));
}

Check SimulationParams::validate() const noexcept {
  detail::Checker c;
  c.require(std::isfinite(duration_s) && duration_s > 0, "duration_s", "finite and > 0", duration_s)
      .require(std::isfinite(plant_rate_hz) && plant_rate_hz > 0, "plant_rate_hz", "finite and > 0",
               plant_rate_hz)
      .require(divisor(plant_rate_hz, attitude_rate_hz) > 0, "attitude_rate_hz",
               "> 0 and a divisor of plant_rate_hz", attitude_rate_hz)
      .require(divisor(plant_rate_hz, camera_rate_hz) > 0, "camera_rate_hz",
               "> 0 and a divisor of plant_rate_hz", camera_rate_hz)
      .require(divisor(plant_rate_hz, record_rate_hz) > 0, "record_rate_hz",
               "> 0 and a divisor of plant_rate_hz", record_rate_hz)
      .require(static_cast<double>(duration_s) * static_cast<double>(record_rate_hz) <= kMaxSamples,
               "duration_s", "such that duration_s * record_rate_hz <= 5e7 samples", duration_s)
      .require(static_cast<double>(duration_s) * static_cast<double>(plant_rate_hz) <= kMaxSteps,
               "duration_s", "such that duration_s * plant_rate_hz <= 1e10 plant steps", duration_s)
      .require(initial.position_I.allFinite(), "initial.position_I", "finite", initial.position_I.sum())
      .require(initial.velocity_I.allFinite(), "initial.velocity_I", "finite", initial.velocity_I.sum())
      .require(initial.rpy.allFinite() && std::abs(std::cos(initial.rpy.y())) > kMinCosPitch,
               "initial.rpy", "finite with |pitch| < pi/2", initial.rpy.y())
      .require(initial.omega_B.allFinite(), "initial.omega_B", "finite", initial.omega_B.sum())
      .require(initial.position_I.z() < 0, "initial.position_I", "above the target plane (z < 0, NED)",
               initial.position_I.z());
  if (!c.result.ok()) return c.result;
  const Check groups[] = {detail::in_scope(vehicle.validate(), "vehicle"),
                          detail::in_scope(disturbance.validate(), "disturbance"),
                          detail::in_scope(actuator.validate(), "actuator"),
                          controller.validate(),
                          detail::in_scope(target.validate(), "target"),
                          detail::in_scope(noise.validate(), "noise"),
                          detail::in_scope(supervisor.validate(), "supervisor"),
                          detail::in_scope(faults.validate(), "faults")};
  for (const Check& g : groups) {
    if (!g.ok()) return g;
  }
  return Check{};
}

Scalar true_desired_height(const ControllerParams& controller, const TargetParams& target) noexcept {
  const MetrologyParams& m = controller.metrology;
  if (m.height_mode == HeightMode::kConstantHeight) return m.height_setpoint_m;
  const Vec3 centroid = target.points_m.colwise().mean().transpose();
  const Scalar r_max = (target.points_m.rowwise() - centroid.transpose()).rowwise().norm().maxCoeff();
  return controller.camera.focal_px * r_max / (m.sigma * m.r_opt_px);
}

namespace {

// One camera measurement, taken at capture time and delivered (latency) at a camera instant.
struct Capture {
  VisionInput input;           // all N rows, NaN where not visible or faulty
  Points2 virtual_px;          // N x 2 reprojection of the rows (NaN where not finite)
};

}  // namespace

void simulate(const SimulationParams& p, Trajectory& out) {
  const ControllerParams& ctl = p.controller;
  const long n_steps = std::lround(static_cast<double>(p.duration_s) * static_cast<double>(p.plant_rate_hz));
  const long att_div = divisor(p.plant_rate_hz, p.attitude_rate_hz);
  const long cam_div = divisor(p.plant_rate_hz, p.camera_rate_hz);
  const long rec_div = divisor(p.plant_rate_hz, p.record_rate_hz);
  const long latency = std::lround(static_cast<double>(p.faults.camera_latency_s) * static_cast<double>(p.plant_rate_hz));
  const Scalar dt = Scalar(1) / p.plant_rate_hz;
  const Scalar camera_dt = static_cast<Scalar>(cam_div) * dt;
  const int n = static_cast<int>(p.target.points_m.rows());

  // Buffers, allocated once.
  out = Trajectory{};
  out.feature_count = n;
  const std::size_t cap = static_cast<std::size_t>(n_steps / rec_div + 1);
  for (auto* v : {&out.t, &out.radius_px, &out.height_error, &out.thrust}) v->reserve(cap);
  for (auto* v : {&out.position, &out.velocity, &out.attitude, &out.body_rates, &out.target_position,
                  &out.target_velocity, &out.rel_position_est, &out.rel_position_true,
                  &out.rel_velocity_est, &out.rel_velocity_true, &out.torque, &out.attitude_cmd}) {
    v->reserve(3 * cap);
  }
  out.centroid_px.reserve(2 * cap);
  out.rotor_speeds.reserve(4 * cap);
  out.features_px.reserve(2 * n * cap);
  out.virtual_features_px.reserve(2 * n * cap);
  for (auto* v : {&out.switching_outer, &out.switching_inner, &out.tracking_mode, &out.features_rejected,
                  &out.height_rejected, &out.frame_dropped}) {
    v->reserve(cap);
  }
  out.events.reserve(64);
  out.desired_height_m = true_desired_height(ctl, p.target);

  Rng rng_gyro(p.noise.seed, p.stream * 16 + kGyro);
  Rng rng_att(p.noise.seed, p.stream * 16 + kAttitude);
  Rng rng_px(p.noise.seed, p.stream * 16 + kPixel);
  Rng rng_flow(p.noise.seed, p.stream * 16 + kFlow);
  Rng rng_alt(p.noise.seed, p.stream * 16 + kAltimeter);
  Rng rng_fault(p.noise.seed, p.stream * 16 + kFault);
  auto noise3 = [](Rng& rng, Scalar std_dev) {
    if (!(std_dev > 0)) return Vec3(Vec3::Zero());
    return Vec3(std_dev * Scalar(rng.normal()), std_dev * Scalar(rng.normal()), std_dev * Scalar(rng.normal()));
  };
  auto happens = [&rng_fault](Scalar probability) { return probability > 0 && rng_fault.uniform() < probability; };

  // Camera frame j is captured at plant step j * cam_div - latency (the k = 0 capture serves
  // the frames that would have been captured before the start).
  const std::size_t ring_size = static_cast<std::size_t>(latency / cam_div + 2);
  std::vector<Capture> ring(ring_size);
  Capture capture0;

  const Vec3 shape_centroid = p.target.points_m.colwise().mean().transpose();
  RigidBodyState x = p.initial;
  ImageMeasurement image;
  OuterLoopResult outer;
  SupervisorState supervisor;
  SupervisorReport report;
  PositionCommand command;
  TorqueCommand torque;
  Points3 points_I(n, 3), points_vel(n, 3);
  Vec4 rotor_speeds = Vec4::Zero();
  const Capture* current = nullptr;  // the measurement of the last camera frame
  bool frame_dropped = false;
  Status status = Status::kOk;
  long k = 0;

  // Takes the measurement of the current true state (with noise and faults).
  auto take = [&](const Vec3& offset, const Vec3& target_vel, const Vec3& gyro,
                  const Vec3& rpy_meas, Capture& c) {
    for (int i = 0; i < n; ++i) {
      points_I.row(i) = p.target.points_m.row(i) + offset.transpose();
      points_vel.row(i) = target_vel.transpose();
    }
    CameraPose pose{x.position_I, x.velocity_I, x.rpy, x.omega_B};
    observe(ctl.camera, pose, points_I, points_vel, image);
    constexpr Scalar kNaNs = std::numeric_limits<Scalar>::quiet_NaN();
    for (int i = 0; i < n; ++i) {
      if (!image.visible(i)) continue;  // already NaN
      if (p.noise.pixel_std_px > 0) {
        image.px(i, 0) += p.noise.pixel_std_px * Scalar(rng_px.normal());
        image.px(i, 1) += p.noise.pixel_std_px * Scalar(rng_px.normal());
      }
      if (p.noise.flow_std_px_s > 0) {
        image.px_rate(i, 0) += p.noise.flow_std_px_s * Scalar(rng_flow.normal());
        image.px_rate(i, 1) += p.noise.flow_std_px_s * Scalar(rng_flow.normal());
      }
      if (happens(p.faults.feature_nan_probability)) {
        image.px.row(i).setConstant(kNaNs);
        image.px_rate.row(i).setConstant(kNaNs);
      } else if (happens(p.faults.feature_outlier_probability)) {
        const Scalar angle = Scalar(6.283185307179586) * Scalar(rng_fault.uniform());
        image.px(i, 0) += p.faults.feature_outlier_px * std::cos(angle);
        image.px(i, 1) += p.faults.feature_outlier_px * std::sin(angle);
      }
    }
    c.input.features_px = image.px;
    c.input.flow_px = image.px_rate;
    c.input.rpy = rpy_meas;
    c.input.omega_B = gyro;
    Scalar h = -x.position_I.z() + (p.noise.altimeter_std_m > 0 ? p.noise.altimeter_std_m * Scalar(rng_alt.normal()) : 0);
    if (happens(p.faults.altimeter_dropout_probability)) {
      h = kNaNs;
    } else if (happens(p.faults.altimeter_spike_probability)) {
      h += p.faults.altimeter_spike_m;
    }
    c.input.height_m = h;
    c.virtual_px.resize(n, 2);
    for (int i = 0; i < n; ++i) {
      Vec2 v;
      if (reproject_to_virtual(ctl.camera, image.px.row(i).transpose(), rpy_meas.x(), rpy_meas.y(), v) ==
          Status::kOk) {
        c.virtual_px.row(i) = v.transpose();
      } else {
        c.virtual_px.row(i).setConstant(kNaNs);
      }
    }
  };

  for (;; ++k) {
    const Scalar t = static_cast<Scalar>(k) * dt;
    Vec3 offset, target_vel;
    target_motion(p.target, t, offset, target_vel);

    // (1) gyro and attitude reference.
    const Vec3 gyro = x.omega_B + p.faults.gyro_bias_rad_s + noise3(rng_gyro, p.noise.gyro_std_rad_s);
    Vec3 rpy_meas = x.rpy + noise3(rng_att, p.noise.attitude_std_rad);
    rpy_meas.z() = wrap_angle(rpy_meas.z());

    if (!(-x.position_I.z() > 0)) {
      status = Status::kGroundContact;
      break;
    }
    // Captures (the camera sees the current state; the frame arrives `latency` steps later).
    if (k == 0) take(offset, target_vel, gyro, rpy_meas, capture0);
    if ((k + latency) % cam_div == 0 && k + latency > 0) {
      take(offset, target_vel, gyro, rpy_meas, ring[static_cast<std::size_t>((k + latency) / cam_div) % ring_size]);
    }

    // (2) camera frame: supervisor (gates, outer loop, target-loss behaviour).
    if (k % cam_div == 0) {
      const long j = k / cam_div;
      frame_dropped = happens(p.faults.frame_drop_probability);
      if (!frame_dropped) {
        current = (j * cam_div - latency <= 0) ? &capture0 : &ring[static_cast<std::size_t>(j) % ring_size];
        status = supervised_outer_step(ctl, p.supervisor, current->input, camera_dt, supervisor, outer, report);
        if (status != Status::kOk) break;
        if (report.target_lost) out.events.push_back(Event{static_cast<double>(t), EventKind::kTargetLost});
        if (report.target_reacquired) {
          out.events.push_back(Event{static_cast<double>(t), EventKind::kTargetReacquired});
        }
        if (report.target_acquired) out.events.push_back(Event{static_cast<double>(t), EventKind::kTargetAcquired});
        command = supervisor.command;
      } else if (current == nullptr) {
        // No frame yet at all: fly level at hover thrust until the first one arrives.
        command.thrust_N = ctl.position.nominal_mass_kg * kGravity;
        command.attitude_rad = Vec3(0, 0, ctl.position.yaw_setpoint_rad);
      }
    }

    // (3) attitude loop.
    if (k % att_div == 0) {
      status = attitude_step(ctl, rpy_meas, gyro, command, torque);
      if (status != Status::kOk) break;
    }
    // The run starts airborne: the rotors are spun up to the first command.
    if (k == 0 && p.actuator.model == ActuatorModel::kRotors) {
      rotor_speeds = mix(p.actuator.rotors, command.thrust_N, torque.torque_Nm);
    }

    // (4) record.
    if (k % rec_div == 0) {
      const bool tracking = supervisor.mode == TrackingMode::kTracking && current != nullptr && supervisor.ever_tracked;
      out.t.push_back(static_cast<double>(t));
      push3(out.position, x.position_I);
      push3(out.velocity, x.velocity_I);
      push3(out.attitude, x.rpy);
      push3(out.body_rates, x.omega_B);
      const Vec3 target_pos = shape_centroid + offset;
      push3(out.target_position, target_pos);
      push3(out.target_velocity, target_vel);
      for (int i = 0; i < n; ++i) {
        for (int c = 0; c < 2; ++c) {
          out.features_px.push_back(current != nullptr ? current->input.features_px(i, c) : kNaN);
          out.virtual_features_px.push_back(tracking ? current->virtual_px(i, c) : kNaN);
        }
      }
      const Vec3 nan3 = Vec3::Constant(std::numeric_limits<Scalar>::quiet_NaN());
      out.centroid_px.push_back(tracking ? outer.metrology.centroid_px.x() : kNaN);
      out.centroid_px.push_back(tracking ? outer.metrology.centroid_px.y() : kNaN);
      out.radius_px.push_back(tracking ? outer.metrology.radius_px : kNaN);
      push3(out.rel_position_est, tracking ? outer.metrology.delta_xi_I : nan3);
      push3(out.rel_position_true,
            x.position_I - Vec3(target_pos.x(), target_pos.y(), -out.desired_height_m));
      push3(out.rel_velocity_est, tracking ? outer.velocity.delta_v_I : nan3);
      push3(out.rel_velocity_true, x.velocity_I - target_vel);
      out.height_error.push_back(-x.position_I.z() - out.desired_height_m);
      out.thrust.push_back(command.thrust_N);
      push3(out.torque, torque.torque_Nm);
      push3(out.attitude_cmd, command.attitude_rad);
      for (int r = 0; r < 4; ++r) out.rotor_speeds.push_back(rotor_speeds(r));
      out.switching_outer.push_back(tracking && command.inside_boundary ? 1 : 0);
      out.switching_inner.push_back(torque.inside_boundary ? 1 : 0);
      out.tracking_mode.push_back(static_cast<std::uint8_t>(supervisor.mode));
      out.features_rejected.push_back(static_cast<std::uint8_t>(report.features_rejected));
      out.height_rejected.push_back(report.height_rejected ? 1 : 0);
      out.frame_dropped.push_back(frame_dropped ? 1 : 0);
      ++out.samples;
    }
    out.end_time_s = static_cast<double>(t);
    if (k == n_steps) break;

    // (5) plant step.
    Scalar thrust = command.thrust_N;
    Vec3 tau = torque.torque_Nm;
    if (p.actuator.model == ActuatorModel::kRotors) {
      rotor_speeds = motor_lag_step(p.actuator.rotors, rotor_speeds, mix(p.actuator.rotors, thrust, tau), dt);
      rotor_wrench(p.actuator.rotors, rotor_speeds, thrust, tau);
    }
    status = rk4_step(p.vehicle, p.disturbance, t, dt, thrust, tau, x);
    if (status != Status::kOk) break;
    if (x.position_I.norm() > Scalar(1e6) || x.omega_B.norm() > Scalar(1e4)) {
      status = Status::kDiverged;
      break;
    }
  }
  if (status == Status::kOk && supervisor.mode != TrackingMode::kTracking) status = Status::kTargetNotVisible;
  out.status = status;
}

}  // namespace uavtrack
