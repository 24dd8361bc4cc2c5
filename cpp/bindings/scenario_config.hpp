#pragma once
// The scenario config (a flat dict, uavtrack.Scenario.to_config()) as SimulationParams, for the
// binding files that need more than the simulation: defined in bind_simulation.cpp.

#include "common.hpp"

namespace uavtrack::bindings {

/// SimulationParams from a flat config dict; unknown keys and invalid values raise
/// ValueError/TypeError naming the Python key.
SimulationParams params_from(const py::dict& config);

}  // namespace uavtrack::bindings
