// Bindings of the flight-stack interface (docs/flight.md): the set-point adapters
// (setpoint.hpp), the IMU/frame pairing (timestamps.hpp), the supervised outer step as flight
// software calls it (supervisor.hpp), and the vehicle double of the MAVLink loopback rig.
#include "common.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "scenario_config.hpp"
#include "uavtrack/setpoint.hpp"
#include "uavtrack/timestamps.hpp"

namespace uavtrack::bindings {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

ThrustMapping checked_mapping(double nominal_mass_kg, double hover_throttle) {
  ThrustMapping mapping{static_cast<Scalar>(nominal_mass_kg), static_cast<Scalar>(hover_throttle)};
  const Check check = mapping.validate();
  if (!check.ok()) {
    throw py::value_error(std::string(check.field) + " must be " + check.requirement + ", got " +
                          format_value(check.value));
  }
  return mapping;
}

Vec4 to_quaternion(const py::object& obj, const char* name) {
  const Vec4 q = to_vec<4>(obj, name);
  if (!(q.norm() > Scalar(1e-9))) throw py::value_error(std::string(name) + " = " + format_row(q) + " has no direction (norm 0)");
  return q;
}

// N x 2 rows that may hold NaN or inf (the supervisor gates them): shape and count checked only.
Points2 to_gated_points(const py::handle& obj, const char* name) {
  const Array arr = as_array(obj, name);
  if (arr.ndim() != 2 || arr.shape(1) != 2) {
    throw py::value_error(std::string(name) + " must have shape (N, 2), got " + shape_string(arr));
  }
  if (arr.shape(0) > kMaxFeatures) {
    throw py::value_error(std::string(name) + " has " + std::to_string(arr.shape(0)) + " rows; at most " +
                          std::to_string(kMaxFeatures) + " (UAVTRACK_MAX_FEATURES) are supported");
  }
  Points2 points(arr.shape(0), 2);
  const auto view = arr.unchecked<2>();
  for (py::ssize_t k = 0; k < arr.shape(0); ++k)
    for (int c = 0; c < 2; ++c) points(k, c) = static_cast<Scalar>(view(k, c));
  return points;
}

template <typename T>
py::array_t<double> vector_to_numpy(const std::vector<T>& v, std::vector<py::ssize_t> shape) {
  py::array_t<double> arr(shape);
  double* out = arr.mutable_data();
  for (std::size_t i = 0; i < v.size(); ++i) out[i] = static_cast<double>(v[i]);
  return arr;
}

// ---------------------------------------------------------------------------------------------
// The supervised controller.

/// What one supervised camera frame produced (SupervisedController.step()).
struct SupervisedStep {
  Status status = Status::kOk;
  bool has_command = false;
  PositionCommand command{};
  TrackingMode mode = TrackingMode::kTracking;
  SupervisorReport report{};
  bool estimates_valid = false;
  Vec3 delta_xi = Vec3::Constant(std::numeric_limits<Scalar>::quiet_NaN());
  Vec3 delta_v = Vec3::Constant(std::numeric_limits<Scalar>::quiet_NaN());
  Vec3 rho_V = Vec3::Constant(std::numeric_limits<Scalar>::quiet_NaN());
  double desired_height_m = kNaN;
  double radius_px = kNaN;
  Vec2 centroid_px = Vec2::Constant(std::numeric_limits<Scalar>::quiet_NaN());
  double height_m = kNaN;  ///< the height the supervisor used (accepted or predicted)
};

class SupervisedController {
 public:
  explicit SupervisedController(const py::dict& config) {
    const SimulationParams p = params_from(config);
    controller_ = p.controller;
    supervisor_ = p.supervisor;
  }

  SupervisedStep step(const py::object& features_px, const py::object& flow_px, const py::object& rpy,
                      const py::object& body_rates, double height, double dt) {
    VisionInput in;
    in.features_px = to_gated_points(features_px, "features_px");
    in.flow_px = to_gated_points(flow_px, "flow_px");
    if (in.flow_px.rows() != in.features_px.rows()) {
      throw py::value_error("flow_px must have as many rows as features_px (" +
                            std::to_string(in.features_px.rows()) + "), got " + std::to_string(in.flow_px.rows()));
    }
    in.rpy = to_vec3(rpy, "rpy");
    in.omega_B = to_vec3(body_rates, "body_rates");
    in.height_m = static_cast<Scalar>(height);  // NaN, inf, <= 0 or a jump: gated by the supervisor
    const Scalar dt_s = require_positive(dt, "dt");
    SupervisedStep r;
    OuterLoopResult out;
    r.status = supervised_outer_step(controller_, supervisor_, in, dt_s, state_, out, r.report);
    r.has_command = r.status == Status::kOk && state_.has_command;
    r.command = state_.command;
    r.mode = state_.mode;
    r.height_m = state_.has_height ? static_cast<double>(state_.height_m) : kNaN;
    r.estimates_valid = r.status == Status::kOk && state_.mode == TrackingMode::kTracking &&
                        r.report.outer_status == Status::kOk;
    if (r.estimates_valid) {
      r.delta_xi = out.metrology.delta_xi_I;
      r.delta_v = out.velocity.delta_v_I;
      r.rho_V = out.metrology.rho_V;
      r.desired_height_m = out.metrology.desired_height_m;
      r.radius_px = out.metrology.radius_px;
      r.centroid_px = out.metrology.centroid_px;
    }
    return r;
  }

  void reset() { state_ = SupervisorState{}; }
  const SupervisorState& state() const { return state_; }

 private:
  ControllerParams controller_;
  SupervisorParams supervisor_;
  SupervisorState state_;
};

// ---------------------------------------------------------------------------------------------
// The vehicle double: uavtrack's plant and attitude loop stepped at the plant rate between the
// commands of a companion, in the step order of simulate() (simulation.cpp): (1) gyro sample,
// (2) [the camera frame and the companion's command, outside], (3) attitude loop, (4) record,
// (5) RK4. A test double of a flight controller in offboard attitude mode, not PX4.

enum Stream : std::uint64_t { kGyro = 1, kAttitude = 2 };  // the noise streams of simulation.cpp

class VehicleDouble {
 public:
  VehicleDouble(const py::dict& config, double hover_throttle)
      : p_(params_from(config)),
        mapping_(checked_mapping(static_cast<double>(p_.controller.position.nominal_mass_kg), hover_throttle)),
        rng_gyro_(p_.noise.seed, p_.stream * 16 + kGyro),
        rng_att_(p_.noise.seed, p_.stream * 16 + kAttitude) {
    x_ = p_.initial;
    att_div_ = std::lround(static_cast<double>(p_.plant_rate_hz / p_.attitude_rate_hz));
    rec_div_ = std::lround(static_cast<double>(p_.plant_rate_hz / p_.record_rate_hz));
    dt_ = Scalar(1) / p_.plant_rate_hz;
    const long n_steps = std::lround(static_cast<double>(p_.duration_s * p_.plant_rate_hz));
    const std::size_t cap = static_cast<std::size_t>(n_steps / rec_div_ + 2);
    for (auto* v : {&t_, &thrust_, &height_error_}) v->reserve(cap);
    for (auto* v : {&position_, &velocity_, &attitude_, &body_rates_, &target_position_, &target_velocity_,
                    &rel_position_true_, &rel_velocity_true_, &torque_rec_, &attitude_cmd_}) {
      v->reserve(3 * cap);
    }
    rotor_speeds_rec_.reserve(4 * cap);
    desired_height_ = true_desired_height(p_.controller, p_.target);
    const Vec3 c = p_.target.points_m.colwise().mean().transpose();
    shape_centroid_ = c;
  }

  /// The companion's SET_ATTITUDE_TARGET: quaternion (w, x, y, z) and normalised thrust.
  void set_command(const py::object& q_obj, double thrust) {
    const Vec4 q = to_quaternion(q_obj, "q_wxyz");
    const Scalar t = require_finite(thrust, "thrust");
    command_.attitude_rad = euler_from_quaternion(q);
    command_.thrust_N = thrust_from_normalized(mapping_, std::clamp(t, Scalar(0), Scalar(1)));
    has_command_ = true;
  }

  /// The double's own stand-in for the autopilot's hold (offboard left or never entered): the
  /// true mass accelerates at a = -velocity / damping_s (no position hold), at this yaw; the
  /// thrust and attitude follow from u = m (g e3 - a) by eq. (43), tilt within 0.35 rad.
  void hold(double yaw, double damping_s) {
    const Scalar psi = require_finite(yaw, "yaw");
    const Scalar tau = require_positive(damping_s, "damping_s");
    Vec3 u = p_.vehicle.mass_kg * (Vec3(0, 0, kGravity) + x_.velocity_I / tau);
    u.z() = std::max(u.z(), Scalar(0.5) * p_.vehicle.mass_kg * kGravity);
    const Scalar horizontal = std::hypot(u.x(), u.y()), limit = u.z() * std::tan(Scalar(0.35));
    if (horizontal > limit) {
      u.x() *= limit / horizontal;
      u.y() *= limit / horizontal;
    }
    const Scalar u1 = u.norm();
    command_.thrust_N = u1;
    command_.attitude_rad = Vec3(std::asin((u.x() * std::sin(psi) - u.y() * std::cos(psi)) / u1),
                                 std::atan2(u.x() * std::cos(psi) + u.y() * std::sin(psi), u.z()), psi);
    has_command_ = true;
  }

  /// Advances `steps` plant steps with the command held. Returns the status name ("ok", or why
  /// the plant stopped: "ground_contact", "singular_attitude", "diverged").
  std::string advance(long steps) {
    if (steps < 0) throw py::value_error("steps must be >= 0, got " + std::to_string(steps));
    if (!has_command_) throw py::value_error("advance() before the first command (set_command or hold)");
    if (status_ != Status::kOk) return status_name(status_);
    py::gil_scoped_release release;
    for (long i = 0; i < steps && status_ == Status::kOk; ++i) step(true);
    return status_name(status_);
  }

  /// The last instant of a run: gyro, attitude loop and record, without the RK4 step.
  std::string finish() {
    if (!has_command_) throw py::value_error("finish() before the first command");
    if (status_ == Status::kOk) step(false);
    return status_name(status_);
  }

  double time() const { return static_cast<double>(k_) * static_cast<double>(dt_); }
  long step_index() const { return k_; }
  const RigidBodyState& state() const { return x_; }
  const SimulationParams& params() const { return p_; }
  Status status() const { return status_; }
  const PositionCommand& command() const { return command_; }

  /// Target points and their velocity at the current time (NED).
  std::pair<Points3, Points3> target() const {
    Vec3 offset, vel;
    target_motion(p_.target, static_cast<Scalar>(time()), offset, vel);
    const Eigen::Index n = p_.target.points_m.rows();
    Points3 P(n, 3), V(n, 3);
    for (Eigen::Index i = 0; i < n; ++i) {
      P.row(i) = p_.target.points_m.row(i) + offset.transpose();
      V.row(i) = vel.transpose();
    }
    return {P, V};
  }

  py::dict trajectory() const {
    const auto T = static_cast<py::ssize_t>(t_.size());
    py::dict d;
    d["t"] = vector_to_numpy(t_, {T});
    d["position"] = vector_to_numpy(position_, {T, 3});
    d["velocity"] = vector_to_numpy(velocity_, {T, 3});
    d["attitude"] = vector_to_numpy(attitude_, {T, 3});
    d["body_rates"] = vector_to_numpy(body_rates_, {T, 3});
    d["target_position"] = vector_to_numpy(target_position_, {T, 3});
    d["target_velocity"] = vector_to_numpy(target_velocity_, {T, 3});
    d["rel_position_true"] = vector_to_numpy(rel_position_true_, {T, 3});
    d["rel_velocity_true"] = vector_to_numpy(rel_velocity_true_, {T, 3});
    d["height_error"] = vector_to_numpy(height_error_, {T});
    d["thrust"] = vector_to_numpy(thrust_, {T});
    d["torque"] = vector_to_numpy(torque_rec_, {T, 3});
    d["attitude_cmd"] = vector_to_numpy(attitude_cmd_, {T, 3});
    d["rotor_speeds"] = vector_to_numpy(rotor_speeds_rec_, {T, 4});
    d["desired_height"] = static_cast<double>(desired_height_);
    d["status"] = status_name(status_);
    d["end_time"] = t_.empty() ? 0.0 : t_.back();
    return d;
  }

 private:
  static void push3(std::vector<double>& v, const Vec3& a) {
    v.push_back(a.x());
    v.push_back(a.y());
    v.push_back(a.z());
  }

  void step(bool integrate) {
    const Scalar t = static_cast<Scalar>(time());
    Vec3 gyro = x_.omega_B + p_.faults.gyro_bias_rad_s;
    if (p_.noise.gyro_std_rad_s > 0) {
      for (int i = 2; i >= 0; --i) gyro(i) += p_.noise.gyro_std_rad_s * Scalar(rng_gyro_.normal());  // z first, as ImuModel
    }
    Vec3 rpy_meas = x_.rpy;
    if (p_.noise.attitude_std_rad > 0) {
      for (int i = 2; i >= 0; --i) rpy_meas(i) += p_.noise.attitude_std_rad * Scalar(rng_att_.normal());
    }
    rpy_meas.z() = wrap_angle(rpy_meas.z());
    if (!(-x_.position_I.z() > 0)) {
      status_ = Status::kGroundContact;
      return;
    }
    if (k_ % att_div_ == 0) {
      const Status s = attitude_step(p_.controller, rpy_meas, gyro, command_, torque_);
      if (s != Status::kOk) {
        status_ = s;
        return;
      }
    }
    if (k_ == 0 && p_.actuator.model == ActuatorModel::kRotors) {
      rotor_speeds_ = mix(p_.actuator.rotors, command_.thrust_N, torque_.torque_Nm);
    }
    if (k_ % rec_div_ == 0) record(t);
    if (!integrate) return;
    Scalar thrust = command_.thrust_N;
    Vec3 tau = torque_.torque_Nm;
    if (p_.actuator.model == ActuatorModel::kRotors) {
      rotor_speeds_ = motor_lag_step(p_.actuator.rotors, rotor_speeds_, mix(p_.actuator.rotors, thrust, tau), dt_);
      rotor_wrench(p_.actuator.rotors, rotor_speeds_, thrust, tau);
    }
    const Status s = rk4_step(p_.vehicle, p_.disturbance, t, dt_, thrust, tau, x_);
    if (s != Status::kOk) {
      status_ = s;
      return;
    }
    if (x_.position_I.norm() > Scalar(1e6) || x_.omega_B.norm() > Scalar(1e4)) {
      status_ = Status::kDiverged;
      return;
    }
    ++k_;
  }

  void record(Scalar t) {
    Vec3 offset, target_vel;
    target_motion(p_.target, t, offset, target_vel);
    const Vec3 target_pos = shape_centroid_ + offset;
    t_.push_back(static_cast<double>(t));
    push3(position_, x_.position_I);
    push3(velocity_, x_.velocity_I);
    push3(attitude_, x_.rpy);
    push3(body_rates_, x_.omega_B);
    push3(target_position_, target_pos);
    push3(target_velocity_, target_vel);
    push3(rel_position_true_, x_.position_I - Vec3(target_pos.x(), target_pos.y(), -desired_height_));
    push3(rel_velocity_true_, x_.velocity_I - target_vel);
    height_error_.push_back(static_cast<double>(-x_.position_I.z() - desired_height_));
    thrust_.push_back(static_cast<double>(command_.thrust_N));
    push3(torque_rec_, torque_.torque_Nm);
    push3(attitude_cmd_, command_.attitude_rad);
    for (int r = 0; r < 4; ++r) rotor_speeds_rec_.push_back(static_cast<double>(rotor_speeds_(r)));
  }

  SimulationParams p_;
  ThrustMapping mapping_;
  Rng rng_gyro_, rng_att_;
  RigidBodyState x_{};
  PositionCommand command_{};
  TorqueCommand torque_{};
  Vec4 rotor_speeds_ = Vec4::Zero();
  bool has_command_ = false;
  Status status_ = Status::kOk;
  long k_ = 0, att_div_ = 1, rec_div_ = 1;
  Scalar dt_ = Scalar(0.001);
  Scalar desired_height_ = 0;
  Vec3 shape_centroid_ = Vec3::Zero();
  std::vector<double> t_, position_, velocity_, attitude_, body_rates_, target_position_, target_velocity_,
      rel_position_true_, rel_velocity_true_, height_error_, thrust_, torque_rec_, attitude_cmd_, rotor_speeds_rec_;
};

py::array_t<double> vec3_numpy(const Vec3& v) { return vec_to_numpy<3>(v); }

}  // namespace

void bind_flight(py::module_& m) {
  // --- set-point adapters -------------------------------------------------------------------
  m.def("quaternion_from_euler",
        [](const py::object& rpy) { return vec_to_numpy<4>(quaternion_from_euler(to_vec3(rpy, "rpy"))); },
        py::arg("rpy"),
        "Unit quaternion (w, x, y, z), Hamilton, of ZYX Euler angles (roll, pitch, yaw) in rad: "
        "R_IB = Rz(yaw) Ry(pitch) Rx(roll), FRD body to NED, with w >= 0.");
  m.def("euler_from_quaternion",
        [](const py::object& q) { return vec_to_numpy<3>(euler_from_quaternion(to_quaternion(q, "q_wxyz"))); },
        py::arg("q_wxyz"), "ZYX Euler angles (roll, pitch, yaw) (rad) of a quaternion (w, x, y, z), normalised first.");
  m.def("attitude_setpoint",
        [](const py::object& attitude_rad, double thrust_N, double nominal_mass_kg, double hover_throttle) {
          const ThrustMapping mapping = checked_mapping(nominal_mass_kg, hover_throttle);
          PositionCommand c;
          c.attitude_rad = to_vec3(attitude_rad, "attitude_rad");
          if (!std::isfinite(thrust_N) || thrust_N < 0) {
            throw py::value_error("thrust_N must be finite and >= 0, got " + format_value(thrust_N));
          }
          c.thrust_N = static_cast<Scalar>(thrust_N);
          AttitudeSetpoint sp;
          if (attitude_setpoint(mapping, c, sp) != Status::kOk) {
            throw py::value_error("attitude_setpoint: invalid input");  // unreachable: checked above
          }
          return py::make_tuple(vec_to_numpy<4>(sp.q_wxyz), static_cast<double>(sp.thrust));
        },
        py::arg("attitude_rad"), py::arg("thrust_N"), py::arg("nominal_mass_kg") = 2.1, py::arg("hover_throttle") = 0.5,
        "SET_ATTITUDE_TARGET fields of a position-loop command: (q_wxyz, thrust) with q the unit "
        "quaternion of attitude_rad = (phi_d, theta_d, psi_d) (FRD body in NED, w >= 0) and "
        "thrust = clamp(thrust_N / (nominal_mass_kg g) * hover_throttle, 0, 1).");
  m.def("thrust_from_normalized",
        [](double thrust, double nominal_mass_kg, double hover_throttle) {
          return static_cast<double>(
              thrust_from_normalized(checked_mapping(nominal_mass_kg, hover_throttle), require_finite(thrust, "thrust")));
        },
        py::arg("thrust"), py::arg("nominal_mass_kg") = 2.1, py::arg("hover_throttle") = 0.5,
        "The inverse mapping: thrust / hover_throttle * nominal_mass_kg * g (N).");

  py::class_<LandingTarget>(m, "LandingTarget", "The fields of a MAVLink LANDING_TARGET message.")
      .def_property_readonly("frame", [](const LandingTarget& l) { return static_cast<int>(l.frame); },
                             "MAV_FRAME of x, y, z: 1 MAV_FRAME_LOCAL_NED (PX4), 12 MAV_FRAME_BODY_FRD (ArduPilot)")
      .def_property_readonly("angle_x", [](const LandingTarget& l) { return static_cast<double>(l.angle_x_rad); },
                             "angular offset along the image x axis (rad)")
      .def_property_readonly("angle_y", [](const LandingTarget& l) { return static_cast<double>(l.angle_y_rad); },
                             "angular offset along the image y axis (rad)")
      .def_property_readonly("distance", [](const LandingTarget& l) { return static_cast<double>(l.distance_m); },
                             "distance from the camera to the target (m)")
      .def_property_readonly("position", [](const LandingTarget& l) { return vec3_numpy(l.position_m); },
                             "x, y, z in `frame` (m), valid when position_valid")
      .def_property_readonly("position_valid", [](const LandingTarget& l) { return l.position_valid; })
      .def_property_readonly("type", [](const LandingTarget& l) { return static_cast<int>(l.type); },
                             "LANDING_TARGET_TYPE (3: vision, other than a fiducial)")
      .def("__repr__", [](const LandingTarget& l) {
        return "LandingTarget(frame=" + std::to_string(l.frame) + ", position=" + format_row(l.position_m) +
               ", angle_x=" + format_value(l.angle_x_rad) + ", angle_y=" + format_value(l.angle_y_rad) +
               ", distance=" + format_value(l.distance_m) + ", position_valid=" + (l.position_valid ? "True" : "False") + ")";
      });
  m.def("landing_target",
        [](const py::object& rho_V, const py::object& rpy, const std::string& autopilot, const py::object& vehicle_position) {
          const Vec3 rho = to_vec3(rho_V, "rho_V");
          const Vec3 att = to_vec3(rpy, "rpy");
          if (!(rho.z() > 0)) throw py::value_error("rho_V[2] (the depth of the target) must be > 0, got " + format_value(rho.z()));
          LandingTarget lt;
          if (autopilot == "px4") {
            if (landing_target_px4(rho, att.z(), to_vec3(vehicle_position, "vehicle_position"), lt) != Status::kOk) {
              throw py::value_error("landing_target: invalid input");
            }
          } else if (autopilot == "ardupilot") {
            if (landing_target_ardupilot(rho, att, lt) != Status::kOk) {
              throw py::value_error("landing_target: the target is not below the camera at rpy = " + format_row(att));
            }
          } else {
            throw py::value_error("autopilot must be 'px4' or 'ardupilot', got '" + autopilot + "'");
          }
          return lt;
        },
        py::arg("rho_V"), py::arg("rpy"), py::arg("autopilot") = "px4", py::arg("vehicle_position") = vec3_numpy(Vec3::Zero()),
        "LANDING_TARGET fields from rho_V (target relative to the UAV in the virtual frame, m; "
        "SupervisedStep.rho_V) and the attitude at exposure. 'px4': MAV_FRAME_LOCAL_NED, "
        "position = vehicle_position + R_psi rho_V, position_valid. 'ardupilot': MAV_FRAME_BODY_FRD, "
        "angle_x, angle_y and distance of the body-frame line of sight, position_valid False.");

  // --- timestamps ---------------------------------------------------------------------------
  py::class_<FramePairing>(m, "FramePairing", "A camera frame paired with the IMU sample of its exposure.")
      .def_property_readonly("status", [](const FramePairing& p) { return timing_status_name(p.status); },
                             "'interpolated', 'nearest' (usable), or why not: 'no_samples', 'too_new', "
                             "'too_old', 'gap', 'out_of_order', 'invalid_argument'")
      .def_property_readonly("ok", &FramePairing::ok)
      .def_property_readonly("t", [](const FramePairing& p) { return p.ok() ? p.sample.t_s : kNaN; },
                             "time the attitude is for (s): the exposure, or the nearest sample's time")
      .def_property_readonly("rpy", [](const FramePairing& p) {
        return vec3_numpy(p.ok() ? p.sample.rpy : Vec3::Constant(std::numeric_limits<Scalar>::quiet_NaN()));
      }, "attitude at the exposure (rad); NaN unless ok")
      .def_property_readonly("body_rates", [](const FramePairing& p) {
        return vec3_numpy(p.ok() ? p.sample.omega_B : Vec3::Constant(std::numeric_limits<Scalar>::quiet_NaN()));
      }, "body rates at the exposure (rad/s); NaN unless ok")
      .def_property_readonly("offset", [](const FramePairing& p) { return p.ok() ? p.offset_s : kNaN; },
                             "sample time minus exposure (s); 0 when interpolated")
      .def_property_readonly("latency", [](const FramePairing& p) { return p.latency_s; },
                             "arrival minus exposure (s); NaN when no arrival time was given")
      .def("__repr__", [](const FramePairing& p) {
        return std::string("FramePairing(status='") + timing_status_name(p.status) + "', latency=" + format_value(p.latency_s) + ")";
      });

  py::class_<ImuBuffer>(m, "ImuBuffer",
                        "The last IMU (attitude + gyro) samples, to pair camera frames with their exposure time.")
      .def(py::init([](double max_gap_s, double max_offset_s, double max_latency_s) {
             TimingParams params{max_gap_s, max_offset_s, max_latency_s};
             const Check check = params.validate();
             if (!check.ok()) {
               throw py::value_error(std::string(check.field) + " must be " + check.requirement + ", got " +
                                     format_value(check.value));
             }
             return ImuBuffer(params);
           }),
           py::arg("max_gap_s") = 0.05, py::arg("max_offset_s") = 0.005, py::arg("max_latency_s") = 0.5)
      .def("push",
           [](ImuBuffer& b, double t, const py::object& rpy, const py::object& body_rates) {
             ImuSample s{t, to_vec3(rpy, "rpy"), to_vec3(body_rates, "body_rates")};
             if (!std::isfinite(t)) throw py::value_error("t must be finite, got " + format_value(t));
             return timing_status_name(b.push(s));
           },
           py::arg("t"), py::arg("rpy"), py::arg("body_rates"),
           "Store a sample (t in s on the vehicle clock): 'ok', or 'out_of_order' (ignored).")
      .def("pair", [](ImuBuffer& b, double exposure_t, const py::object& arrival_t) {
             return b.pair(exposure_t, arrival_t.is_none() ? kNaN : arrival_t.cast<double>());
           },
           py::arg("exposure_t"), py::arg("arrival_t") = py::none(),
           "The attitude and rates at a frame's exposure time (s); never raises: see FramePairing.status.")
      .def("peek", [](const ImuBuffer& b, double exposure_t, const py::object& arrival_t) {
             return b.peek(exposure_t, arrival_t.is_none() ? kNaN : arrival_t.cast<double>());
           },
           py::arg("exposure_t"), py::arg("arrival_t") = py::none(),
           "What pair() would return, without remembering the frame (decide whether to wait for the IMU).")
      .def("clear", &ImuBuffer::clear)
      .def("__len__", &ImuBuffer::size)
      .def_property_readonly_static("capacity", [](const py::object&) { return kImuBufferCapacity; })
      .def_property_readonly("newest_t", [](const ImuBuffer& b) { return b.size() ? b.at(b.size() - 1).t_s : kNaN; })
      .def_property_readonly("oldest_t", [](const ImuBuffer& b) { return b.size() ? b.at(0).t_s : kNaN; });

  // --- the supervised step ------------------------------------------------------------------
  py::class_<SupervisedStep>(m, "SupervisedStep", "What one supervised camera frame produced.")
      .def_property_readonly("status", [](const SupervisedStep& r) { return status_name(r.status); },
                             "'ok', or 'target_not_visible' while no valid altimeter reading has arrived")
      .def_property_readonly("has_command", [](const SupervisedStep& r) { return r.has_command; },
                             "a command to fly exists (thrust, attitude_cmd are valid)")
      .def_property_readonly("thrust", [](const SupervisedStep& r) { return static_cast<double>(r.command.thrust_N); },
                             "commanded u1 (N)")
      .def_property_readonly("attitude_cmd", [](const SupervisedStep& r) { return vec3_numpy(r.command.attitude_rad); },
                             "commanded (phi_d, theta_d, psi_d) (rad)")
      .def_property_readonly("limited", [](const SupervisedStep& r) { return r.command.limited; })
      .def_property_readonly("mode", [](const SupervisedStep& r) { return tracking_mode_name(r.mode); },
                             "'tracking', 'hold' (just lost) or 'search' (level and climb)")
      .def_property_readonly("target_lost", [](const SupervisedStep& r) { return r.report.logs_event && r.report.event == EventKind::kTargetLost; })
      .def_property_readonly("target_reacquired", [](const SupervisedStep& r) { return r.report.logs_event && r.report.event == EventKind::kTargetReacquired; })
      .def_property_readonly("target_acquired", [](const SupervisedStep& r) { return r.report.logs_event && r.report.event == EventKind::kTargetAcquired; })
      .def_property_readonly("features_used", [](const SupervisedStep& r) { return r.report.features_used; })
      .def_property_readonly("features_rejected", [](const SupervisedStep& r) { return r.report.features_rejected; })
      .def_property_readonly("height_rejected", [](const SupervisedStep& r) { return r.report.height_rejected; })
      .def_property_readonly("outer_status", [](const SupervisedStep& r) { return status_name(r.report.outer_status); })
      .def_property_readonly("estimates_valid", [](const SupervisedStep& r) { return r.estimates_valid; })
      .def_property_readonly("delta_xi", [](const SupervisedStep& r) { return vec3_numpy(r.delta_xi); },
                             "estimated error state, UAV minus desired point, NED (m); NaN unless tracking")
      .def_property_readonly("delta_v", [](const SupervisedStep& r) { return vec3_numpy(r.delta_v); },
                             "estimated relative velocity, NED (m/s); NaN unless tracking")
      .def_property_readonly("rho_V", [](const SupervisedStep& r) { return vec3_numpy(r.rho_V); },
                             "target centroid relative to the UAV in V, eq. (9) (m); NaN unless tracking")
      .def_property_readonly("desired_height_m", [](const SupervisedStep& r) { return r.desired_height_m; })
      .def_property_readonly("centroid_px", [](const SupervisedStep& r) { return vec_to_numpy<2>(r.centroid_px); })
      .def_property_readonly("radius_px", [](const SupervisedStep& r) { return r.radius_px; })
      .def_property_readonly("height_m", [](const SupervisedStep& r) { return r.height_m; },
                             "the height the supervisor flew on (accepted or predicted) (m)")
      .def("__repr__", [](const SupervisedStep& r) {
        return std::string("SupervisedStep(mode='") + tracking_mode_name(r.mode) + "', thrust=" +
               format_value(r.command.thrust_N) + ", attitude_cmd=" + format_row(r.command.attitude_rad) +
               ", features_used=" + std::to_string(r.report.features_used) + ")";
      });

  py::class_<SupervisedController>(m, "SupervisedController",
                                    "The supervised outer step (gates, outer loop, target-loss behaviour) with its state.")
      .def(py::init<const py::dict&>(), py::arg("config"))
      .def("step", &SupervisedController::step, py::arg("features_px"), py::arg("flow_px"), py::arg("rpy"),
           py::arg("body_rates"), py::arg("height"), py::arg("dt"),
           "One camera frame: features_px, flow_px (N, 2) (NaN rows are gated, not errors), rpy and "
           "body_rates (finite), the altimeter height (m; NaN is gated), the frame period dt (s).")
      .def("reset", &SupervisedController::reset, "Forget the state (as at construction).")
      .def_property_readonly("mode", [](const SupervisedController& c) { return tracking_mode_name(c.state().mode); })
      .def_property_readonly("ever_tracked", [](const SupervisedController& c) { return c.state().ever_tracked; })
      .def_property_readonly("time_lost_s", [](const SupervisedController& c) { return static_cast<double>(c.state().time_lost_s); });

  // --- the vehicle double ---------------------------------------------------------------------
  py::class_<VehicleDouble>(m, "VehicleDouble",
                            "Test double of a flight controller in offboard attitude mode: uavtrack's plant and "
                            "attitude loop, stepped in C++ between commands (not PX4).")
      .def(py::init<const py::dict&, double>(), py::arg("config"), py::arg("hover_throttle") = 0.5)
      .def("set_command", &VehicleDouble::set_command, py::arg("q_wxyz"), py::arg("thrust"),
           "Hold this attitude quaternion and normalised thrust (mapped back with the same hover throttle).")
      .def("hold", &VehicleDouble::hold, py::arg("yaw"), py::arg("damping_s") = 1.0,
           "The double's own hold: damp the velocity (time constant damping_s) at this yaw, true mass.")
      .def("advance", &VehicleDouble::advance, py::arg("steps"),
           "Run this many plant steps with the command held (GIL released); returns the status name.")
      .def("finish", &VehicleDouble::finish, "Record the final instant (no integration step).")
      .def_property_readonly("t", &VehicleDouble::time, "simulated time (s)")
      .def_property_readonly("step_index", &VehicleDouble::step_index)
      .def_property_readonly("status", [](const VehicleDouble& v) { return status_name(v.status()); })
      .def_property_readonly("position", [](const VehicleDouble& v) { return vec3_numpy(v.state().position_I); })
      .def_property_readonly("velocity", [](const VehicleDouble& v) { return vec3_numpy(v.state().velocity_I); })
      .def_property_readonly("rpy", [](const VehicleDouble& v) { return vec3_numpy(v.state().rpy); })
      .def_property_readonly("body_rates", [](const VehicleDouble& v) { return vec3_numpy(v.state().omega_B); })
      .def_property_readonly("thrust_N", [](const VehicleDouble& v) { return static_cast<double>(v.command().thrust_N); })
      .def_property_readonly("attitude_cmd", [](const VehicleDouble& v) { return vec3_numpy(v.command().attitude_rad); })
      .def("target", [](const VehicleDouble& v) {
             const auto [P, V] = v.target();
             return py::make_tuple(to_numpy(P), to_numpy(V));
           }, "(points (N, 3), velocities (N, 3)) of the target now, NED")
      .def("trajectory", &VehicleDouble::trajectory, "The recorded truth (dict of arrays, first axis time).");
}

}  // namespace uavtrack::bindings
