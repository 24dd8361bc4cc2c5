# C++ unit tests (GoogleTest from the system: Debian's libgtest-dev; never downloaded).
# Optional: without GoogleTest the library still configures and builds, and configure says
# that the unit tests are off and why. The tests below that need no GoogleTest still run.
find_package(GTest)

set(_uavtrack_test_warnings "")
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set(_uavtrack_test_warnings -Wall -Wextra -Wpedantic)
endif()

if(GTest_FOUND)
  include(GoogleTest)
  add_executable(uavtrack_tests
    test_frames.cpp
    test_camera.cpp
    test_virtual_camera.cpp
    test_metrology.cpp
    test_velocity_estimator.cpp
    test_simulation.cpp
    test_supervisor.cpp
    test_simulator.cpp
    test_visibility.cpp
    test_setpoint.cpp
    test_timestamps.cpp
  )
  target_link_libraries(uavtrack_tests PRIVATE uavtrack::uavtrack GTest::gtest_main)
  target_compile_options(uavtrack_tests PRIVATE ${_uavtrack_test_warnings})
  gtest_discover_tests(uavtrack_tests DISCOVERY_MODE PRE_TEST)
else()
  message(WARNING
    "uavtrack: GoogleTest not found: the C++ unit tests (uavtrack_tests) are OFF. "
    "Install it (Debian/Ubuntu: apt-get install libgtest-dev) or point CMAKE_PREFIX_PATH at a "
    "GoogleTest install; -DUAVTRACK_BUILD_TESTS=OFF silences this. The library, the examples "
    "and the allocation test build as usual.")
endif()

# Replaces the global operator new/delete to count allocations: it must be its own binary.
add_executable(uavtrack_no_allocation_test test_no_allocation.cpp)
target_link_libraries(uavtrack_no_allocation_test PRIVATE uavtrack::uavtrack)
target_compile_options(uavtrack_no_allocation_test PRIVATE ${_uavtrack_test_warnings})
if(CMAKE_SYSTEM_NAME STREQUAL "Linux" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  # Eigen's dynamic storage uses std::malloc, not operator new: also count the malloc family
  # called from this test and from the statically linked library (see test_no_allocation.cpp).
  target_link_options(uavtrack_no_allocation_test PRIVATE
    "LINKER:--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=aligned_alloc,--wrap=posix_memalign")
  target_compile_definitions(uavtrack_no_allocation_test PRIVATE UAVTRACK_TEST_COUNT_MALLOC=1)
endif()
add_test(NAME uavtrack_no_allocation COMMAND uavtrack_no_allocation_test)

# The float build (UAVTRACK_BUILD_FLOAT) against the double one: same scenario, trajectories
# within a documented tolerance (README, "Performance").
if(TARGET uavtrack_f32)
  add_executable(uavtrack_trajectory_dump trajectory_dump.cpp)
  target_link_libraries(uavtrack_trajectory_dump PRIVATE uavtrack::uavtrack)
  add_executable(uavtrack_trajectory_dump_f32 trajectory_dump.cpp)
  target_link_libraries(uavtrack_trajectory_dump_f32 PRIVATE uavtrack_f32)
  add_executable(uavtrack_compare_trajectories compare_trajectories.cpp)
  foreach(t uavtrack_trajectory_dump uavtrack_trajectory_dump_f32 uavtrack_compare_trajectories)
    target_compile_options(${t} PRIVATE ${_uavtrack_test_warnings})
  endforeach()
  set(UAVTRACK_FLOAT_POSITION_TOL_M 1e-4 CACHE STRING "float vs double: position tolerance (m)")
  set(UAVTRACK_FLOAT_ATTITUDE_TOL_RAD 1e-4 CACHE STRING "float vs double: attitude tolerance (rad)")
  add_test(NAME uavtrack_float_agreement
           COMMAND ${CMAKE_COMMAND}
             -DDUMP_F64=$<TARGET_FILE:uavtrack_trajectory_dump>
             -DDUMP_F32=$<TARGET_FILE:uavtrack_trajectory_dump_f32>
             -DCOMPARE=$<TARGET_FILE:uavtrack_compare_trajectories>
             -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}
             -DPOS_TOL=${UAVTRACK_FLOAT_POSITION_TOL_M} -DATT_TOL=${UAVTRACK_FLOAT_ATTITUDE_TOL_RAD}
             -P ${CMAKE_CURRENT_SOURCE_DIR}/float_agreement.cmake)
endif()
