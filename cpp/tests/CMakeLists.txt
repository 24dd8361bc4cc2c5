# C++ unit tests (GoogleTest from the system: Debian's libgtest-dev; never downloaded).
find_package(GTest REQUIRED)
include(GoogleTest)

set(_uavtrack_test_warnings "")
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set(_uavtrack_test_warnings -Wall -Wextra -Wpedantic)
endif()

add_executable(uavtrack_tests
  test_frames.cpp
  test_camera.cpp
  test_virtual_camera.cpp
  test_metrology.cpp
  test_velocity_estimator.cpp
  test_simulation.cpp
)
target_link_libraries(uavtrack_tests PRIVATE uavtrack::uavtrack GTest::gtest_main)
target_compile_options(uavtrack_tests PRIVATE ${_uavtrack_test_warnings})
gtest_discover_tests(uavtrack_tests DISCOVERY_MODE PRE_TEST)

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
