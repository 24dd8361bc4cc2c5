#pragma once
// Python scenario configs (flat dicts keyed by the scenario schema, scenario_schema.hpp) to
// SimulationParams, and recorded trajectories (recorder.hpp) to dicts of NumPy arrays. Both are
// driven by the core's registries: no field or output is named here.

#include "common.hpp"

namespace uavtrack::bindings {

/// SimulationParams from a flat config dict; unknown keys and invalid values raise TypeError or
/// ValueError naming the key and the value.
SimulationParams params_from(const py::dict& config);

/// The outputs named in `names` (None: all); ValueError on an unknown name.
OutputSet outputs_from(const py::object& names);

/// A recorded run as a dict: every recorded output as a NumPy array that owns the data (no
/// copy), plus events, desired_height, status, message and end_time.
py::dict trajectory_to_python(Trajectory&& trajectory);

/// A real number (int, float or NumPy scalar; not bool, str or complex), TypeError/ValueError
/// naming `key` otherwise (also when it does not fit a double).
double real_from(const py::handle& value, const std::string& key);

/// A run index for the noise streams: an integer in [0, 2**60) (streams are 16 generators wide).
std::uint64_t stream_from(const py::handle& value, const std::string& name);

void bind_scenario(py::module_& m);

}  // namespace uavtrack::bindings
