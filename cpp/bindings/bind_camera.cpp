// Bindings of uavtrack/camera.hpp and uavtrack/virtual_camera.hpp.
#include "common.hpp"

#include <pybind11/eigen.h>

namespace uavtrack::bindings {
namespace {

const Camera& checked(const Camera& camera) {
  raise_if_invalid(camera.validate(), "camera");
  return camera;
}

Vec3 angles_from(const py::object& rpy) {
  const Vec3 angles = to_vec3(rpy, "rpy");
  if (std::abs(std::cos(angles.y())) < kMinCosPitch) {
    raise_status(Status::kSingularAttitude, "rpy pitch = " + format_value(angles.y()) +
                          " rad is at the Euler singularity (|cos(pitch)| < 1e-6)");
  }
  return angles;
}

[[noreturn]] void raise_behind_virtual(const Points2& px, int k, const Vec3& rpy) {
  raise_status(Status::kBehindCamera, "features_px[" + std::to_string(k) + "] = " + format_row(px.row(k)) +
                        " reprojects behind the virtual camera at roll = " + format_value(rpy.x()) +
                        ", pitch = " + format_value(rpy.y()) +
                        " rad (its ray points above the horizon)");
}

}  // namespace

void bind_camera(py::module_& m) {
  py::class_<Camera>(m, "Camera", "Pinhole camera intrinsics (pixels). Defaults: the paper's camera.")
      .def(py::init([](double focal_px, double width_px, double height_px, double u0_px,
                       double n0_px, bool enforce_fov) {
             Camera c;
             c.focal_px = static_cast<Scalar>(focal_px);
             c.width_px = static_cast<Scalar>(width_px);
             c.height_px = static_cast<Scalar>(height_px);
             c.u0_px = static_cast<Scalar>(u0_px);
             c.n0_px = static_cast<Scalar>(n0_px);
             c.enforce_fov = enforce_fov;
             return checked(c);
           }),
           py::kw_only(), py::arg("focal_px") = 213.0, py::arg("width_px") = 160.0,
           py::arg("height_px") = 120.0, py::arg("u0_px") = 80.0, py::arg("n0_px") = 60.0,
           py::arg("enforce_fov") = false)
      .def_readwrite("focal_px", &Camera::focal_px, "focal length over pixel size (px)")
      .def_readwrite("width_px", &Camera::width_px, "image width (px)")
      .def_readwrite("height_px", &Camera::height_px, "image height (px)")
      .def_readwrite("u0_px", &Camera::u0_px, "principal point u (px)")
      .def_readwrite("n0_px", &Camera::n0_px, "principal point n (px)")
      .def_readwrite("enforce_fov", &Camera::enforce_fov, "drop points outside the image")
      .def("validate", [](const Camera& c) { checked(c); }, "Raise ValueError naming the first bad field.")
      .def("__repr__", [](const Camera& c) {
        return "Camera(focal_px=" + format_value(c.focal_px) + ", width_px=" + format_value(c.width_px) +
               ", height_px=" + format_value(c.height_px) + ", u0_px=" + format_value(c.u0_px) +
               ", n0_px=" + format_value(c.n0_px) + ", enforce_fov=" + (c.enforce_fov ? "True" : "False") + ")";
      });

  py::class_<ImageMeasurement>(m, "ImageMeasurement", "What the camera sees of N points.")
      .def_property_readonly("px", [](const ImageMeasurement& im) { return to_numpy(im.px); },
                             "(N, 2) pixel coordinates; NaN where not visible")
      .def_property_readonly("px_rate", [](const ImageMeasurement& im) { return to_numpy(im.px_rate); },
                             "(N, 2) pixel velocities (px/s); NaN where not visible")
      .def_property_readonly("visible", [](const ImageMeasurement& im) {
            py::array_t<bool> arr(im.visible.size());
            for (Eigen::Index k = 0; k < im.visible.size(); ++k) arr.mutable_at(k) = im.visible(k);
            return arr;
          }, "(N,) visibility flags")
      .def_readonly("visible_count", &ImageMeasurement::visible_count);

  m.def("project",
        [](const py::object& points_C, const Camera& camera) {
          checked(camera);
          const Points3 p = to_points<Points3>(points_C, "points_C");
          Points2 px(p.rows(), 2);
          for (Eigen::Index k = 0; k < p.rows(); ++k) {
            Vec2 uv;
            if (project(camera, p.row(k).transpose(), uv) != Status::kOk) {
              raise_status(Status::kBehindCamera, "points_C[" + std::to_string(k) + "] = " + format_row(p.row(k)) +
                                    " lies behind the camera (z must be > 0 m)");
            }
            px.row(k) = uv.transpose();
          }
          require_finite_result(px, "project");
          return to_numpy(px);
        },
        py::arg("points_C"), py::arg("camera") = Camera(),
        "Pixels (N, 2) of camera-frame points (N, 3) in metres, eq. (6).");

  m.def("pixel_velocity",
        [](const py::object& points_C, const py::object& velocities_C, const Camera& camera) {
          checked(camera);
          const Points3 p = to_points<Points3>(points_C, "points_C");
          const Points3 pdot = to_points<Points3>(velocities_C, "velocities_C");
          if (pdot.rows() != p.rows()) {
            throw py::value_error("velocities_C must have as many rows as points_C (" +
                                  std::to_string(p.rows()) + "), got " + std::to_string(pdot.rows()));
          }
          Points2 rate(p.rows(), 2);
          for (Eigen::Index k = 0; k < p.rows(); ++k) {
            if (!(p(k, 2) > 0)) {
              raise_status(Status::kBehindCamera, "points_C[" + std::to_string(k) + "] = " + format_row(p.row(k)) +
                                    " lies behind the camera (z must be > 0 m)");
            }
            rate.row(k) = pixel_velocity(camera, p.row(k).transpose(), pdot.row(k).transpose()).transpose();
          }
          require_finite_result(rate, "pixel_velocity");
          return to_numpy(rate);
        },
        py::arg("points_C"), py::arg("velocities_C"), py::arg("camera") = Camera(),
        "Exact pixel velocities (N, 2) in px/s of camera-frame points moving with velocities_C (m/s).");

  m.def("observe",
        [](const py::object& points_I, const py::object& position, const py::object& rpy,
           const py::object& velocity, const py::object& body_rates, const py::object& point_velocities,
           const Camera& camera) {
          checked(camera);
          CameraPose pose;
          pose.position_I = to_vec3(position, "position");
          pose.rpy = to_vec3(rpy, "rpy");
          pose.velocity_I = to_vec3(velocity, "velocity");
          pose.omega_B = to_vec3(body_rates, "body_rates");
          const Points3 P = to_points<Points3>(points_I, "points_I");
          Points3 Pdot;
          if (point_velocities.is_none()) {
            Pdot = Points3::Zero(P.rows(), 3);
          } else {
            Pdot = to_points<Points3>(point_velocities, "point_velocities");
            if (Pdot.rows() != P.rows()) {
              throw py::value_error("point_velocities must have as many rows as points_I (" +
                                    std::to_string(P.rows()) + "), got " + std::to_string(Pdot.rows()));
            }
          }
          ImageMeasurement out;
          observe(camera, pose, P, Pdot, out);  // inputs checked above: cannot fail
          for (Eigen::Index k = 0; k < out.visible.size(); ++k) {
            if (out.visible(k) && !(out.px.row(k).allFinite() && out.px_rate.row(k).allFinite())) {
              throw py::value_error("observe: the image of points_I[" + std::to_string(k) +
                                    "] is not finite (an input is too large or too small)");
            }
          }
          return out;
        },
        py::arg("points_I"), py::arg("position"), py::arg("rpy"),
        py::arg("velocity") = py::make_tuple(0.0, 0.0, 0.0),
        py::arg("body_rates") = py::make_tuple(0.0, 0.0, 0.0),
        py::arg("point_velocities") = py::none(), py::arg("camera") = Camera(),
        "Image (pixels, exact optic flow, visibility) of inertial points (N, 3) seen by a camera at "
        "position (NED, m) with attitude rpy (rad), velocity (m/s) and body rates (rad/s).");

  m.def("reproject_to_virtual",
        [](const py::object& features_px, const py::object& rpy, const Camera& camera) {
          checked(camera);
          const Points2 px = to_points<Points2>(features_px, "features_px");
          const Vec3 angles = to_vec3(rpy, "rpy");
          Points2 v_px;
          int bad = -1;
          if (reproject_features(camera, px, angles.x(), angles.y(), v_px, &bad) != Status::kOk) {
            raise_behind_virtual(px, bad, angles);
          }
          require_finite_result(v_px, "reproject_to_virtual");
          return to_numpy(v_px);
        },
        py::arg("features_px"), py::arg("rpy"), py::arg("camera") = Camera(),
        "Centred virtual-image coordinates (N, 2) of real pixels (N, 2), eq. (7). Only roll and "
        "pitch of rpy are used.");

  m.def("reprojection_jacobians",
        [](const py::object& pixel, const py::object& rpy, const Camera& camera) {
          checked(camera);
          const Vec2 px = to_vec<2>(pixel, "pixel");
          const Vec3 angles = to_vec3(rpy, "rpy");
          VirtualProjection proj;
          if (reproject_to_virtual(camera, px, angles.x(), angles.y(), proj) != Status::kOk) {
            Points2 one(1, 2);
            one.row(0) = px.transpose();
            raise_behind_virtual(one, 0, angles);
          }
          require_finite_result(proj.v_px, "reprojection_jacobians");
          require_finite_result(proj.J_v_px, "reprojection_jacobians");
          require_finite_result(proj.J_v_rp, "reprojection_jacobians");
          return py::make_tuple(vec_to_numpy<2>(proj.v_px), Eigen::Matrix2d(proj.J_v_px.cast<double>()),
                                Eigen::Matrix2d(proj.J_v_rp.cast<double>()));
        },
        py::arg("pixel"), py::arg("rpy"), py::arg("camera") = Camera(),
        "(v_px, J_v_px, J_v_rp): the virtual pixel of one real pixel and the Jacobians "
        "d(vu, vn)/d(u, n) and d(vu, vn)/d(roll, pitch).");

  m.def("virtual_feature_velocities",
        [](const py::object& features_px, const py::object& flow_px, const py::object& rpy,
           const py::object& body_rates, const Camera& camera) {
          checked(camera);
          const Points2 px = to_points<Points2>(features_px, "features_px");
          const Points2 rate = to_points<Points2>(flow_px, "flow_px");
          if (rate.rows() != px.rows()) {
            throw py::value_error("flow_px must have as many rows as features_px (" +
                                  std::to_string(px.rows()) + "), got " + std::to_string(rate.rows()));
          }
          const Vec3 angles = angles_from(rpy);
          const Vec3 omega = to_vec3(body_rates, "body_rates");
          Points2 v_px, v_rate;
          int bad = -1;
          if (virtual_feature_velocities(camera, px, rate, angles, omega, v_px, v_rate, &bad) != Status::kOk) {
            raise_behind_virtual(px, bad, angles);
          }
          require_finite_result(v_px, "virtual_feature_velocities");
          require_finite_result(v_rate, "virtual_feature_velocities");
          return py::make_tuple(to_numpy(v_px), to_numpy(v_rate));
        },
        py::arg("features_px"), py::arg("flow_px"), py::arg("rpy"), py::arg("body_rates"),
        py::arg("camera") = Camera(),
        "(virtual_px, virtual_rate): centred virtual features (N, 2) and their exact velocities "
        "(px/s) from real pixels, measured optic flow (px/s), attitude (rad) and body rates (rad/s).");
}

}  // namespace uavtrack::bindings
