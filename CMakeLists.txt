cmake_minimum_required(VERSION 3.18...3.31)
project(uavtrack VERSION 0.1.0 LANGUAGES CXX)

# ---------------------------------------------------------------------------
# Options
# ---------------------------------------------------------------------------
option(UAVTRACK_BUILD_PYTHON "Build the pybind11 extension module (_core)" OFF)
option(UAVTRACK_BUILD_TESTS "Build the C++ unit tests (GoogleTest, from the system)" ${PROJECT_IS_TOP_LEVEL})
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

add_subdirectory(cpp)

if(UAVTRACK_BUILD_PYTHON)
  add_subdirectory(cpp/bindings)
endif()

if(UAVTRACK_BUILD_TESTS)
  enable_testing()
  add_subdirectory(cpp/tests)
endif()
