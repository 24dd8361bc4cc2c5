# Examples: flight-software-style programs that use only the library, run by ctest (each
# returns non-zero when its result is wrong), and the test that installs the library and
# builds an outside project against it.

set(_uavtrack_example_warnings "")
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set(_uavtrack_example_warnings -Wall -Wextra -Wpedantic)
endif()

foreach(_example flight_loop metrology_example)
  add_executable(uavtrack_${_example} ${_example}.cpp)
  target_link_libraries(uavtrack_${_example} PRIVATE uavtrack::uavtrack)
  target_compile_options(uavtrack_${_example} PRIVATE ${_uavtrack_example_warnings})
  add_test(NAME uavtrack_example_${_example} COMMAND uavtrack_${_example})
  set_tests_properties(uavtrack_example_${_example} PROPERTIES LABELS example)
endforeach()

# The C++ camera front end (cpp/examples/frontend), only where OpenCV is installed.
find_package(OpenCV QUIET COMPONENTS core imgproc imgcodecs video)
if(OpenCV_FOUND)
  message(STATUS "uavtrack: OpenCV ${OpenCV_VERSION} found; building the front-end example")
  add_subdirectory(frontend)
else()
  message(STATUS "uavtrack: OpenCV not found; the front-end example (cpp/examples/frontend) is not built")
endif()

# ---------------------------------------------------------------------------
# consumer/ is an outside project. Two tests configure, build and run it:
#   uavtrack_consumer_install       cmake --install this build into a fresh prefix, then
#                                   find_package(uavtrack CONFIG REQUIRED) from there
#   uavtrack_consumer_subdirectory  add_subdirectory() of this source tree
# with this build's compiler, generator, build type, warning flags and Eigen.
# ---------------------------------------------------------------------------
string(REPLACE ";" "|" _uavtrack_prefix_path "${CMAKE_PREFIX_PATH}")
set(_uavtrack_consumer_args
  -DCONSUMER_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
  -DUAVTRACK_SOURCE_DIR=${PROJECT_SOURCE_DIR}
  -DUAVTRACK_BINARY_DIR=${PROJECT_BINARY_DIR}
  -DCONFIG=$<CONFIG>
  -DGENERATOR=${CMAKE_GENERATOR}
  -DMAKE_PROGRAM=${CMAKE_MAKE_PROGRAM}
  -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
  -DEIGEN3_DIR=${Eigen3_DIR}
  -DPREFIX_PATH=${_uavtrack_prefix_path}
  -DWARNING_AS_ERROR=${CMAKE_COMPILE_WARNING_AS_ERROR}
  -DMAX_FEATURES=${UAVTRACK_MAX_FEATURES})
set(_uavtrack_consumer_work ${CMAKE_CURRENT_BINARY_DIR}/consumer_test)

if(UAVTRACK_INSTALL)
  add_test(NAME uavtrack_consumer_install
    COMMAND ${CMAKE_COMMAND} ${_uavtrack_consumer_args} -DMODE=install
      -DWORK_DIR=${_uavtrack_consumer_work}/install
      -DLIBDIR=${CMAKE_INSTALL_LIBDIR} -DINCLUDEDIR=${CMAKE_INSTALL_INCLUDEDIR}
      -DCMAKEDIR=${UAVTRACK_INSTALL_CMAKEDIR} -DLIBRARY_FILE=$<TARGET_FILE_NAME:uavtrack>
      -P ${CMAKE_CURRENT_SOURCE_DIR}/test_consumer.cmake)
  set_tests_properties(uavtrack_consumer_install PROPERTIES LABELS "example;package")
endif()
add_test(NAME uavtrack_consumer_subdirectory
  COMMAND ${CMAKE_COMMAND} ${_uavtrack_consumer_args} -DMODE=subdirectory
    -DWORK_DIR=${_uavtrack_consumer_work}/subdirectory
    -P ${CMAKE_CURRENT_SOURCE_DIR}/test_consumer.cmake)
set_tests_properties(uavtrack_consumer_subdirectory PROPERTIES LABELS "example;package")
