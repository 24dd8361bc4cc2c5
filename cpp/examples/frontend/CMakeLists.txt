# The C++ camera front end (frontend.cpp): built when CMake finds OpenCV (Debian: libopencv-dev).
# Two tests: the synthetic two-frame check (writes its frames as PGM), then the same frames read
# back from the files.
add_executable(uavtrack_frontend frontend.cpp)
target_link_libraries(uavtrack_frontend PRIVATE uavtrack::uavtrack ${OpenCV_LIBS})
target_include_directories(uavtrack_frontend SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_compile_options(uavtrack_frontend PRIVATE ${_uavtrack_example_warnings})

set(_uavtrack_frames ${CMAKE_CURRENT_BINARY_DIR}/frontend_frame)
add_test(NAME uavtrack_example_frontend COMMAND uavtrack_frontend --write-frames ${_uavtrack_frames})
add_test(NAME uavtrack_example_frontend_files
  COMMAND uavtrack_frontend ${_uavtrack_frames}0.pgm ${_uavtrack_frames}1.pgm --dt 0.01)
set_tests_properties(uavtrack_example_frontend PROPERTIES LABELS example FIXTURES_SETUP uavtrack_frontend_frames)
set_tests_properties(uavtrack_example_frontend_files PROPERTIES LABELS example
  FIXTURES_REQUIRED uavtrack_frontend_frames)
