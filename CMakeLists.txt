cmake_minimum_required(VERSION 3.18...3.31)
project(uavtrack VERSION 0.1.0 LANGUAGES CXX)

# ---------------------------------------------------------------------------
# Options
# ---------------------------------------------------------------------------
# Top level (not pulled in by add_subdirectory) and not a scikit-build wheel build (which sets
# SKBUILD): the defaults of the developer options below. Computed, not PROJECT_IS_TOP_LEVEL,
# which needs CMake 3.21.
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(_uavtrack_top_level ON)
else()
  set(_uavtrack_top_level OFF)
endif()
if(_uavtrack_top_level AND NOT SKBUILD)
  set(_uavtrack_developer ON)
else()
  set(_uavtrack_developer OFF)
endif()
if(SKBUILD)
  set(_uavtrack_install_default OFF)
else()
  set(_uavtrack_install_default ON)
endif()

option(UAVTRACK_BUILD_PYTHON "Build the pybind11 extension module (_core)" OFF)
option(UAVTRACK_BUILD_BENCHMARKS "Build the C++ benchmarks in bench/ (Google Benchmark, from the system)" OFF)
option(UAVTRACK_BUILD_FLOAT "Also build uavtrack_f32, the core in single precision" ${UAVTRACK_BUILD_BENCHMARKS})
option(UAVTRACK_LTO "Link-time optimisation of the library (where the compiler supports it)" ON)
option(UAVTRACK_BUILD_TESTS "Build the C++ tests (GoogleTest from the system; without it the unit tests are off, with a message)"
       ${_uavtrack_top_level})
option(UAVTRACK_BUILD_EXAMPLES "Build the C++ examples and run them (and the install test) with ctest"
       ${_uavtrack_developer})
# The Python wheel ships only the extension module: no headers, static library or CMake package.
option(UAVTRACK_INSTALL "Install the headers, the static library and the CMake package (uavtrackConfig.cmake)"
       ${_uavtrack_install_default})
option(UAVTRACK_MARCH_NATIVE "Compile with -march=native (flight builds; off for portable wheels)" OFF)
set(UAVTRACK_MAX_FEATURES 16 CACHE STRING "Compile-time maximum number of image features")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

# ---------------------------------------------------------------------------
# Eigen 3.4: the system package first, else the PyPI package cmeel-eigen
# (a build requirement of the Python package), located through Python.
# ---------------------------------------------------------------------------
find_package(Eigen3 3.4 CONFIG QUIET)
if(NOT Eigen3_FOUND)
  # The interpreter scikit-build-core passes in, else the active virtual environment's, else
  # the first python3 on PATH.
  if(Python_EXECUTABLE)
    set(_uavtrack_python "${Python_EXECUTABLE}")
  elseif(DEFINED ENV{VIRTUAL_ENV} AND EXISTS "$ENV{VIRTUAL_ENV}/bin/python")
    set(_uavtrack_python "$ENV{VIRTUAL_ENV}/bin/python")
  else()
    find_program(_uavtrack_python NAMES python3 python)
  endif()
  message(STATUS "uavtrack: Eigen not found in the system; asking ${_uavtrack_python} for cmeel-eigen")
  if(_uavtrack_python)
    execute_process(
      COMMAND "${_uavtrack_python}" -c
        "import os, sys, sysconfig; c = [os.path.join(p, 'cmeel.prefix') for p in [sysconfig.get_paths()['purelib']] + sys.path]; print(next((p for p in c if os.path.isdir(p)), ''))"
      OUTPUT_VARIABLE _uavtrack_cmeel_prefix
      OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
    if(_uavtrack_cmeel_prefix)
      message(STATUS "uavtrack: looking for Eigen in cmeel prefix ${_uavtrack_cmeel_prefix}")
      find_package(Eigen3 3.4 CONFIG QUIET PATHS "${_uavtrack_cmeel_prefix}" NO_DEFAULT_PATH)
    endif()
  endif()
endif()
if(NOT Eigen3_FOUND)
  message(FATAL_ERROR
    "uavtrack needs Eigen 3.4. Install it with your package manager (Debian: libeigen3-dev) "
    "or with 'pip install cmeel-eigen', or point CMAKE_PREFIX_PATH at an Eigen install.")
endif()
message(STATUS "uavtrack: Eigen ${Eigen3_VERSION} from ${Eigen3_DIR}")

include(GNUInstallDirs)
add_subdirectory(cpp)

if(UAVTRACK_BUILD_PYTHON)
  add_subdirectory(cpp/bindings)
endif()

if(UAVTRACK_BUILD_TESTS OR UAVTRACK_BUILD_EXAMPLES)
  enable_testing()
endif()
if(UAVTRACK_BUILD_TESTS)
  add_subdirectory(cpp/tests)
endif()
if(UAVTRACK_BUILD_EXAMPLES)
  add_subdirectory(cpp/examples)
endif()
if(UAVTRACK_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
