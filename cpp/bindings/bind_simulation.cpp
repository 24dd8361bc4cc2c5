// Bindings of the closed loop: whole-run simulation, the steppable Simulator, the
// step-by-step controller and the gain tools. Configs and outputs are converted by
// scenario_config.hpp from the core's registries.
#include <pybind11/stl.h>

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <vector>

#include "scenario_config.hpp"
#include "uavtrack/batch.hpp"
#include "uavtrack/simulator.hpp"

namespace uavtrack::bindings {
namespace {

/// Runs `work` on a thread of its own with the GIL released, checking for Ctrl-C (Python
/// signals) every 20 ms; on a signal it sets `cancel`, waits for the work to stop (the runs
/// check the flag every plant step) and raises the signal's exception (KeyboardInterrupt).
template <typename Work>
void run_interruptible(std::atomic<bool>& cancel, Work&& work) {
  std::mutex m;
  std::condition_variable cv;
  bool done = false;
  std::exception_ptr error;
  std::thread runner([&] {
    try {
      work();
    } catch (...) {
      error = std::current_exception();
    }
    const std::lock_guard<std::mutex> lock(m);
    done = true;
    cv.notify_all();
  });
  bool interrupted = false;
  while (true) {
    {
      py::gil_scoped_release release;
      std::unique_lock<std::mutex> lock(m);
      if (cv.wait_for(lock, std::chrono::milliseconds(20), [&] { return done; })) break;
    }
    if (PyErr_CheckSignals() != 0) {
      interrupted = true;
      cancel.store(true);
      break;
    }
  }
  {
    py::gil_scoped_release release;
    runner.join();
  }
  if (interrupted) throw py::error_already_set();
  if (error) std::rethrow_exception(error);
}

/// A frame handed in from Python: N x 2 features and flow with NaN rows allowed (not seen).
Points2 rows_from(const py::handle& obj, const char* name, int n) {
  const Array arr = as_array(obj, name);
  if (arr.ndim() != 2 || arr.shape(1) != 2 || arr.shape(0) != n) {
    throw py::value_error(std::string(name) + " must have shape (" + std::to_string(n) + ", 2) (one row per target "
                          "feature, NaN where not seen), got " + shape_string(arr));
  }
  Points2 out(n, 2);
  const auto view = arr.unchecked<2>();
  for (int k = 0; k < n; ++k) {
    for (int c = 0; c < 2; ++c) {
      out(k, c) = static_cast<Scalar>(view(k, c));
      if (std::isinf(view(k, c))) {
        throw py::value_error(std::string(name) + "[" + std::to_string(k) + "] is infinite (use NaN for a feature not seen)");
      }
    }
  }
  return out;
}

py::dict frame_to_python(const VisionInput& f) {
  py::dict d;
  d["features_px"] = to_numpy(f.features_px);
  d["flow_px"] = to_numpy(f.flow_px);
  d["rpy"] = vec_to_numpy<3>(f.rpy);
  d["body_rates"] = vec_to_numpy<3>(f.omega_B);
  d["height"] = static_cast<double>(f.height_m);
  d["ground_px"] = to_numpy(f.ground_px);
  d["ground_flow_px"] = to_numpy(f.ground_flow_px);
  return d;
}

/// The steppable simulation for Python: advance to each camera instant, read the truth, hand
/// in a frame (or the built-in sensor model's), go on. Calls hold the GIL (they are short).
class PySimulator {
 public:
  PySimulator(const py::dict& config, const py::handle& stream, const py::object& outputs)
      : params_(with_stream(params_from(config), stream)), sim_(std::make_unique<Simulator>(params_, outputs_from(outputs))) {}

  bool advance() {
    require_running("advance");
    if (sim_->awaiting_frame()) {  // calling advance() again would return at once: a loop that never submits would spin
      throw py::value_error("advance(): the frame at t = " + format_value(time()) +
                            " s is still awaited; hand it in with submit(), submit_sensor_frame() or skip_frame()");
    }
    sim_->advance();
    return sim_->awaiting_frame();
  }
  py::dict sensor_frame() const {
    require_frame("sensor_frame");
    return frame_to_python(sim_->sensor_frame());
  }
  void submit_sensor_frame() {
    require_frame("submit_sensor_frame");
    sim_->submit_sensor_frame();
  }
  void submit(const py::object& features_px, const py::object& flow_px, const py::object& rpy,
              const py::object& body_rates, double height, const py::object& ground_px,
              const py::object& ground_flow_px) {
    require_frame("submit");
    const int n = static_cast<int>(params_.target.points_m.rows());
    VisionInput f;
    f.features_px = rows_from(features_px, "features_px", n);
    f.flow_px = rows_from(flow_px, "flow_px", n);
    f.rpy = to_vec3(rpy, "rpy");
    f.omega_B = to_vec3(body_rates, "body_rates");
    if (std::isinf(height)) throw py::value_error("height must be finite or NaN (no reading), got " + format_value(height));
    f.height_m = static_cast<Scalar>(height);
    if (ground_px.is_none() != ground_flow_px.is_none()) {
      throw py::value_error("ground_px and ground_flow_px go together (both or neither)");
    }
    if (!ground_px.is_none()) {
      const Array g = as_array(ground_px, "ground_px");
      const int m = g.ndim() == 2 ? static_cast<int>(g.shape(0)) : 0;
      if (m > kMaxFeatures) {
        throw py::value_error("ground_px has " + std::to_string(m) + " rows; at most " + std::to_string(kMaxFeatures));
      }
      f.ground_px = rows_from(ground_px, "ground_px", m);
      f.ground_flow_px = rows_from(ground_flow_px, "ground_flow_px", m);
    }
    sim_->submit_frame(f);
  }
  void skip_frame() {
    require_frame("skip_frame");
    sim_->skip_frame();
  }
  py::dict state() const {
    const RigidBodyState& x = sim_->state();
    py::dict d;
    d["position"] = vec_to_numpy<3>(x.position_I);
    d["velocity"] = vec_to_numpy<3>(x.velocity_I);
    d["attitude"] = vec_to_numpy<3>(x.rpy);
    d["body_rates"] = vec_to_numpy<3>(x.omega_B);
    return d;
  }
  py::dict target() const {
    py::dict d;
    d["offset"] = vec_to_numpy<3>(sim_->target_offset());
    d["velocity"] = vec_to_numpy<3>(sim_->target_velocity());
    return d;
  }
  double time() const { return sim_->time_s(); }
  bool finished() const { return sim_->finished(); }
  std::string status() const { return status_name(sim_->status()); }
  std::string mode() const { return tracking_mode_name(sim_->supervisor().mode); }
  py::dict result() {
    if (!sim_->finished()) throw py::value_error("result(): the run is not finished (advance() until it returns False)");
    if (taken_) throw py::value_error("result(): the result was already taken");
    taken_ = true;
    return trajectory_to_python(sim_->take_trajectory());
  }

 private:
  static SimulationParams with_stream(SimulationParams p, const py::handle& stream) {
    p.stream = stream_from(stream, "stream");
    return p;
  }
  void require_running(const char* what) const {
    if (sim_->finished()) throw py::value_error(std::string(what) + "(): the run has finished (status " + status() + ")");
  }
  void require_frame(const char* what) const {
    if (!sim_->awaiting_frame()) {
      throw py::value_error(std::string(what) + "(): no camera frame is awaited at t = " + format_value(time()) +
                            " s (call advance() first)");
    }
  }

  SimulationParams params_;
  std::unique_ptr<Simulator> sim_;
  bool taken_ = false;
};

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
  c.thrust_N = static_cast<Scalar>(real_from(d["thrust"], "command['thrust']"));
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
      raise_status(status, "outer loop: the command would not be finite (inputs too large or not finite)");
    }
    if (status != Status::kOk) {
      raise_status(status, std::string("outer loop: ") + status_message(status) + " (features_px with " +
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
      raise_status(Status::kNonFinite, "position loop: the command would not be finite (delta_xi or delta_v too large)");
    }
    return command_to_python(out);
  }

  py::dict attitude_step_py(const py::object& rpy, const py::object& body_rates, const py::object& rpy_cmd) const {
    TorqueCommand out;
    if (attitude_loop(params_.attitude, to_vec3(rpy, "rpy"), to_vec3(body_rates, "body_rates"),
                      to_vec3(rpy_cmd, "rpy_cmd"), out) != Status::kOk) {
      raise_status(Status::kNonFinite, "attitude loop: the torque would not be finite (body_rates or angles too large)");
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
  bind_scenario(m);

  m.def("simulate",
        [](const py::dict& config, const py::handle& stream, const py::object& outputs) {
          SimulationParams p = params_from(config);
          p.stream = stream_from(stream, "stream");
          const OutputSet set = outputs_from(outputs);
          Trajectory tr;
          std::atomic<bool> cancel{false};
          run_interruptible(cancel, [&] { simulate(p, tr, set, &cancel); });
          return trajectory_to_python(std::move(tr));
        },
        py::arg("config"), py::arg("stream") = 0, py::arg("outputs") = py::none(),
        "Run one closed-loop simulation entirely in C++ (the GIL is released while it runs; Ctrl-C "
        "stops it within about 20 ms). Returns a dict of NumPy arrays, first axis time.");

  m.def("simulate_batch",
        [](const py::list& configs, const py::handle& threads_obj, const py::object& streams, const py::object& outputs) {
          if (!py::isinstance<py::int_>(threads_obj) || py::isinstance<py::bool_>(threads_obj)) {
            throw py::type_error("threads must be an integer in [0, 4096] (0: all cores), got " +
                                 std::string(py::repr(threads_obj)));
          }
          const long long threads_ll = PyLong_AsLongLong(threads_obj.ptr());
          if (PyErr_Occurred() || threads_ll < 0 || threads_ll > 4096) {
            PyErr_Clear();
            throw py::value_error("threads must be an integer in [0, 4096] (0: all cores), got " +
                                  std::string(py::repr(threads_obj)));
          }
          const int threads = static_cast<int>(threads_ll);
          if (!streams.is_none() && py::len(streams) != configs.size()) {
            throw py::value_error("streams must have one entry per config (" + std::to_string(configs.size()) +
                                  "), got " + std::to_string(py::len(streams)));
          }
          std::vector<SimulationParams> runs;
          runs.reserve(configs.size());
          const py::list stream_list = streams.is_none() ? py::list() : py::list(streams);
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
            runs.back().stream = streams.is_none() ? static_cast<std::uint64_t>(i)
                                                   : stream_from(stream_list[i], "streams[" + std::to_string(i) + "]");
          }
          const OutputSet set = outputs_from(outputs);
          std::vector<Trajectory> out;
          std::atomic<bool> cancel{false};
          run_interruptible(cancel, [&] { simulate_batch(runs, out, threads, set, &cancel); });
          py::list results;
          for (Trajectory& tr : out) results.append(trajectory_to_python(std::move(tr)));
          return results;
        },
        py::arg("configs"), py::arg("threads") = 0, py::arg("streams") = py::none(), py::arg("outputs") = py::none(),
        "Run independent simulations on `threads` C++ threads (0: all cores) with the GIL "
        "released (Ctrl-C cancels them). Run i draws its noise from (seed, streams[i]) (default: "
        "i, at most 2**60 - 1), so results do not depend on the thread count.");

  py::class_<PySimulator>(m, "Simulator",
                          "The closed loop frame by frame: advance() to each camera instant, read the "
                          "truth, hand in a frame, go on.")
      .def(py::init<const py::dict&, const py::handle&, const py::object&>(), py::arg("config"),
           py::arg("stream") = 0, py::arg("outputs") = py::none())
      .def("advance", &PySimulator::advance,
           "Run to the next camera instant; True when a frame is awaited, False when the run ended.")
      .def("sensor_frame", &PySimulator::sensor_frame,
           "The built-in sensor model's frame for this instant (dict: features_px, flow_px, rpy, body_rates, height).")
      .def("submit_sensor_frame", &PySimulator::submit_sensor_frame,
           "Hand the built-in sensor model's frame to the supervisor (with its frame-drop fault).")
      .def("submit", &PySimulator::submit, py::arg("features_px"), py::arg("flow_px"), py::arg("rpy"),
           py::arg("body_rates"), py::arg("height"), py::arg("ground_px") = py::none(),
           py::arg("ground_flow_px") = py::none(),
           "Hand in a frame: (N, 2) features and flow in real-image pixels (origin top-left, NaN rows "
           "where a feature is not seen), attitude (rad), gyro (rad/s), altimeter height (m, NaN: no reading), "
           "and optionally (M, 2) static ground features with their flow (velocity over ground).")
      .def("skip_frame", &PySimulator::skip_frame, "This frame is lost: the command in force is held.")
      .def_property_readonly("state", &PySimulator::state, "True state: position, velocity, attitude, body_rates.")
      .def_property_readonly("target", &PySimulator::target,
                             "Target motion: offset of its points from their definition, velocity (NED).")
      .def_property_readonly("time", &PySimulator::time, "Current simulated time (s).")
      .def_property_readonly("finished", &PySimulator::finished)
      .def_property_readonly("status", &PySimulator::status)
      .def_property_readonly("mode", &PySimulator::mode, "Supervisor mode: tracking, hold or search.")
      .def("result", &PySimulator::result, "The recorded run (as simulate() returns it), once finished.");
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
          UncertaintyBounds b = scenario_uncertainty_bounds(p);
          for (const auto& [key_obj, value] : bounds_in) {
            const std::string key = py::str(key_obj);
            const double x = real_from(value, key);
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
