// Micro-benchmarks of the uavtrack core (Google Benchmark, Debian's libbenchmark-dev).
//
//   controller_update  outer loop (metrology + velocity estimation + position loop) and
//                      attitude loop for one frame of N = 4 features: the flight-software step
//   outer_loop / attitude_loop   the two halves on their own
//   simulation_step    closed-loop Scenario 1 (RK4 plant 1 kHz, attitude loop 1 kHz,
//                      camera/position loop 100 Hz, recording at 100 Hz): time per 1 ms step
//   batch/threads:T    8 independent 10 s runs on T threads (parallel efficiency)
// The same source builds against the double and the float library (uavtrack_bench and
// uavtrack_bench_float); the scalar type is in the benchmark's context ("scalar").
#include <benchmark/benchmark.h>

#include <vector>

#include "uavtrack/uavtrack.hpp"

namespace {

using namespace uavtrack;

// One realistic camera frame: the rectangle seen from 1.8 m, rocking and drifting.
struct Frame {
  ControllerParams params;
  VisionInput input;
  Frame() {
    Points3 P(4, 3);
    P << Scalar(0.2), Scalar(0.25), 0, Scalar(-0.2), Scalar(0.25), 0, Scalar(-0.2),
        Scalar(-0.25), 0, Scalar(0.2), Scalar(-0.25), 0;
    const Points3 Pdot = Points3::Zero(4, 3);
    const CameraPose pose{Vec3(Scalar(0.1), Scalar(-0.1), Scalar(-1.8)),
                          Vec3(Scalar(0.1), Scalar(0.2), Scalar(0.05)),
                          Vec3(Scalar(0.02), Scalar(-0.03), Scalar(0.2)),
                          Vec3(Scalar(0.1), Scalar(0.05), Scalar(0.02))};
    ImageMeasurement image;
    observe(params.camera, pose, P, Pdot, image);
    input.features_px = image.px;
    input.flow_px = image.px_rate;
    input.rpy = pose.rpy;
    input.omega_B = pose.omega_B;
    input.height_m = Scalar(1.8);
  }
};

// One outer-loop frame and one attitude step, the flight-software controller update.
void run_controller(benchmark::State& state, Frame& f) {
  OuterLoopResult out;
  TorqueCommand torque;
  for (auto _ : state) {
    benchmark::DoNotOptimize(f.input);
    outer_loop_step(f.params, f.input, out);
    attitude_step(f.params, f.input.rpy, f.input.omega_B, out.command, torque);
    benchmark::DoNotOptimize(torque);
  }
}

void controller_update(benchmark::State& state) {
  Frame f;
  run_controller(state, f);
}

// The same frame with the visibility-aware outer loop on (docs/model.md §10): the target is in
// view, so the loop checks the prediction once and keeps the paper's command.
void controller_update_keep_in_view(benchmark::State& state) {
  Frame f;
  f.params.view.keep_in_view = true;
  run_controller(state, f);
}

void outer_loop(benchmark::State& state) {
  Frame f;
  OuterLoopResult out;
  for (auto _ : state) {
    benchmark::DoNotOptimize(f.input);
    outer_loop_step(f.params, f.input, out);
    benchmark::DoNotOptimize(out.command);
  }
}

void attitude_loop_only(benchmark::State& state) {
  Frame f;
  PositionCommand command;
  command.attitude_rad = Vec3(Scalar(0.05), Scalar(-0.02), Scalar(0.2));
  TorqueCommand torque;
  for (auto _ : state) {
    benchmark::DoNotOptimize(f.input.rpy);
    attitude_step(f.params, f.input.rpy, f.input.omega_B, command, torque);
    benchmark::DoNotOptimize(torque);
  }
}

void simulation_step(benchmark::State& state) {
  SimulationParams p;  // paper Scenario 1
  p.duration_s = 10;
  Trajectory tr;
  const double steps = 10000;
  for (auto _ : state) {
    simulate(p, tr);
    benchmark::DoNotOptimize(tr[Output::kPosition].data());
  }
  state.counters["ns_per_step"] =
      benchmark::Counter(steps * 1e-9, benchmark::Counter::kIsIterationInvariantRate |
                                           benchmark::Counter::kInvert);
  state.SetItemsProcessed(static_cast<int64_t>(steps) * state.iterations());
}

void batch(benchmark::State& state) {
  std::vector<SimulationParams> runs(8);
  for (std::size_t i = 0; i < runs.size(); ++i) {
    runs[i].duration_s = 10;
    runs[i].stream = i;
  }
  std::vector<Trajectory> out;
  const int threads = static_cast<int>(state.range(0));
  for (auto _ : state) {
    simulate_batch(runs, out, threads);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(static_cast<int64_t>(runs.size()) * 10000 * state.iterations());
}

}  // namespace

BENCHMARK(controller_update);
BENCHMARK(controller_update_keep_in_view);
BENCHMARK(outer_loop);
BENCHMARK(attitude_loop_only)->Name("attitude_loop");
BENCHMARK(simulation_step)->Unit(benchmark::kMillisecond);
BENCHMARK(batch)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->ArgName("threads");

int main(int argc, char** argv) {
  benchmark::AddCustomContext("scalar", sizeof(uavtrack::Scalar) == 4 ? "float" : "double");
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
