// The one place a uavtrack::Status becomes a Python exception (docs/cpp.md, "Status codes").
#include "common.hpp"

namespace uavtrack::bindings {
namespace {

py::handle g_status_error;  // uavtrack._core.StatusError (ValueError)
py::handle g_rank_error;    // uavtrack._core.RankDeficientError (StatusError)

}  // namespace

py::object status_error(Status status, const std::string& message) {
  const py::handle type = status == Status::kRankDeficient ? g_rank_error : g_status_error;
  py::object err = py::reinterpret_borrow<py::object>(type)(message);
  err.attr("status") = status_name(status);
  err.attr("code") = static_cast<int>(status);
  return err;
}

void raise_status(Status status, const std::string& message) {
  const py::object err = status_error(status, message);
  PyErr_SetObject(reinterpret_cast<PyObject*>(Py_TYPE(err.ptr())), err.ptr());
  throw py::error_already_set();
}

void bind_errors(py::module_& m) {
  g_status_error = PyErr_NewExceptionWithDoc(
      "uavtrack._core.StatusError",
      "A computation of the core returned a failure status. Attributes: status (its name, e.g. "
      "'singular_attitude'), code (its number); see uavtrack.STATUS_CODES and docs/cpp.md.",
      PyExc_ValueError, nullptr);
  const py::object bases = py::make_tuple(py::reinterpret_borrow<py::object>(g_status_error));
  g_rank_error = PyErr_NewExceptionWithDoc(
      "uavtrack._core.RankDeficientError",
      "The velocity-estimation matrix L_v is rank deficient (all features coincide). "
      "Attributes: status, code, rank, singular_values, condition_number.",
      bases.ptr(), nullptr);
  m.attr("StatusError") = g_status_error;
  m.attr("RankDeficientError") = g_rank_error;
  py::dict codes;
  for (int code = 0; code <= static_cast<int>(Status::kCancelled); ++code) {
    const auto s = static_cast<Status>(code);
    codes[py::str(status_name(s))] = py::make_tuple(code, status_message(s));
  }
  m.attr("STATUS_CODES") = codes;
}

}  // namespace uavtrack::bindings
