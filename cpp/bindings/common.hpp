#pragma once
// Conversions between NumPy arrays and the core's bounded types, with argument checks whose
// messages name the argument and the offending value. Used by every bind_*.cpp.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

#include "uavtrack/uavtrack.hpp"

namespace uavtrack::bindings {

namespace py = pybind11;
using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

/// "(1, 2.5)" for a row of values.
template <typename Row>
std::string format_row(const Row& row) {
  std::ostringstream out;
  out.precision(12);
  out << "(";
  for (Eigen::Index i = 0; i < row.size(); ++i) out << (i ? ", " : "") << row(i);
  out << ")";
  return out.str();
}

inline std::string format_value(double value) {
  std::ostringstream out;
  out.precision(12);
  out << value;
  return out.str();
}

/// A numeric array from any array-like; TypeError otherwise.
inline Array as_array(const py::handle& obj, const char* name) {
  if (obj.is_none()) throw py::type_error(std::string(name) + " must be a numeric array, got None");
  Array arr = Array::ensure(obj);
  if (!arr) {
    PyErr_Clear();
    throw py::type_error(std::string(name) + " must be a numeric array, got " +
                         std::string(py::str(py::type::handle_of(obj).attr("__name__"))));
  }
  return arr;
}

inline std::string shape_string(const Array& arr) {
  std::ostringstream out;
  out << "(";
  for (py::ssize_t i = 0; i < arr.ndim(); ++i) out << (i ? ", " : "") << arr.shape(i);
  out << (arr.ndim() == 1 ? ",)" : ")");
  return out.str();
}

/// N x C points (C = 2 or 3), 0 <= N <= kMaxFeatures, all finite.
template <typename Points>
Points to_points(const py::handle& obj, const char* name) {
  constexpr int kCols = Points::ColsAtCompileTime;
  const Array arr = as_array(obj, name);
  if (arr.ndim() != 2 || arr.shape(1) != kCols) {
    throw py::value_error(std::string(name) + " must have shape (N, " + std::to_string(kCols) +
                          "), got " + shape_string(arr));
  }
  if (arr.shape(0) > kMaxFeatures) {
    throw py::value_error(std::string(name) + " has " + std::to_string(arr.shape(0)) +
                          " rows; at most " + std::to_string(kMaxFeatures) +
                          " (UAVTRACK_MAX_FEATURES) are supported");
  }
  Points points(arr.shape(0), kCols);
  const auto view = arr.unchecked<2>();
  for (py::ssize_t k = 0; k < arr.shape(0); ++k) {
    for (int c = 0; c < kCols; ++c) points(k, c) = static_cast<Scalar>(view(k, c));
    if (!points.row(k).allFinite()) {
      throw py::value_error(std::string(name) + "[" + std::to_string(k) + "] = " +
                            format_row(points.row(k)) + " is not finite");
    }
  }
  return points;
}

/// A finite vector of fixed size.
template <int Size>
Eigen::Matrix<Scalar, Size, 1> to_vec(const py::handle& obj, const char* name) {
  const Array arr = as_array(obj, name);
  if (arr.ndim() != 1 || arr.shape(0) != Size) {
    throw py::value_error(std::string(name) + " must have shape (" + std::to_string(Size) +
                          ",), got " + shape_string(arr));
  }
  Eigen::Matrix<Scalar, Size, 1> v;
  for (int i = 0; i < Size; ++i) v(i) = static_cast<Scalar>(arr.at(i));
  if (!v.allFinite()) throw py::value_error(std::string(name) + " = " + format_row(v) + " is not finite");
  return v;
}

inline Vec3 to_vec3(const py::handle& obj, const char* name) { return to_vec<3>(obj, name); }

/// A finite 3 x 3 matrix.
inline Mat3 to_mat3(const py::handle& obj, const char* name) {
  const Array arr = as_array(obj, name);
  if (arr.ndim() != 2 || arr.shape(0) != 3 || arr.shape(1) != 3) {
    throw py::value_error(std::string(name) + " must have shape (3, 3), got " + shape_string(arr));
  }
  Mat3 m;
  const auto view = arr.unchecked<2>();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m(r, c) = static_cast<Scalar>(view(r, c));
  if (!m.allFinite()) throw py::value_error(std::string(name) + " is not finite");
  return m;
}

inline Scalar require_finite(double value, const char* name) {
  if (!std::isfinite(value)) {
    throw py::value_error(std::string(name) + " must be finite, got " + format_value(value));
  }
  return static_cast<Scalar>(value);
}

inline Scalar require_positive(double value, const char* name) {
  if (!std::isfinite(value) || !(value > 0)) {
    throw py::value_error(std::string(name) + " must be finite and > 0, got " + format_value(value));
  }
  return static_cast<Scalar>(value);
}

/// Raises ValueError for a failed parameter check: "<prefix>.<field> must be <req>, got <value>".
inline void raise_if_invalid(const Check& check, const char* prefix) {
  if (check.ok()) return;
  throw py::value_error(std::string(prefix) + "." + check.field + " must be " + check.requirement +
                        ", got " + format_value(check.value));
}

/// Raises ValueError when a result is not finite: an input too large or too small for doubles.
template <typename Matrix>
void require_finite_result(const Matrix& m, const std::string& what) {
  if (!m.allFinite()) {
    throw py::value_error(what + ": the result is not finite (an input is too large or too small)");
  }
}

/// NumPy copies of core types.
template <typename Points>
py::array_t<double> to_numpy(const Points& points) {
  py::array_t<double> arr({static_cast<py::ssize_t>(points.rows()),
                           static_cast<py::ssize_t>(points.cols())});
  auto view = arr.mutable_unchecked<2>();
  for (Eigen::Index r = 0; r < points.rows(); ++r)
    for (Eigen::Index c = 0; c < points.cols(); ++c) view(r, c) = static_cast<double>(points(r, c));
  return arr;
}

template <int Size>
py::array_t<double> vec_to_numpy(const Eigen::Matrix<Scalar, Size, 1>& v) {
  py::array_t<double> arr(Size);
  for (int i = 0; i < Size; ++i) arr.mutable_at(i) = static_cast<double>(v(i));
  return arr;
}

/// The one place a Status becomes a Python exception: uavtrack.StatusError (a ValueError) with
/// attributes `status` (the status name, e.g. "singular_attitude") and `code` (its number), or
/// its subclass RankDeficientError for kRankDeficient. `message` says what was wrong and names
/// the argument.
[[noreturn]] void raise_status(Status status, const std::string& message);
/// The StatusError (or RankDeficientError) instance for a status, not yet raised.
py::object status_error(Status status, const std::string& message);

void bind_errors(py::module_& m);
void bind_frames(py::module_& m);
void bind_camera(py::module_& m);
void bind_metrology(py::module_& m);
void bind_simulation(py::module_& m);
void bind_flight(py::module_& m);

}  // namespace uavtrack::bindings
