# ctest driver (cmake -P): builds and runs the outside project consumer/ against uavtrack.
#
#   MODE=install       cmake --install UAVTRACK_BINARY_DIR --component uavtrack into
#                      WORK_DIR/prefix (the C++ package, not the Python module), check the
#                      installed tree, then configure consumer/ with find_package(uavtrack) from
#                      there; also check that the version file refuses uavtrack 1.0.
#   MODE=subdirectory  configure consumer/ with add_subdirectory(UAVTRACK_SOURCE_DIR).
# Then build it and run it. Other inputs (from cpp/examples/CMakeLists.txt): CONSUMER_SOURCE_DIR,
# CONFIG, GENERATOR, MAKE_PROGRAM, CXX_COMPILER, EIGEN3_DIR, PREFIX_PATH ('|'-separated),
# WARNING_AS_ERROR, MAX_FEATURES, and for the install check LIBDIR, INCLUDEDIR, CMAKEDIR
# (relative to the prefix) and LIBRARY_FILE (e.g. libuavtrack.a).
cmake_minimum_required(VERSION 3.18)

foreach(_var MODE WORK_DIR CONSUMER_SOURCE_DIR GENERATOR CXX_COMPILER)
  if(NOT DEFINED ${_var} OR "${${_var}}" STREQUAL "")
    message(FATAL_ERROR "test_consumer.cmake: ${_var} not set")
  endif()
endforeach()

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE _rc OUTPUT_VARIABLE _out ERROR_VARIABLE _out)
  if(NOT _rc EQUAL 0)
    string(REPLACE ";" " " _cmd "${ARGN}")
    message(FATAL_ERROR "command failed (${_rc}): ${_cmd}\n${_out}")
  endif()
  set(run_output "${_out}" PARENT_SCOPE)
endfunction()

file(REMOVE_RECURSE "${WORK_DIR}")
set(_prefix "${WORK_DIR}/prefix")
set(_build "${WORK_DIR}/build")

if(CONFIG)
  set(_config_args --config "${CONFIG}")
  set(_build_type "${CONFIG}")
else()
  set(_config_args "")
  set(_build_type Release)
endif()

string(REPLACE "|" ";" _prefix_path "${PREFIX_PATH}")
set(_configure_args -G "${GENERATOR}" "-DCMAKE_CXX_COMPILER=${CXX_COMPILER}" "-DCMAKE_BUILD_TYPE=${_build_type}")
if(MAKE_PROGRAM)
  list(APPEND _configure_args "-DCMAKE_MAKE_PROGRAM=${MAKE_PROGRAM}")
endif()
if(EIGEN3_DIR)
  list(APPEND _configure_args "-DEigen3_DIR=${EIGEN3_DIR}")
endif()
if(WARNING_AS_ERROR)
  list(APPEND _configure_args "-DCMAKE_COMPILE_WARNING_AS_ERROR=ON")
endif()
if(MAX_FEATURES)
  list(APPEND _configure_args "-DEXPECTED_MAX_FEATURES=${MAX_FEATURES}")
endif()

if(MODE STREQUAL "install")
  run("${CMAKE_COMMAND}" --install "${UAVTRACK_BINARY_DIR}" --prefix "${_prefix}" --component uavtrack
      ${_config_args})
  # The package: the public headers, the static library, the CMake files, nothing else.
  file(GLOB_RECURSE _installed LIST_DIRECTORIES false RELATIVE "${_prefix}" "${_prefix}/*")
  file(GLOB _headers RELATIVE "${UAVTRACK_SOURCE_DIR}/cpp/include" "${UAVTRACK_SOURCE_DIR}/cpp/include/uavtrack/*.hpp")
  set(_expected "${LIBDIR}/${LIBRARY_FILE}")
  foreach(_header IN LISTS _headers)
    list(APPEND _expected "${INCLUDEDIR}/${_header}")
  endforeach()
  foreach(_name uavtrackConfig uavtrackConfigVersion uavtrackTargets)
    list(APPEND _expected "${CMAKEDIR}/${_name}.cmake")
  endforeach()
  # uavtrackTargets-<config>.cmake: one per installed configuration.
  list(FILTER _installed EXCLUDE REGEX "^.*/uavtrackTargets-[A-Za-z0-9_]+\\.cmake$")
  list(SORT _installed)
  list(SORT _expected)
  if(NOT _installed STREQUAL _expected)
    string(REPLACE ";" "\n  " _got "${_installed}")
    string(REPLACE ";" "\n  " _want "${_expected}")
    message(FATAL_ERROR "installed files differ from the expected package.\ngot:\n  ${_got}\nexpected:\n  ${_want}")
  endif()
  list(LENGTH _installed _count)
  message(STATUS "installed ${_count} files (+ uavtrackTargets-<config>.cmake) into ${_prefix}")

  set(_find_args "-DCMAKE_PREFIX_PATH=${_prefix}")
  if(_prefix_path)
    set(_find_args "-DCMAKE_PREFIX_PATH=${_prefix};${_prefix_path}")
  endif()
  # The version file: 0.x satisfies a request for 0.1, not one for 1.0 (SameMajorVersion).
  execute_process(
    COMMAND "${CMAKE_COMMAND}" -S "${CONSUMER_SOURCE_DIR}" -B "${WORK_DIR}/build-v1" ${_configure_args}
            ${_find_args} -DUAVTRACK_REQUIRED_VERSION=1.0
    RESULT_VARIABLE _rc OUTPUT_VARIABLE _out ERROR_VARIABLE _out)
  if(_rc EQUAL 0 OR NOT _out MATCHES "compatible with requested version")
    message(FATAL_ERROR "find_package(uavtrack 1.0) should fail on the version check:\n${_out}")
  endif()
elseif(MODE STREQUAL "subdirectory")
  set(_find_args "-DUAVTRACK_SOURCE_DIR=${UAVTRACK_SOURCE_DIR}")
  if(_prefix_path)
    list(APPEND _find_args "-DCMAKE_PREFIX_PATH=${_prefix_path}")
  endif()
  if(MAX_FEATURES)
    list(APPEND _find_args "-DUAVTRACK_MAX_FEATURES=${MAX_FEATURES}")
  endif()
else()
  message(FATAL_ERROR "MODE must be install or subdirectory, got '${MODE}'")
endif()

run("${CMAKE_COMMAND}" -S "${CONSUMER_SOURCE_DIR}" -B "${_build}" ${_configure_args} ${_find_args})
message(STATUS "configured:\n${run_output}")
run("${CMAKE_COMMAND}" --build "${_build}" ${_config_args} --parallel 2)

file(GLOB_RECURSE _exe LIST_DIRECTORIES false "${_build}/uavtrack_consumer" "${_build}/uavtrack_consumer.exe")
if(NOT _exe)
  message(FATAL_ERROR "uavtrack_consumer was not built in ${_build}")
endif()
list(GET _exe 0 _exe)
run("${_exe}")
message(STATUS "${run_output}")
