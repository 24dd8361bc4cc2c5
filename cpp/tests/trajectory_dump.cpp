// Prints the paper's Scenario 1 trajectory (GS-PD, 20 s, 10 Hz) as text: "t x y z roll pitch
// yaw" per line. Built against the double and the float library; float_agreement.cmake
// compares the two outputs with compare_trajectories.
#include <cstdio>

#include "uavtrack/simulation.hpp"

int main() {
  uavtrack::SimulationParams p;  // paper Scenario 1
  p.duration_s = 20;
  p.record_rate_hz = 10;
  uavtrack::Trajectory tr;
  uavtrack::simulate(p, tr);
  if (tr.status != uavtrack::Status::kOk) {
    std::fprintf(stderr, "run failed: %s\n", uavtrack::status_message(tr.status));
    return 1;
  }
  for (std::size_t i = 0; i < tr.samples; ++i) {
    std::printf("%.9g %.9g %.9g %.9g %.9g %.9g %.9g\n", tr[uavtrack::Output::kT][i], tr[uavtrack::Output::kPosition][3 * i],
                tr[uavtrack::Output::kPosition][3 * i + 1], tr[uavtrack::Output::kPosition][3 * i + 2], tr[uavtrack::Output::kAttitude][3 * i],
                tr[uavtrack::Output::kAttitude][3 * i + 1], tr[uavtrack::Output::kAttitude][3 * i + 2]);
  }
  return 0;
}
