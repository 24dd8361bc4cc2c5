set(UAVTRACK_SOURCES
  src/status.cpp
  src/frames.cpp
  src/camera.cpp
  src/virtual_camera.cpp
  src/metrology.cpp
  src/velocity_estimator.cpp
  src/random.cpp
  src/quadrotor.cpp
  src/actuator.cpp
  src/switching.cpp
  src/position_loop.cpp
  src/attitude_loop.cpp
  src/gain_design.cpp
  src/controller.cpp
  src/target.cpp
  src/simulation.cpp
  src/simulator.cpp
  src/camera_sensor.cpp
  src/recorder.cpp
  src/scenario_schema.cpp
  src/visibility.cpp
  src/batch.cpp
  src/supervisor.cpp
  src/setpoint.cpp
  src/timestamps.cpp
)

find_package(Threads REQUIRED)

# Link-time optimisation: the per-step functions live in separate translation units, and
# inlining across them roughly halves the instructions of a controller step (bench/README.md).
# GCC gets fat LTO objects so that the installed archive also links without LTO.
set(_uavtrack_ipo OFF)
if(UAVTRACK_LTO)
  include(CheckIPOSupported)
  check_ipo_supported(RESULT _uavtrack_ipo OUTPUT _uavtrack_ipo_message LANGUAGES CXX)
  if(NOT _uavtrack_ipo)
    message(STATUS "uavtrack: link-time optimisation not supported: ${_uavtrack_ipo_message}")
  endif()
endif()

# One library per scalar type: uavtrack (double) and, with UAVTRACK_BUILD_FLOAT, uavtrack_f32.
function(uavtrack_add_library name)
  add_library(${name} STATIC ${UAVTRACK_SOURCES})
  target_include_directories(${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(${name} PUBLIC Eigen3::Eigen Threads::Threads)
  target_compile_features(${name} PUBLIC cxx_std_17)
  # PUBLIC, so exported: the fixed-size workspaces (types.hpp) have the same layout in the
  # library and in every program that includes its headers.
  target_compile_definitions(${name} PUBLIC UAVTRACK_MAX_FEATURES=${UAVTRACK_MAX_FEATURES})
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${name} PRIVATE -Wall -Wextra -Wpedantic $<$<CONFIG:Release>:-O3>)
    if(UAVTRACK_MARCH_NATIVE)
      target_compile_options(${name} PUBLIC -march=native)
    endif()
  endif()
  if(_uavtrack_ipo)
    set_target_properties(${name} PROPERTIES INTERPROCEDURAL_OPTIMIZATION_RELEASE ON)
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
      target_compile_options(${name} PRIVATE $<$<CONFIG:Release>:-ffat-lto-objects>)
    endif()
  endif()
endfunction()

uavtrack_add_library(uavtrack)
# The same name inside this build (add_subdirectory) as from the installed package.
add_library(uavtrack::uavtrack ALIAS uavtrack)
set_target_properties(uavtrack PROPERTIES EXPORT_NAME uavtrack)

if(UAVTRACK_BUILD_FLOAT)
  uavtrack_add_library(uavtrack_f32)
  target_compile_definitions(uavtrack_f32 PUBLIC UAVTRACK_SCALAR_FLOAT=1)
  add_library(uavtrack::uavtrack_f32 ALIAS uavtrack_f32)
endif()

# ---------------------------------------------------------------------------
# Install: headers, the static library and a relocatable CMake package, so that
#   find_package(uavtrack 0.1 CONFIG REQUIRED)
#   target_link_libraries(app PRIVATE uavtrack::uavtrack)
# works from any prefix. Off in the scikit-build wheel (UAVTRACK_INSTALL defaults to NOT SKBUILD).
# ---------------------------------------------------------------------------
if(UAVTRACK_INSTALL)
  include(CMakePackageConfigHelpers)
  set(UAVTRACK_INSTALL_CMAKEDIR "${CMAKE_INSTALL_LIBDIR}/cmake/uavtrack"
      CACHE STRING "Where uavtrackConfig.cmake is installed, relative to the prefix")
  mark_as_advanced(UAVTRACK_INSTALL_CMAKEDIR)

  # All in the install component "uavtrack" (cmake --install <build> --component uavtrack
  # installs just the C++ package, e.g. when the Python module is built too).
  install(TARGETS uavtrack EXPORT uavtrackTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT uavtrack
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT uavtrack
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT uavtrack)
  install(DIRECTORY include/uavtrack DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
    COMPONENT uavtrack
    FILES_MATCHING PATTERN "*.hpp")
  install(EXPORT uavtrackTargets
    NAMESPACE uavtrack::
    FILE uavtrackTargets.cmake
    DESTINATION ${UAVTRACK_INSTALL_CMAKEDIR}
    COMPONENT uavtrack)

  configure_package_config_file(uavtrackConfig.cmake.in
    ${CMAKE_CURRENT_BINARY_DIR}/uavtrackConfig.cmake
    INSTALL_DESTINATION ${UAVTRACK_INSTALL_CMAKEDIR})
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/uavtrackConfigVersion.cmake
    VERSION ${PROJECT_VERSION}
    COMPATIBILITY SameMajorVersion)
  install(FILES
    ${CMAKE_CURRENT_BINARY_DIR}/uavtrackConfig.cmake
    ${CMAKE_CURRENT_BINARY_DIR}/uavtrackConfigVersion.cmake
    DESTINATION ${UAVTRACK_INSTALL_CMAKEDIR}
    COMPONENT uavtrack)
endif()
