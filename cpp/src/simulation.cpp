#include "uavtrack/simulation.hpp"

#include <cmath>
#include <limits>

#include "uavtrack/frames.hpp"
#include "uavtrack/random.hpp"

namespace uavtrack {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Noise streams: one generator per sensor, so changing one noise level leaves the others'
// sequences unchanged.
enum Stream : std::uint64_t { kGyro = 1, kAttitude = 2, kPixel = 3, kFlow = 4, kAltimeter = 5 };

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
                          detail::in_scope(noise.validate(), "noise")};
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

void simulate(const SimulationParams& p, Trajectory& out) {
  const ControllerParams& ctl = p.controller;
  const long n_steps = std::lround(static_cast<double>(p.duration_s) * static_cast<double>(p.plant_rate_hz));
  const long att_div = divisor(p.plant_rate_hz, p.attitude_rate_hz);
  const long cam_div = divisor(p.plant_rate_hz, p.camera_rate_hz);
  const long rec_div = divisor(p.plant_rate_hz, p.record_rate_hz);
  const Scalar dt = Scalar(1) / p.plant_rate_hz;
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
  out.switching_outer.reserve(cap);
  out.switching_inner.reserve(cap);
  out.desired_height_m = true_desired_height(ctl, p.target);

  Rng rng_gyro(p.noise.seed, p.stream * 16 + kGyro);
  Rng rng_att(p.noise.seed, p.stream * 16 + kAttitude);
  Rng rng_px(p.noise.seed, p.stream * 16 + kPixel);
  Rng rng_flow(p.noise.seed, p.stream * 16 + kFlow);
  Rng rng_alt(p.noise.seed, p.stream * 16 + kAltimeter);
  auto noise3 = [](Rng& rng, Scalar std_dev) {
    if (!(std_dev > 0)) return Vec3(Vec3::Zero());
    return Vec3(std_dev * Scalar(rng.normal()), std_dev * Scalar(rng.normal()), std_dev * Scalar(rng.normal()));
  };

  const Vec3 shape_centroid = p.target.points_m.colwise().mean().transpose();
  RigidBodyState x = p.initial;
  ImageMeasurement image;
  VisionInput vision;
  OuterLoopResult outer;
  PositionCommand command;
  TorqueCommand torque;
  Points3 points_I(n, 3), points_vel(n, 3);
  Vec4 rotor_speeds = Vec4::Zero();
  Status status = Status::kOk;
  long k = 0;
  for (;; ++k) {
    const Scalar t = static_cast<Scalar>(k) * dt;
    Vec3 offset, target_vel;
    target_motion(p.target, t, offset, target_vel);

    // (1) gyro and attitude reference.
    const Vec3 gyro = x.omega_B + noise3(rng_gyro, p.noise.gyro_std_rad_s);
    Vec3 rpy_meas = x.rpy + noise3(rng_att, p.noise.attitude_std_rad);
    rpy_meas.z() = wrap_angle(rpy_meas.z());

    // (2) camera, altimeter, outer loop.
    if (k % cam_div == 0) {
      const Scalar height_true = -x.position_I.z();
      if (!(height_true > 0)) {
        status = Status::kGroundContact;
        break;
      }
      for (int i = 0; i < n; ++i) {
        points_I.row(i) = p.target.points_m.row(i) + offset.transpose();
        points_vel.row(i) = target_vel.transpose();
      }
      CameraPose pose{x.position_I, x.velocity_I, x.rpy, x.omega_B};
      observe(ctl.camera, pose, points_I, points_vel, image);
      for (int i = 0; i < n; ++i) {
        if (!image.visible(i)) continue;
        if (p.noise.pixel_std_px > 0) {
          image.px(i, 0) += p.noise.pixel_std_px * Scalar(rng_px.normal());
          image.px(i, 1) += p.noise.pixel_std_px * Scalar(rng_px.normal());
        }
        if (p.noise.flow_std_px_s > 0) {
          image.px_rate(i, 0) += p.noise.flow_std_px_s * Scalar(rng_flow.normal());
          image.px_rate(i, 1) += p.noise.flow_std_px_s * Scalar(rng_flow.normal());
        }
      }
      if (image.visible_count < 3) {
        status = Status::kTargetNotVisible;
        break;
      }
      gather_visible(image, vision.features_px, vision.flow_px);
      vision.rpy = rpy_meas;
      vision.omega_B = gyro;
      vision.height_m = height_true +
                        (p.noise.altimeter_std_m > 0 ? p.noise.altimeter_std_m * Scalar(rng_alt.normal()) : 0);
      if (!(vision.height_m > 0)) vision.height_m = std::numeric_limits<Scalar>::min();
      status = outer_loop_step(ctl, vision, outer);
      if (status != Status::kOk) break;
      command = outer.command;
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
      out.t.push_back(static_cast<double>(t));
      push3(out.position, x.position_I);
      push3(out.velocity, x.velocity_I);
      push3(out.attitude, x.rpy);
      push3(out.body_rates, x.omega_B);
      const Vec3 target_pos = shape_centroid + offset;
      push3(out.target_position, target_pos);
      push3(out.target_velocity, target_vel);
      int j = 0;  // row in the compacted (visible) arrays
      for (int i = 0; i < n; ++i) {
        if (image.visible(i)) {
          out.features_px.push_back(image.px(i, 0));
          out.features_px.push_back(image.px(i, 1));
          out.virtual_features_px.push_back(outer.metrology.virtual_px(j, 0));
          out.virtual_features_px.push_back(outer.metrology.virtual_px(j, 1));
          ++j;
        } else {
          for (int c = 0; c < 2; ++c) {
            out.features_px.push_back(kNaN);
            out.virtual_features_px.push_back(kNaN);
          }
        }
      }
      out.centroid_px.push_back(outer.metrology.centroid_px.x());
      out.centroid_px.push_back(outer.metrology.centroid_px.y());
      out.radius_px.push_back(outer.metrology.radius_px);
      push3(out.rel_position_est, outer.metrology.delta_xi_I);
      push3(out.rel_position_true,
            x.position_I - Vec3(target_pos.x(), target_pos.y(), -out.desired_height_m));
      push3(out.rel_velocity_est, outer.velocity.delta_v_I);
      push3(out.rel_velocity_true, x.velocity_I - target_vel);
      out.height_error.push_back(-x.position_I.z() - out.desired_height_m);
      out.thrust.push_back(command.thrust_N);
      push3(out.torque, torque.torque_Nm);
      push3(out.attitude_cmd, command.attitude_rad);
      for (int r = 0; r < 4; ++r) out.rotor_speeds.push_back(rotor_speeds(r));
      out.switching_outer.push_back(command.inside_boundary ? 1 : 0);
      out.switching_inner.push_back(torque.inside_boundary ? 1 : 0);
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
  out.status = status;
}

}  // namespace uavtrack
