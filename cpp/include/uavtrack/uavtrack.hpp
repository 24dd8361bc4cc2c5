#pragma once
// Umbrella header: the whole public API of the uavtrack core.

#include "uavtrack/camera.hpp"
#include "uavtrack/frames.hpp"
#include "uavtrack/metrology.hpp"
#include "uavtrack/status.hpp"
#include "uavtrack/types.hpp"
#include "uavtrack/velocity_estimator.hpp"
#include "uavtrack/virtual_camera.hpp"
