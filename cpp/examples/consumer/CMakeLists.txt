# A project outside uavtrack that uses it, the two supported ways:
#   installed package (default):  cmake -S . -B build -DCMAKE_PREFIX_PATH=<uavtrack prefix>
#                                 (plus -DEigen3_DIR=... if Eigen is not in a default location)
#   source tree:                  cmake -S . -B build -DUAVTRACK_SOURCE_DIR=<uavtrack checkout>
# ctest of the uavtrack build configures, builds and runs it both ways (test_consumer.cmake).
cmake_minimum_required(VERSION 3.18...3.31)
project(uavtrack_consumer LANGUAGES CXX)

set(UAVTRACK_SOURCE_DIR "" CACHE PATH "uavtrack source tree to add_subdirectory() instead of find_package()")
set(UAVTRACK_REQUIRED_VERSION 0.1 CACHE STRING "Version passed to find_package(uavtrack)")
set(EXPECTED_MAX_FEATURES "" CACHE STRING "If set, the UAVTRACK_MAX_FEATURES the library must have been built with")

if(UAVTRACK_SOURCE_DIR)
  add_subdirectory("${UAVTRACK_SOURCE_DIR}" uavtrack)
else()
  find_package(uavtrack ${UAVTRACK_REQUIRED_VERSION} CONFIG REQUIRED)
  message(STATUS "uavtrack ${uavtrack_VERSION} from ${uavtrack_DIR} (UAVTRACK_MAX_FEATURES=${uavtrack_MAX_FEATURES})")
endif()

add_executable(uavtrack_consumer main.cpp)
target_link_libraries(uavtrack_consumer PRIVATE uavtrack::uavtrack)
if(EXPECTED_MAX_FEATURES)
  target_compile_definitions(uavtrack_consumer PRIVATE EXPECTED_MAX_FEATURES=${EXPECTED_MAX_FEATURES})
endif()
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(uavtrack_consumer PRIVATE -Wall -Wextra -Wpedantic)
endif()
