# C++ micro-benchmarks (opt-in: -DUAVTRACK_BUILD_BENCHMARKS=ON). Google Benchmark comes from
# the system (Debian: libbenchmark-dev); nothing is downloaded.
find_package(benchmark REQUIRED)

add_executable(uavtrack_bench bench_core.cpp)
target_link_libraries(uavtrack_bench PRIVATE uavtrack::uavtrack benchmark::benchmark)

if(TARGET uavtrack_f32)
  add_executable(uavtrack_bench_float bench_core.cpp)
  target_link_libraries(uavtrack_bench_float PRIVATE uavtrack_f32 benchmark::benchmark)
endif()
