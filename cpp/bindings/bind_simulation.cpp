// Bindings of the closed loop: simulation, the step-by-step controller and the gain tools.
//
// Python describes a run as a flat dict whose keys are the fields of uavtrack.Scenario
// (see python/uavtrack/scenario.py). kFields maps each key onto the C++ parameter structs;
// errors name the Python key.
#include "common.hpp"
#include "scenario_config.hpp"

#include <pybind11/stl.h>

#include "uavtrack/batch.hpp"

#include <functional>
#include <memory>
#include <vector>

namespace uavtrack::bindings {
namespace {

struct Field {
  const char* key;    ///< Python name (Scenario field)
  const char* scope;  ///< Check::scope of the C++ field
  const char* name;   ///< Check::field of the C++ field
  std::function<void(SimulationParams&, const py::handle&)> set;
};

double as_double(const py::handle& v, const char* key) {
  const bool complex = py::module_::import("numpy").attr("iscomplexobj")(v).cast<bool>();
  if (py::isinstance<py::bool_>(v) || complex ||
      !(py::isinstance<py::float_>(v) || py::isinstance<py::int_>(v) || py::hasattr(v, "__float__"))) {
    throw py::type_error(std::string(key) + " must be a real number, got " +
                         std::string(py::str(py::type::handle_of(v).attr("__name__"))) + " " +
                         std::string(py::repr(v)));
  }
  const double x = PyFloat_AsDouble(v.ptr());
  if (PyErr_Occurred()) {
    const bool overflow = PyErr_ExceptionMatches(PyExc_OverflowError);
    PyErr_Clear();
    if (overflow) throw py::value_error(std::string(key) + " = " + std::string(py::repr(v)) + " does not fit a double");
    throw py::type_error(std::string(key) + " must be a real number, got " + std::string(py::repr(v)));
  }
  return x;
}

/// A non-negative integer that fits 64 bits.
std::uint64_t as_uint64(const py::handle& v, const std::string& key) {
  if (!py::isinstance<py::int_>(v) || py::isinstance<py::bool_>(v)) {
    throw py::type_error(key + " must be a non-negative integer, got " + std::string(py::repr(v)));
  }
  const unsigned long long x = PyLong_AsUnsignedLongLong(v.ptr());
  if (PyErr_Occurred()) {
    PyErr_Clear();
    throw py::value_error(key + " must be an integer in [0, 2**64 - 1], got " + std::string(py::repr(v)));
  }
  return static_cast<std::uint64_t>(x);
}

template <typename T>
T choose(const py::handle& v, const char* key, std::initializer_list<std::pair<const char*, T>> options) {
  std::string valid;
  if (py::isinstance<py::str>(v)) {
    const auto s = v.cast<std::string>();
    for (const auto& [name, value] : options) {
      if (s == name) return value;
    }
  }
  for (const auto& [name, value] : options) valid += (valid.empty() ? "'" : ", '") + std::string(name) + "'";
  throw py::value_error(std::string(key) + " must be one of " + valid + ", got " +
                        std::string(py::repr(v)));
}

#define UAVTRACK_SCALAR(KEY, SCOPE, NAME, MEMBER) \
  Field{KEY, SCOPE, NAME, [](SimulationParams& p, const py::handle& v) { p.MEMBER = static_cast<Scalar>(as_double(v, KEY)); }}
#define UAVTRACK_VEC3(KEY, SCOPE, NAME, MEMBER) \
  Field{KEY, SCOPE, NAME, [](SimulationParams& p, const py::handle& v) { p.MEMBER = to_vec3(v, KEY); }}
#define UAVTRACK_BOOL(KEY, SCOPE, NAME, MEMBER)                                             \
  Field{KEY, SCOPE, NAME, [](SimulationParams& p, const py::handle& v) {                   \
          if (!py::isinstance<py::bool_>(v)) throw py::type_error(std::string(KEY) + " must be a bool"); \
          p.MEMBER = v.cast<bool>();                                                        \
        }}

const std::vector<Field>& fields() {
  static const std::vector<Field> kFields = {
      UAVTRACK_SCALAR("duration_s", "", "duration_s", duration_s),
      UAVTRACK_SCALAR("plant_rate_hz", "", "plant_rate_hz", plant_rate_hz),
      UAVTRACK_SCALAR("attitude_rate_hz", "", "attitude_rate_hz", attitude_rate_hz),
      UAVTRACK_SCALAR("camera_rate_hz", "", "camera_rate_hz", camera_rate_hz),
      UAVTRACK_SCALAR("record_rate_hz", "", "record_rate_hz", record_rate_hz),
      UAVTRACK_VEC3("initial_position", "", "initial.position_I", initial.position_I),
      UAVTRACK_VEC3("initial_velocity", "", "initial.velocity_I", initial.velocity_I),
      UAVTRACK_VEC3("initial_attitude", "", "initial.rpy", initial.rpy),
      UAVTRACK_VEC3("initial_body_rates", "", "initial.omega_B", initial.omega_B),
      // vehicle (truth)
      UAVTRACK_SCALAR("mass_kg", "vehicle", "mass_kg", vehicle.mass_kg),
      UAVTRACK_VEC3("inertia_kgm2", "vehicle", "inertia_kgm2", vehicle.inertia_kgm2),
      // disturbance
      Field{"disturbance", "disturbance", "kind",
            [](SimulationParams& p, const py::handle& v) {
              p.disturbance.kind = choose<DisturbanceKind>(
                  v, "disturbance",
                  {{"none", DisturbanceKind::kNone}, {"paper", DisturbanceKind::kPaperSinusoid},
                   {"constant", DisturbanceKind::kConstant}});
            }},
      UAVTRACK_SCALAR("disturbance_force_scale", "disturbance", "force_scale", disturbance.force_scale),
      UAVTRACK_SCALAR("disturbance_torque_scale", "disturbance", "torque_scale", disturbance.torque_scale),
      UAVTRACK_VEC3("disturbance_force_N", "disturbance", "constant_force_N", disturbance.constant_force_N),
      UAVTRACK_VEC3("disturbance_torque_Nm", "disturbance", "constant_torque_Nm", disturbance.constant_torque_Nm),
      // actuator
      Field{"actuator", "actuator", "model",
            [](SimulationParams& p, const py::handle& v) {
              p.actuator.model = choose<ActuatorModel>(
                  v, "actuator", {{"ideal", ActuatorModel::kIdeal}, {"rotors", ActuatorModel::kRotors}});
            }},
      UAVTRACK_SCALAR("rotor_thrust_coeff", "actuator", "thrust_coeff", actuator.rotors.thrust_coeff),
      UAVTRACK_SCALAR("rotor_drag_coeff", "actuator", "drag_coeff", actuator.rotors.drag_coeff),
      UAVTRACK_SCALAR("rotor_arm_length_m", "actuator", "arm_length_m", actuator.rotors.arm_length_m),
      UAVTRACK_SCALAR("rotor_max_speed_rad_s", "actuator", "max_speed_rad_s", actuator.rotors.max_speed_rad_s),
      UAVTRACK_SCALAR("rotor_time_constant_s", "actuator", "time_constant_s", actuator.rotors.time_constant_s),
      // camera
      UAVTRACK_SCALAR("focal_px", "camera", "focal_px", controller.camera.focal_px),
      UAVTRACK_SCALAR("width_px", "camera", "width_px", controller.camera.width_px),
      UAVTRACK_SCALAR("height_px", "camera", "height_px", controller.camera.height_px),
      UAVTRACK_SCALAR("u0_px", "camera", "u0_px", controller.camera.u0_px),
      UAVTRACK_SCALAR("n0_px", "camera", "n0_px", controller.camera.n0_px),
      UAVTRACK_BOOL("enforce_fov", "camera", "enforce_fov", controller.camera.enforce_fov),
      // metrology and estimator
      UAVTRACK_SCALAR("r_opt_px", "metrology", "r_opt_px", controller.metrology.r_opt_px),
      UAVTRACK_SCALAR("sigma", "metrology", "sigma", controller.metrology.sigma),
      Field{"height_mode", "metrology", "height_mode",
            [](SimulationParams& p, const py::handle& v) {
              p.controller.metrology.height_mode = choose<HeightMode>(
                  v, "height_mode",
                  {{"circle", HeightMode::kObservationCircle}, {"constant", HeightMode::kConstantHeight}});
            }},
      UAVTRACK_SCALAR("height_setpoint_m", "metrology", "height_setpoint_m", controller.metrology.height_setpoint_m),
      UAVTRACK_SCALAR("collinearity_tol", "metrology", "collinearity_tol", controller.metrology.collinearity_tol),
      UAVTRACK_SCALAR("rank_tol", "estimator", "rank_tol", controller.estimator.rank_tol),
      // position loop
      UAVTRACK_SCALAR("k_P", "position", "k_P", controller.position.k_P),
      UAVTRACK_SCALAR("k_D", "position", "k_D", controller.position.k_D),
      UAVTRACK_SCALAR("epsilon", "position", "epsilon", controller.position.epsilon),
      UAVTRACK_SCALAR("k_eps", "position", "k_eps", controller.position.k_eps),
      UAVTRACK_VEC3("K_P", "position", "K_P", controller.position.K_P),
      UAVTRACK_VEC3("K_D", "position", "K_D", controller.position.K_D),
      UAVTRACK_VEC3("K_eps_N", "position", "K_eps_N", controller.position.K_eps_N),
      UAVTRACK_SCALAR("nominal_mass_kg", "position", "nominal_mass_kg", controller.position.nominal_mass_kg),
      UAVTRACK_SCALAR("yaw_setpoint_rad", "position", "yaw_setpoint_rad", controller.position.yaw_setpoint_rad),
      UAVTRACK_SCALAR("max_thrust_N", "position", "max_thrust_N", controller.position.max_thrust_N),
      UAVTRACK_SCALAR("max_tilt_rad", "position", "max_tilt_rad", controller.position.max_tilt_rad),
      UAVTRACK_SCALAR("min_vertical_N", "position", "min_vertical_N", controller.position.min_vertical_N),
      UAVTRACK_BOOL("robust_position", "position", "robust", controller.position.robust),
      Field{"switching", "position", "switching",
            [](SimulationParams& p, const py::handle& v) {
              const auto kind = choose<SwitchingFunction>(
                  v, "switching", {{"vector", SwitchingFunction::kVector}, {"axis", SwitchingFunction::kAxis}});
              p.controller.position.switching = kind;
              p.controller.attitude.switching = kind;
            }},
      // attitude loop
      UAVTRACK_SCALAR("k_P_att", "attitude", "k_P", controller.attitude.k_P),
      UAVTRACK_SCALAR("k_D_att", "attitude", "k_D", controller.attitude.k_D),
      UAVTRACK_SCALAR("epsilon_att", "attitude", "epsilon", controller.attitude.epsilon),
      UAVTRACK_SCALAR("k_eps_att", "attitude", "k_eps", controller.attitude.k_eps),
      UAVTRACK_VEC3("K_P_att", "attitude", "K_P", controller.attitude.K_P),
      UAVTRACK_VEC3("K_D_att", "attitude", "K_D", controller.attitude.K_D),
      UAVTRACK_VEC3("K_eps_att_Nm", "attitude", "K_eps_Nm", controller.attitude.K_eps_Nm),
      UAVTRACK_VEC3("nominal_inertia_kgm2", "attitude", "nominal_inertia_kgm2", controller.attitude.nominal_inertia_kgm2),
      UAVTRACK_SCALAR("max_torque_Nm", "attitude", "max_torque_Nm", controller.attitude.max_torque_Nm),
      UAVTRACK_BOOL("robust_attitude", "attitude", "robust", controller.attitude.robust),
      // target
      Field{"target_points", "target", "points_m",
            [](SimulationParams& p, const py::handle& v) { p.target.points_m = to_points<Points3>(v, "target_points"); }},
      Field{"target_path", "target", "path",
            [](SimulationParams& p, const py::handle& v) {
              p.target.path = choose<TargetPath>(
                  v, "target_path",
                  {{"static", TargetPath::kStatic}, {"circle", TargetPath::kCircle}, {"s", TargetPath::kSPath},
                   {"line", TargetPath::kLineTurn}, {"constant", TargetPath::kConstantVelocity},
                   {"escape", TargetPath::kEscape}});
            }},
      UAVTRACK_SCALAR("target_speed_mps", "target", "speed_mps", target.speed_mps),
      UAVTRACK_SCALAR("target_radius_m", "target", "radius_m", target.radius_m),
      UAVTRACK_SCALAR("target_amplitude_m", "target", "amplitude_m", target.amplitude_m),
      UAVTRACK_SCALAR("target_angular_rate_rad_s", "target", "angular_rate_rad_s", target.angular_rate_rad_s),
      UAVTRACK_SCALAR("target_turn_time_s", "target", "turn_time_s", target.turn_time_s),
      UAVTRACK_VEC3("target_velocity_mps", "target", "velocity_mps", target.velocity_mps),
      UAVTRACK_SCALAR("escape_start_s", "target", "escape_start_s", target.escape_start_s),
      UAVTRACK_SCALAR("escape_accel_mps2", "target", "escape_accel_mps2", target.escape_accel_mps2),
      UAVTRACK_SCALAR("escape_time_s", "target", "escape_time_s", target.escape_time_s),
      UAVTRACK_SCALAR("escape_heading_rad", "target", "escape_heading_rad", target.escape_heading_rad),
      // supervisor: gates and target-loss behaviour
      UAVTRACK_SCALAR("loss_hold_time_s", "supervisor", "hold_time_s", supervisor.hold_time_s),
      UAVTRACK_SCALAR("loss_climb_rate_mps", "supervisor", "climb_rate_mps", supervisor.climb_rate_mps),
      UAVTRACK_SCALAR("loss_max_height_m", "supervisor", "max_height_m", supervisor.max_height_m),
      UAVTRACK_SCALAR("loss_climb_gain", "supervisor", "climb_gain", supervisor.climb_gain),
      UAVTRACK_SCALAR("loss_climb_gain_i", "supervisor", "climb_gain_i", supervisor.climb_gain_i),
      UAVTRACK_SCALAR("gate_margin_px", "supervisor", "gate_margin_px", supervisor.gate_margin_px),
      UAVTRACK_SCALAR("gate_max_flow_px_s", "supervisor", "max_flow_px_s", supervisor.max_flow_px_s),
      UAVTRACK_SCALAR("gate_max_feature_jump_px", "supervisor", "max_feature_jump_px", supervisor.max_feature_jump_px),
      UAVTRACK_SCALAR("gate_max_height_rate_mps", "supervisor", "max_height_rate_mps", supervisor.max_height_rate_mps),
      UAVTRACK_SCALAR("climb_rate_filter_s", "supervisor", "rate_filter_s", supervisor.rate_filter_s),
      UAVTRACK_SCALAR("reacquire_margin_px", "supervisor", "reacquire_margin_px", supervisor.reacquire_margin_px),
      UAVTRACK_BOOL("reacquire_all_features", "supervisor", "reacquire_all_features", supervisor.reacquire_all_features),
      // faults
      UAVTRACK_SCALAR("frame_drop_probability", "faults", "frame_drop_probability", faults.frame_drop_probability),
      UAVTRACK_SCALAR("camera_latency_s", "faults", "camera_latency_s", faults.camera_latency_s),
      UAVTRACK_SCALAR("feature_nan_probability", "faults", "feature_nan_probability", faults.feature_nan_probability),
      UAVTRACK_SCALAR("feature_outlier_probability", "faults", "feature_outlier_probability",
                      faults.feature_outlier_probability),
      UAVTRACK_SCALAR("feature_outlier_px", "faults", "feature_outlier_px", faults.feature_outlier_px),
      UAVTRACK_SCALAR("altimeter_spike_probability", "faults", "altimeter_spike_probability",
                      faults.altimeter_spike_probability),
      UAVTRACK_SCALAR("altimeter_spike_m", "faults", "altimeter_spike_m", faults.altimeter_spike_m),
      UAVTRACK_SCALAR("altimeter_dropout_probability", "faults", "altimeter_dropout_probability",
                      faults.altimeter_dropout_probability),
      UAVTRACK_VEC3("gyro_bias_rad_s", "faults", "gyro_bias_rad_s", faults.gyro_bias_rad_s),
      // noise
      UAVTRACK_SCALAR("pixel_std_px", "noise", "pixel_std_px", noise.pixel_std_px),
      UAVTRACK_SCALAR("flow_std_px_s", "noise", "flow_std_px_s", noise.flow_std_px_s),
      UAVTRACK_SCALAR("gyro_std_rad_s", "noise", "gyro_std_rad_s", noise.gyro_std_rad_s),
      UAVTRACK_SCALAR("attitude_std_rad", "noise", "attitude_std_rad", noise.attitude_std_rad),
      UAVTRACK_SCALAR("altimeter_std_m", "noise", "altimeter_std_m", noise.altimeter_std_m),
      Field{"seed", "noise", "seed",
            [](SimulationParams& p, const py::handle& v) { p.noise.seed = as_uint64(v, "seed"); }},
  };
  return kFields;
}

#undef UAVTRACK_SCALAR
#undef UAVTRACK_VEC3
#undef UAVTRACK_BOOL

}  // namespace

/// SimulationParams from a flat config dict; unknown keys and invalid values raise.
SimulationParams params_from(const py::dict& config) {
  SimulationParams p;
  for (const auto& [key_obj, value] : config) {
    const std::string key = py::str(key_obj);
    const Field* field = nullptr;
    for (const Field& f : fields()) {
      if (key == f.key) field = &f;
    }
    if (field == nullptr) throw py::value_error("unknown scenario field '" + key + "'");
    try {
      field->set(p, value);
    } catch (const py::cast_error&) {
      throw py::type_error(key + " has a value of an unsupported type: " + std::string(py::repr(value)));
    }
  }
  const Check check = p.validate();
  if (!check.ok()) {
    // Map the C++ (scope, field) back to the Python key; keep an index suffix such as "[1]".
    const std::string field(check.field);
    const std::size_t bracket = field.find('[');
    const std::string base = field.substr(0, bracket);
    const std::string index = bracket == std::string::npos ? "" : field.substr(bracket);
    std::string key = std::string(check.scope) + (check.scope[0] ? "." : "") + field;
    for (const Field& f : fields()) {
      if (std::string(f.scope) == check.scope && base == f.name) key = std::string(f.key) + index;
    }
    throw py::value_error(key + " must be " + check.requirement + ", got " + format_value(check.value));
  }
  return p;
}

namespace {

/// A NumPy array that owns (moves in) a std::vector.
template <typename T>
py::array_t<T> adopt(std::vector<T>&& data, std::vector<py::ssize_t> shape) {
  auto* owned = new std::vector<T>(std::move(data));
  py::capsule free_when_done(owned, [](void* ptr) { delete static_cast<std::vector<T>*>(ptr); });
  return py::array_t<T>(shape, owned->data(), free_when_done);
}

py::dict trajectory_to_python(Trajectory&& tr) {
  const auto T = static_cast<py::ssize_t>(tr.samples);
  const auto N = static_cast<py::ssize_t>(tr.feature_count);
  py::dict d;
  d["t"] = adopt(std::move(tr.t), {T});
  d["position"] = adopt(std::move(tr.position), {T, 3});
  d["velocity"] = adopt(std::move(tr.velocity), {T, 3});
  d["attitude"] = adopt(std::move(tr.attitude), {T, 3});
  d["body_rates"] = adopt(std::move(tr.body_rates), {T, 3});
  d["target_position"] = adopt(std::move(tr.target_position), {T, 3});
  d["target_velocity"] = adopt(std::move(tr.target_velocity), {T, 3});
  d["features_px"] = adopt(std::move(tr.features_px), {T, N, 2});
  d["virtual_features_px"] = adopt(std::move(tr.virtual_features_px), {T, N, 2});
  d["centroid_px"] = adopt(std::move(tr.centroid_px), {T, 2});
  d["radius_px"] = adopt(std::move(tr.radius_px), {T});
  d["rel_position_est"] = adopt(std::move(tr.rel_position_est), {T, 3});
  d["rel_position_true"] = adopt(std::move(tr.rel_position_true), {T, 3});
  d["rel_velocity_est"] = adopt(std::move(tr.rel_velocity_est), {T, 3});
  d["rel_velocity_true"] = adopt(std::move(tr.rel_velocity_true), {T, 3});
  d["height_error"] = adopt(std::move(tr.height_error), {T});
  d["thrust"] = adopt(std::move(tr.thrust), {T});
  d["torque"] = adopt(std::move(tr.torque), {T, 3});
  d["attitude_cmd"] = adopt(std::move(tr.attitude_cmd), {T, 3});
  d["rotor_speeds"] = adopt(std::move(tr.rotor_speeds), {T, 4});
  d["switching_outer"] = adopt(std::move(tr.switching_outer), {T}).attr("astype")("bool");
  d["switching_inner"] = adopt(std::move(tr.switching_inner), {T}).attr("astype")("bool");
  d["tracking_mode"] = adopt(std::move(tr.tracking_mode), {T});
  d["features_rejected"] = adopt(std::move(tr.features_rejected), {T});
  d["height_rejected"] = adopt(std::move(tr.height_rejected), {T}).attr("astype")("bool");
  d["frame_dropped"] = adopt(std::move(tr.frame_dropped), {T}).attr("astype")("bool");
  py::list events;
  for (const Event& e : tr.events) {
    py::dict ev;
    ev["t"] = e.t_s;
    ev["kind"] = event_kind_name(e.kind);
    events.append(ev);
  }
  d["events"] = events;
  d["desired_height"] = tr.desired_height_m;
  d["status"] = status_name(tr.status);
  d["message"] = tr.status == Status::kOk
                     ? std::string("ok")
                     : std::string(status_message(tr.status)) + " at t = " + format_value(tr.end_time_s) + " s";
  d["end_time"] = tr.end_time_s;
  return d;
}

py::dict command_to_python(const PositionCommand& c) {
  py::dict d;
  d["thrust"] = static_cast<double>(c.thrust_N);
  d["attitude_cmd"] = vec_to_numpy<3>(c.attitude_rad);
  d["force"] = vec_to_numpy<3>(c.force_I_N);
  d["s"] = vec_to_numpy<3>(c.s);
  d["inside_boundary"] = c.inside_boundary;
  d["limited"] = c.limited;
  return d;
}

PositionCommand command_from_python(const py::dict& d) {
  PositionCommand c;
  c.thrust_N = static_cast<Scalar>(as_double(d["thrust"], "command['thrust']"));
  c.attitude_rad = to_vec3(d["attitude_cmd"], "command['attitude_cmd']");
  return c;
}

/// The step-by-step controller for Python tests and prototyping.
class PyController {
 public:
  explicit PyController(const py::dict& config) : params_(params_from(config).controller) {}

  py::dict outer_step(const py::object& features_px, const py::object& flow_px, const py::object& rpy,
                      const py::object& body_rates, double height) const {
    VisionInput in;
    in.features_px = to_points<Points2>(features_px, "features_px");
    in.flow_px = to_points<Points2>(flow_px, "flow_px");
    if (in.flow_px.rows() != in.features_px.rows()) {
      throw py::value_error("flow_px must have as many rows as features_px (" +
                            std::to_string(in.features_px.rows()) + "), got " + std::to_string(in.flow_px.rows()));
    }
    in.rpy = to_vec3(rpy, "rpy");
    in.omega_B = to_vec3(body_rates, "body_rates");
    in.height_m = require_positive(height, "height");
    OuterLoopResult out;
    const Status status = outer_loop_step(params_, in, out);
    if (status == Status::kNonFinite) {
      throw py::value_error("outer loop: the command would not be finite (inputs too large or not finite)");
    }
    if (status != Status::kOk) {
      throw py::value_error(std::string("outer loop: ") + status_message(status) + " (features_px with " +
                            std::to_string(in.features_px.rows()) + " rows)");
    }
    py::dict d = command_to_python(out.command);
    d["delta_xi"] = vec_to_numpy<3>(out.metrology.delta_xi_I);
    d["delta_v"] = vec_to_numpy<3>(out.velocity.delta_v_I);
    d["desired_height_m"] = static_cast<double>(out.metrology.desired_height_m);
    return d;
  }

  py::dict position_step(const py::object& delta_xi, const py::object& delta_v) const {
    PositionCommand out;
    if (position_loop(params_.position, to_vec3(delta_xi, "delta_xi"), to_vec3(delta_v, "delta_v"), out) !=
        Status::kOk) {
      throw py::value_error("position loop: the command would not be finite (delta_xi or delta_v too large)");
    }
    return command_to_python(out);
  }

  py::dict attitude_step_py(const py::object& rpy, const py::object& body_rates, const py::object& rpy_cmd) const {
    TorqueCommand out;
    if (attitude_loop(params_.attitude, to_vec3(rpy, "rpy"), to_vec3(body_rates, "body_rates"),
                      to_vec3(rpy_cmd, "rpy_cmd"), out) != Status::kOk) {
      throw py::value_error("attitude loop: the torque would not be finite (body_rates or angles too large)");
    }
    py::dict d;
    d["torque"] = vec_to_numpy<3>(out.torque_Nm);
    d["s"] = vec_to_numpy<3>(out.s);
    d["inside_boundary"] = out.inside_boundary;
    return d;
  }

 private:
  ControllerParams params_;
};

}  // namespace

void bind_simulation(py::module_& m) {
  m.def("scenario_fields", [] {
    std::vector<std::string> keys;
    for (const Field& f : fields()) keys.emplace_back(f.key);
    return keys;
  }, "Names of the config keys simulate() accepts.");

  m.def("validate_config", [](const py::dict& config) { params_from(config); }, py::arg("config"),
        "Raise ValueError/TypeError naming the first bad field of a scenario config.");

  m.def("simulate",
        [](const py::dict& config, std::uint64_t stream) {
          SimulationParams p = params_from(config);
          p.stream = stream;
          Trajectory tr;
          {
            py::gil_scoped_release release;
            simulate(p, tr);
          }
          return trajectory_to_python(std::move(tr));
        },
        py::arg("config"), py::arg("stream") = 0,
        "Run one closed-loop simulation entirely in C++ (the GIL is released while it runs). "
        "Returns a dict of NumPy arrays, first axis time.");

  m.def("simulate_batch",
        [](const py::list& configs, int threads, const py::object& streams) {
          if (!streams.is_none() && py::len(streams) != configs.size()) {
            throw py::value_error("streams must have one entry per config (" + std::to_string(configs.size()) +
                                  "), got " + std::to_string(py::len(streams)));
          }
          std::vector<SimulationParams> runs;
          runs.reserve(configs.size());
          for (std::size_t i = 0; i < configs.size(); ++i) {
            const std::string where = "configs[" + std::to_string(i) + "]: ";
            try {
              runs.push_back(params_from(configs[i].cast<py::dict>()));
            } catch (const py::type_error& e) {
              throw py::type_error(where + e.what());
            } catch (const py::value_error& e) {
              throw py::value_error(where + e.what());
            } catch (const py::cast_error&) {
              throw py::type_error(where + "must be a dict (Scenario.to_config())");
            }
            runs.back().stream = streams.is_none()
                                     ? static_cast<std::uint64_t>(i)
                                     : as_uint64(py::list(streams)[i], "streams[" + std::to_string(i) + "]");
          }
          std::vector<Trajectory> out;
          {
            py::gil_scoped_release release;
            simulate_batch(runs, out, threads);
          }
          py::list results;
          for (Trajectory& tr : out) results.append(trajectory_to_python(std::move(tr)));
          return results;
        },
        py::arg("configs"), py::arg("threads") = 0, py::arg("streams") = py::none(),
        "Run independent simulations on `threads` C++ threads (0: all cores) with the GIL "
        "released. Run i draws its noise from (seed, streams[i]) (default: i), so results do "
        "not depend on the thread count.");
  m.def("hardware_threads", &hardware_threads, "Number of hardware threads.");

  py::class_<PyController>(m, "Controller", "The step-by-step controller (outer and attitude loops).")
      .def(py::init<const py::dict&>(), py::arg("config"))
      .def("outer_step", &PyController::outer_step, py::arg("features_px"), py::arg("flow_px"),
           py::arg("rpy"), py::arg("body_rates"), py::arg("height"),
           "Metrology, velocity estimation and the position loop for one camera frame.")
      .def("position_step", &PyController::position_step, py::arg("delta_xi"), py::arg("delta_v"),
           "The position loop (20)-(23), (43) on a given error state.")
      .def("attitude_step", &PyController::attitude_step_py, py::arg("rpy"), py::arg("body_rates"),
           py::arg("rpy_cmd"), "The attitude loop (44)-(45).");

  m.def("gains_from_convergence_rate",
        [](double alpha) {
          const ConvergenceGains g = gains_from_convergence_rate(require_positive(alpha, "alpha"));
          if (!std::isfinite(g.k_L)) throw py::value_error("alpha = " + format_value(alpha) + " is too large (k_L = 4 alpha^3 overflows)");
          py::dict d;
          d["k_P"] = static_cast<double>(g.k_P);
          d["k_D"] = static_cast<double>(g.k_D);
          d["k_L"] = static_cast<double>(g.k_L);
          return d;
        },
        py::arg("alpha"), "k_P = 2 alpha^2, k_D = 2 alpha, k_L = 4 alpha^3 (eqs. 28, 32).");

  m.def("lyapunov_value",
        [](double alpha, const py::object& delta_xi, const py::object& delta_v) {
          const auto as_rows = [](const py::object& obj, const char* name) {
            Array a = as_array(obj, name);
            if (a.ndim() == 1) a = Array(a.attr("reshape")(1, -1));
            if (a.ndim() != 2 || a.shape(1) != 3) {
              throw py::value_error(std::string(name) + " must have shape (3,) or (T, 3), got " + shape_string(a));
            }
            return a;
          };
          const ConvergenceGains g = gains_from_convergence_rate(require_positive(alpha, "alpha"));
          if (!std::isfinite(g.k_L)) throw py::value_error("alpha = " + format_value(alpha) + " is too large (k_L = 4 alpha^3 overflows)");
          const Array xi = as_rows(delta_xi, "delta_xi"), v = as_rows(delta_v, "delta_v");
          for (const auto& [arr, name] : {std::pair<const Array&, const char*>{xi, "delta_xi"}, {v, "delta_v"}}) {
            const auto view = arr.unchecked<2>();
            for (py::ssize_t i = 0; i < arr.shape(0); ++i)
              for (py::ssize_t c = 0; c < 3; ++c)
                if (!std::isfinite(view(i, c))) throw py::value_error(std::string(name) + "[" + std::to_string(i) + "] is not finite");
          }
          if (xi.shape(0) != v.shape(0)) throw py::value_error("delta_xi and delta_v must have the same length");
          py::array_t<double> out(xi.shape(0));
          const auto X = xi.unchecked<2>(), V = v.unchecked<2>();
          for (py::ssize_t i = 0; i < xi.shape(0); ++i) {
            out.mutable_at(i) = static_cast<double>(lyapunov_value(
                g, Vec3(X(i, 0), X(i, 1), X(i, 2)), Vec3(V(i, 0), V(i, 1), V(i, 2))));
            if (!std::isfinite(out.at(i))) throw py::value_error("V overflows at row " + std::to_string(i) + ": the errors or alpha are too large");
          }
          return out;
        },
        py::arg("alpha"), py::arg("delta_xi"), py::arg("delta_v"),
        "V = 1/2 e^T A e of eq. (30) for the gains of rate alpha, per row of (T, 3) errors.");

  m.def("check_gains",
        [](const py::dict& config, const py::dict& bounds_in) {
          const SimulationParams p = params_from(config);
          UncertaintyBounds b;
          b.mass_error_kg = std::abs(p.vehicle.mass_kg - p.controller.position.nominal_mass_kg);
          b.true_inertia_kgm2 = p.vehicle.inertia_kgm2;
          disturbance_bounds(p.disturbance, b.max_force_N, b.max_torque_Nm);
          for (const auto& [key_obj, value] : bounds_in) {
            const std::string key = py::str(key_obj);
            const double x = as_double(value, key.c_str());
            if (!std::isfinite(x) || x < 0) throw py::value_error(key + " must be finite and >= 0, got " + format_value(x));
            if (key == "mass_error_kg") b.mass_error_kg = static_cast<Scalar>(x);
            else if (key == "max_force_N") b.max_force_N = static_cast<Scalar>(x);
            else if (key == "max_torque_Nm") b.max_torque_Nm = static_cast<Scalar>(x);
            else if (key == "max_target_accel_mps2") b.max_target_accel_mps2 = static_cast<Scalar>(x);
            else if (key == "max_position_error_m") b.max_position_error_m = static_cast<Scalar>(x);
            else if (key == "max_velocity_error_mps") b.max_velocity_error_mps = static_cast<Scalar>(x);
            else if (key == "max_attitude_error_rad") b.max_attitude_error_rad = static_cast<Scalar>(x);
            else if (key == "max_rate_rad_s") b.max_rate_rad_s = static_cast<Scalar>(x);
            else throw py::value_error("unknown uncertainty bound '" + key + "'");
          }
          const GainCheckReport r = check_gains(p.controller.position, p.controller.attitude, b);
          py::list rows;
          for (const GainCondition& c : r.conditions) {
            py::dict row;
            row["equation"] = c.equation;
            row["description"] = c.description;
            row["lhs"] = c.lhs;
            row["rhs"] = c.rhs;
            row["satisfied"] = c.satisfied;
            rows.append(row);
          }
          py::dict used;
          used["mass_error_kg"] = static_cast<double>(b.mass_error_kg);
          used["max_force_N"] = static_cast<double>(b.max_force_N);
          used["max_torque_Nm"] = static_cast<double>(b.max_torque_Nm);
          used["max_target_accel_mps2"] = static_cast<double>(b.max_target_accel_mps2);
          py::dict d;
          d["conditions"] = rows;
          d["all_satisfied"] = r.all_satisfied;
          d["bounds"] = used;
          return d;
        },
        py::arg("config"), py::arg("bounds") = py::dict(),
        "Check conditions (26)-(27), (48)-(49) for a scenario's gains. Mass error and disturbance "
        "bounds default to the scenario's own; override any bound by name.");
}

}  // namespace uavtrack::bindings
