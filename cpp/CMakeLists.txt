add_library(uavtrack STATIC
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
)
add_library(uavtrack::uavtrack ALIAS uavtrack)
target_include_directories(uavtrack PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(uavtrack PUBLIC Eigen3::Eigen)
target_compile_features(uavtrack PUBLIC cxx_std_17)
target_compile_definitions(uavtrack PUBLIC UAVTRACK_MAX_FEATURES=${UAVTRACK_MAX_FEATURES})
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(uavtrack PRIVATE -Wall -Wextra -Wpedantic $<$<CONFIG:Release>:-O3>)
  if(UAVTRACK_MARCH_NATIVE)
    target_compile_options(uavtrack PUBLIC -march=native)
  endif()
endif()
