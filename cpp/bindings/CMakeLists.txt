find_package(Python COMPONENTS Interpreter Development.Module REQUIRED)
find_package(pybind11 CONFIG REQUIRED)

pybind11_add_module(_core
  module.cpp
  errors.cpp
  bind_frames.cpp
  bind_camera.cpp
  bind_metrology.cpp
  bind_simulation.cpp
  bind_scenario.cpp
  bind_flight.cpp
)
target_link_libraries(_core PRIVATE uavtrack::uavtrack)
target_compile_definitions(_core PRIVATE UAVTRACK_VERSION="${PROJECT_VERSION}")
install(TARGETS _core LIBRARY DESTINATION uavtrack)
