// Bindings of uavtrack/frames.hpp.
#include "common.hpp"

#include <pybind11/eigen.h>

namespace uavtrack::bindings {

void bind_frames(py::module_& m) {
  m.def("rotation_from_euler",
        [](const py::object& rpy) { return Eigen::Matrix3d(rotation_from_euler(to_vec3(rpy, "rpy")).cast<double>()); },
        py::arg("rpy"),
        "R_IB = Rz(yaw) Ry(pitch) Rx(roll) from rpy = (roll, pitch, yaw) in rad (body to NED).");
  m.def("euler_from_rotation",
        [](const py::object& R) { return vec_to_numpy<3>(euler_from_rotation(to_mat3(R, "R_IB"))); },
        py::arg("R_IB"), "ZYX Euler angles (roll, pitch, yaw) in rad of a rotation matrix.");
  m.def("yaw_rotation",
        [](double yaw) { return Eigen::Matrix3d(yaw_rotation(require_finite(yaw, "yaw")).cast<double>()); },
        py::arg("yaw"), "R_psi = Rz(yaw): virtual camera frame V to NED.");
  m.def("tilt_rotation",
        [](double roll, double pitch) {
          return Eigen::Matrix3d(
              tilt_rotation(require_finite(roll, "roll"), require_finite(pitch, "pitch")).cast<double>());
        },
        py::arg("roll"), py::arg("pitch"), "R_thetaphi = Ry(pitch) Rx(roll): body frame to V.");
  m.def("euler_rate_matrix",
        [](const py::object& rpy) {
          const Vec3 angles = to_vec3(rpy, "rpy");
          if (std::abs(std::cos(angles.y())) < kMinCosPitch) {
            raise_status(Status::kSingularAttitude, "rpy pitch = " + format_value(angles.y()) +
                                  " rad is at the Euler singularity (|cos(pitch)| < 1e-6)");
          }
          const Mat3 W = euler_rate_matrix(angles);
          require_finite_result(W, "euler_rate_matrix");
          return Eigen::Matrix3d(W.cast<double>());
        },
        py::arg("rpy"), "W(Phi) of paper eq. (3): Euler rates = W @ body rates.");
  m.def("euler_rates",
        [](const py::object& rpy, const py::object& omega) {
          const Vec3 angles = to_vec3(rpy, "rpy");
          Vec3 rates;
          if (euler_rates(angles, to_vec3(omega, "body_rates"), rates) != Status::kOk) {
            raise_status(Status::kSingularAttitude, "rpy pitch = " + format_value(angles.y()) +
                                  " rad is at the Euler singularity (|cos(pitch)| < 1e-6)");
          }
          require_finite_result(rates, "euler_rates");
          return vec_to_numpy<3>(rates);
        },
        py::arg("rpy"), py::arg("body_rates"), "Euler rates (rad/s) from body rates (rad/s), eq. (2).");
  m.def("body_rates_from_euler_rates",
        [](const py::object& rpy, const py::object& rpy_rate) {
          const Vec3 w = body_rates_from_euler_rates(to_vec3(rpy, "rpy"), to_vec3(rpy_rate, "rpy_rate"));
          require_finite_result(w, "body_rates_from_euler_rates");
          return vec_to_numpy<3>(w);
        },
        py::arg("rpy"), py::arg("rpy_rate"), "Body rates (rad/s) from Euler rates (rad/s).");
  m.def("wrap_angle", [](double a) { return static_cast<double>(wrap_angle(require_finite(a, "angle"))); },
        py::arg("angle"), "Angle wrapped to (-pi, pi].");
}

}  // namespace uavtrack::bindings
