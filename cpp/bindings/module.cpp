// The private extension module uavtrack._core: assembles the per-topic bindings.
#include "common.hpp"

PYBIND11_MODULE(_core, m) {
  m.doc() = "uavtrack compiled core (private; use the uavtrack package)";
  m.attr("__version__") = UAVTRACK_VERSION;
  m.attr("MAX_FEATURES") = uavtrack::kMaxFeatures;
  m.attr("GRAVITY") = static_cast<double>(uavtrack::kGravity);
  uavtrack::bindings::bind_errors(m);
  uavtrack::bindings::bind_frames(m);
  uavtrack::bindings::bind_camera(m);
  uavtrack::bindings::bind_metrology(m);
  uavtrack::bindings::bind_simulation(m);
  uavtrack::bindings::bind_flight(m);
}
