// Bindings of uavtrack/metrology.hpp and uavtrack/velocity_estimator.hpp.
#include "common.hpp"

#include <pybind11/eigen.h>

namespace uavtrack::bindings {
namespace {

HeightMode height_mode_from(const std::string& name) {
  if (name == "circle") return HeightMode::kObservationCircle;
  if (name == "constant") return HeightMode::kConstantHeight;
  throw py::value_error("height_mode must be 'circle' or 'constant', got '" + name + "'");
}

const char* height_mode_name(HeightMode mode) {
  return mode == HeightMode::kConstantHeight ? "constant" : "circle";
}

// Raises the ValueError for a metrology/estimator status, naming the argument.
[[noreturn]] void raise_metrology_status(Status status, const char* features_name, const Points2& features,
                               int bad_index, double height, const Vec3& rpy, int min_features = 3) {
  const std::string name(features_name);
  switch (status) {
    case Status::kTooFewFeatures:
      raise_status(status, name + " needs at least " + std::to_string(min_features) +
                            " features, got " + std::to_string(features.rows()));
    case Status::kCollinearFeatures:
      raise_status(status, name + " (N = " + std::to_string(features.rows()) +
                            "): the target features are collinear; the observation circle and "
                            "centroid need at least 3 non-collinear points");
    case Status::kBehindCamera:
      raise_status(status, name + "[" + std::to_string(bad_index) + "] = " +
                            format_row(features.row(bad_index)) +
                            " reprojects behind the virtual camera at roll = " +
                            format_value(rpy.x()) + ", pitch = " + format_value(rpy.y()) + " rad");
    case Status::kSingularAttitude:
      raise_status(status, "rpy pitch = " + format_value(rpy.y()) +
                            " rad is at the Euler singularity (|cos(pitch)| < 1e-6)");
    case Status::kInvalidArgument:
      raise_status(status, "height must be finite and > 0, got " + format_value(height));
    case Status::kDegenerateView:
      raise_status(status, name + " (N = " + std::to_string(features.rows()) +
                               "): the observation circle is degenerate (its radius vanishes or the desired "
                               "height under- or overflows at height = " + format_value(height) + " m)");
    default:
      raise_status(status, name + ": " + status_message(status));
  }
}

}  // namespace

void bind_metrology(py::module_& m) {
  py::class_<MetrologyParams>(m, "MetrologyParams", "Observation-circle metrology parameters.")
      .def(py::init([](double r_opt_px, double sigma, const std::string& height_mode,
                       double height_setpoint_m, double collinearity_tol) {
             MetrologyParams p;
             p.r_opt_px = static_cast<Scalar>(r_opt_px);
             p.sigma = static_cast<Scalar>(sigma);
             p.height_mode = height_mode_from(height_mode);
             p.height_setpoint_m = static_cast<Scalar>(height_setpoint_m);
             p.collinearity_tol = static_cast<Scalar>(collinearity_tol);
             raise_if_invalid(p.validate(), "params");
             return p;
           }),
           py::kw_only(), py::arg("r_opt_px") = 40.0, py::arg("sigma") = 1.0,
           py::arg("height_mode") = "circle", py::arg("height_setpoint_m") = 2.0,
           py::arg("collinearity_tol") = 1e-6)
      .def_readwrite("r_opt_px", &MetrologyParams::r_opt_px, "optimal observation radius (px)")
      .def_readwrite("sigma", &MetrologyParams::sigma, "radius scaling, 0 < sigma <= 1")
      .def_property("height_mode",
                    [](const MetrologyParams& p) { return height_mode_name(p.height_mode); },
                    [](MetrologyParams& p, const std::string& s) { p.height_mode = height_mode_from(s); },
                    "'circle' (eqs. 10-13) or 'constant' (height_setpoint_m)")
      .def_readwrite("height_setpoint_m", &MetrologyParams::height_setpoint_m,
                     "height reference in constant-height mode (m)")
      .def_readwrite("collinearity_tol", &MetrologyParams::collinearity_tol,
                     "relative spread below which features count as collinear")
      .def("validate", [](const MetrologyParams& p) { raise_if_invalid(p.validate(), "params"); });

  py::class_<Metrology>(m, "Metrology", "Result of the vision metrology (eqs. 7-13).")
      .def_property_readonly("virtual_px", [](const Metrology& r) { return to_numpy(r.virtual_px); },
                             "(N, 2) centred virtual features (px)")
      .def_property_readonly("centroid_px", [](const Metrology& r) { return vec_to_numpy<2>(r.centroid_px); },
                             "(2,) virtual centroid vp_g, eq. (8) (px)")
      .def_property_readonly("radius_px", [](const Metrology& r) { return static_cast<double>(r.radius_px); },
                             "observation-circle radius r, eq. (10) (px)")
      .def_property_readonly("rho_V", [](const Metrology& r) { return vec_to_numpy<3>(r.rho_V); },
                             "(3,) target centroid relative to the UAV in V, eq. (9) (m)")
      .def_property_readonly("delta_xi", [](const Metrology& r) { return vec_to_numpy<3>(r.delta_xi_I); },
                             "(3,) error state, UAV minus desired point, NED (m); z = -height_error_m")
      .def_property_readonly("desired_height_m", [](const Metrology& r) { return static_cast<double>(r.desired_height_m); },
                             "desired height z_d (m)")
      .def_property_readonly("height_error_m", [](const Metrology& r) { return static_cast<double>(r.height_error_m); },
                             "e_h = h - z_d (m), positive when too high");

  m.def("measure",
        [](const py::object& features_px, const py::object& rpy, double height,
           const Camera& camera, const MetrologyParams& params) {
          raise_if_invalid(camera.validate(), "camera");
          raise_if_invalid(params.validate(), "params");
          const Points2 px = to_points<Points2>(features_px, "features_px");
          const Vec3 angles = to_vec3(rpy, "rpy");
          require_positive(height, "height");
          Metrology out;
          const Status status = measure(camera, params, px, angles, static_cast<Scalar>(height), out);
          if (status != Status::kOk) raise_metrology_status(status, "features_px", px, out.bad_index, height, angles);
          require_finite_result(out.delta_xi_I, "measure");
          require_finite_result(out.virtual_px, "measure");
          return out;
        },
        py::arg("features_px"), py::arg("rpy"), py::arg("height"), py::arg("camera") = Camera(),
        py::arg("params") = MetrologyParams(),
        "Metrology (eqs. 7-13) from real pixels (N, 2), attitude rpy (rad) and height (m).");

  m.def("measure_virtual",
        [](const py::object& virtual_px, double height, double yaw, const Camera& camera,
           const MetrologyParams& params) {
          raise_if_invalid(camera.validate(), "camera");
          raise_if_invalid(params.validate(), "params");
          const Points2 v_px = to_points<Points2>(virtual_px, "virtual_px");
          require_positive(height, "height");
          Metrology out;
          const Status status = measure_virtual(camera, params, v_px, static_cast<Scalar>(height),
                                                require_finite(yaw, "yaw"), out);
          if (status != Status::kOk) {
            raise_metrology_status(status, "virtual_px", v_px, out.bad_index, height, Vec3::Zero());
          }
          require_finite_result(out.rho_V, "measure_virtual");
          require_finite_result(out.delta_xi_I, "measure_virtual");
          return out;
        },
        py::arg("virtual_px"), py::arg("height"), py::arg("yaw"), py::arg("camera") = Camera(),
        py::arg("params") = MetrologyParams(),
        "Metrology (eqs. 8-13) from centred virtual features (N, 2), height (m) and yaw (rad).");

  py::class_<VelocityEstimatorParams>(m, "VelocityEstimatorParams", "Least-squares velocity estimator parameters.")
      .def(py::init([](double rank_tol) {
             VelocityEstimatorParams p;
             p.rank_tol = static_cast<Scalar>(rank_tol);
             raise_if_invalid(p.validate(), "params");
             return p;
           }),
           py::kw_only(), py::arg("rank_tol") = 1e-9)
      .def_readwrite("rank_tol", &VelocityEstimatorParams::rank_tol,
                     "relative singular-value threshold for the rank of L_v")
      .def("validate", [](const VelocityEstimatorParams& p) { raise_if_invalid(p.validate(), "params"); });

  py::class_<VelocityEstimate>(m, "VelocityEstimate", "Least-squares relative velocity, eq. (16).")
      .def_property_readonly("delta_v", [](const VelocityEstimate& e) { return vec_to_numpy<3>(e.delta_v_I); },
                             "(3,) UAV minus target velocity, NED (m/s)")
      .def_property_readonly("delta_v_V", [](const VelocityEstimate& e) { return vec_to_numpy<3>(e.delta_v_V); },
                             "(3,) the same in the virtual frame V (m/s)")
      .def_property_readonly("singular_values", [](const VelocityEstimate& e) { return vec_to_numpy<3>(e.singular_values); },
                             "(3,) singular values of L_v, descending")
      .def_readonly("rank", &VelocityEstimate::rank, "numerical rank of L_v")
      .def_property_readonly("condition_number", [](const VelocityEstimate& e) { return static_cast<double>(e.condition_number); },
                             "sigma_max / sigma_min of L_v");

  auto to_python = [](const VelocityEstimate& e, const char* name, const Points2& features,
                      Status status, double height, const Vec3& rpy) -> VelocityEstimate {
    if (status == Status::kRankDeficient) {
      // Coincident features are the only exact rank deficiency; distinct features give a
      // numerically deficient L_v only when f / h under- or overflows.
      bool coincide = true;
      for (Eigen::Index k = 1; k < features.rows(); ++k) coincide = coincide && features.row(k) == features.row(0);
      const std::string why = coincide ? "all features coincide"
                                       : "the features are distinct, but height = " + format_value(height) +
                                             " m makes f / h under- or overflow";
      py::object err = status_error(status, std::string(name) + ": the velocity-estimation matrix L_v has rank " +
                                                std::to_string(e.rank) + " < 3 (" + why + "; condition number inf)");
      err.attr("rank") = e.rank;
      err.attr("singular_values") = vec_to_numpy<3>(e.singular_values);
      err.attr("condition_number") = static_cast<double>(e.condition_number);
      PyErr_SetObject(reinterpret_cast<PyObject*>(Py_TYPE(err.ptr())), err.ptr());
      throw py::error_already_set();
    }
    if (status != Status::kOk) raise_metrology_status(status, name, features, e.bad_index, height, rpy, 2);
    require_finite_result(e.delta_v_I, name);
    require_finite_result(e.singular_values, name);
    return e;
  };

  m.def("estimate_relative_velocity",
        [to_python](const py::object& virtual_px, const py::object& virtual_rate, double height,
                    double yaw, double yaw_rate, const Camera& camera,
                    const VelocityEstimatorParams& params) {
          raise_if_invalid(camera.validate(), "camera");
          raise_if_invalid(params.validate(), "params");
          const Points2 v_px = to_points<Points2>(virtual_px, "virtual_px");
          const Points2 v_rate = to_points<Points2>(virtual_rate, "virtual_rate");
          if (v_rate.rows() != v_px.rows()) {
            throw py::value_error("virtual_rate must have as many rows as virtual_px (" +
                                  std::to_string(v_px.rows()) + "), got " + std::to_string(v_rate.rows()));
          }
          require_positive(height, "height");
          VelocityEstimate e;
          const Status status = estimate_relative_velocity(
              camera, params, v_px, v_rate, static_cast<Scalar>(height), require_finite(yaw, "yaw"),
              require_finite(yaw_rate, "yaw_rate"), e);
          return to_python(e, "virtual_px", v_px, status, height, Vec3::Zero());
        },
        py::arg("virtual_px"), py::arg("virtual_rate"), py::arg("height"), py::arg("yaw"),
        py::arg("yaw_rate"), py::arg("camera") = Camera(), py::arg("params") = VelocityEstimatorParams(),
        "Relative velocity (UAV minus target, NED, m/s) by least squares, eqs. (14)-(16).");

  m.def("estimate_relative_velocity_from_image",
        [to_python](const py::object& features_px, const py::object& flow_px, const py::object& rpy,
                    const py::object& body_rates, double height, const Camera& camera,
                    const VelocityEstimatorParams& params) {
          raise_if_invalid(camera.validate(), "camera");
          raise_if_invalid(params.validate(), "params");
          const Points2 px = to_points<Points2>(features_px, "features_px");
          const Points2 rate = to_points<Points2>(flow_px, "flow_px");
          if (rate.rows() != px.rows()) {
            throw py::value_error("flow_px must have as many rows as features_px (" +
                                  std::to_string(px.rows()) + "), got " + std::to_string(rate.rows()));
          }
          const Vec3 angles = to_vec3(rpy, "rpy");
          const Vec3 omega = to_vec3(body_rates, "body_rates");
          require_positive(height, "height");
          VelocityEstimate e;
          const Status status = estimate_relative_velocity_from_image(
              camera, params, px, rate, angles, omega, static_cast<Scalar>(height), e);
          return to_python(e, "features_px", px, status, height, angles);
        },
        py::arg("features_px"), py::arg("flow_px"), py::arg("rpy"), py::arg("body_rates"),
        py::arg("height"), py::arg("camera") = Camera(), py::arg("params") = VelocityEstimatorParams(),
        "Relative velocity (UAV minus target, NED, m/s) from real pixels (N, 2), optic flow "
        "(N, 2, px/s), attitude (rad), gyro rates (rad/s) and height (m).");

  m.def("interaction_matrix",
        [](const py::object& virtual_px, double height, const Camera& camera) {
          raise_if_invalid(camera.validate(), "camera");
          const Points2 v_px = to_points<Points2>(virtual_px, "virtual_px");
          require_positive(height, "height");
          Eigen::MatrixXd L_v(2 * v_px.rows(), 3);
          Eigen::VectorXd L_psi(2 * v_px.rows());
          for (Eigen::Index k = 0; k < v_px.rows(); ++k) {
            Mat23 Lk;
            Vec2 Lpsi;
            interaction_matrix(camera, v_px.row(k).transpose(), static_cast<Scalar>(height), Lk, Lpsi);
            L_v.middleRows<2>(2 * k) = Lk.cast<double>();
            L_psi.segment<2>(2 * k) = Lpsi.cast<double>();
          }
          require_finite_result(L_v, "interaction_matrix");
          require_finite_result(L_psi, "interaction_matrix");
          return py::make_tuple(L_v, L_psi);
        },
        py::arg("virtual_px"), py::arg("height"), py::arg("camera") = Camera(),
        "(L_v (2N, 3), L_psi (2N,)) of eq. (14)-(15) for centred virtual features at depth height.");
}

}  // namespace uavtrack::bindings
