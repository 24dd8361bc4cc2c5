// The closed loop in C++: the simulation's end statuses, determinism, and the batch runner.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "uavtrack/batch.hpp"
#include "uavtrack/simulation.hpp"

namespace uavtrack {
namespace {

SimulationParams exact_model(Scalar duration_s) {
  SimulationParams p;
  p.duration_s = duration_s;
  p.vehicle.mass_kg = p.controller.position.nominal_mass_kg;
  p.vehicle.inertia_kgm2 = p.controller.attitude.nominal_inertia_kgm2;
  p.disturbance.kind = DisturbanceKind::kNone;
  return p;
}

TEST(Simulation, ExactModelConvergesAboveTargetAtDesiredHeight) {
  Trajectory tr;
  simulate(exact_model(40), tr);
  ASSERT_EQ(tr.status, Status::kOk);
  ASSERT_EQ(tr.samples, 4001u);
  const std::size_t last = tr.samples - 1;
  // The paper's desired height f sqrt(0.2^2 + 0.25^2) / 40 (docs/model.md §4.4).
  EXPECT_NEAR(tr.desired_height_m, 213.0 * std::sqrt(0.2 * 0.2 + 0.25 * 0.25) / 40.0, 1e-12);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(tr[Output::kRelPositionTrue][3 * last + i], 0.0, 1e-3) << i;
  EXPECT_NEAR(-tr[Output::kPosition][3 * last + 2], tr.desired_height_m, 1e-3);
}

TEST(Simulation, RecordsEveryFieldWithTheDocumentedWidths) {
  SimulationParams p;
  p.duration_s = 1;
  p.record_rate_hz = 50;
  Trajectory tr;
  simulate(p, tr);
  ASSERT_EQ(tr.status, Status::kOk);
  const std::size_t T = 51, N = 4;
  EXPECT_EQ(tr.samples, T);
  EXPECT_EQ(tr[Output::kT].size(), T);
  EXPECT_EQ(tr[Output::kPosition].size(), 3 * T);
  EXPECT_EQ(tr[Output::kFeaturesPx].size(), 2 * N * T);
  EXPECT_EQ(tr[Output::kVirtualFeaturesPx].size(), 2 * N * T);
  EXPECT_EQ(tr[Output::kRotorSpeeds].size(), 4 * T);
  EXPECT_EQ(tr.flags(Output::kSwitchingInner).size(), T);
  EXPECT_DOUBLE_EQ(tr[Output::kT][T - 1], 1.0);
}

TEST(Simulation, EscapingTargetIsLostAndReacquired) {
  SimulationParams p;  // the Python preset "escape"
  p.duration_s = 40;
  p.controller.camera.enforce_fov = true;
  p.controller.position.max_tilt_rad = Scalar(0.35);
  p.controller.metrology.sigma = Scalar(0.6);
  p.target.path = TargetPath::kEscape;
  p.initial.position_I = Vec3(0, 0, Scalar(-2.5));
  Trajectory tr;
  simulate(p, tr);
  ASSERT_EQ(tr.status, Status::kOk);
  ASSERT_GE(tr.events.size(), 2u);
  EXPECT_EQ(tr.events.front().kind, EventKind::kTargetLost);
  EXPECT_GT(tr.events.front().t_s, p.target.escape_start_s);
  EXPECT_EQ(tr.events.back().kind, EventKind::kTargetReacquired);
  EXPECT_EQ(tr.flags(Output::kTrackingMode).back(), static_cast<std::uint8_t>(TrackingMode::kTracking));
  for (double x : tr[Output::kThrust]) ASSERT_TRUE(std::isfinite(x));
  for (double x : tr[Output::kTorque]) ASSERT_TRUE(std::isfinite(x));
  for (double x : tr[Output::kAttitudeCmd]) ASSERT_TRUE(std::isfinite(x));
  const std::size_t last = tr.samples - 1;
  EXPECT_LT(std::hypot(tr[Output::kRelPositionTrue][3 * last], tr[Output::kRelPositionTrue][3 * last + 1]), 0.2);
}

TEST(Simulation, NeverSeenTargetIsSearchedForWithoutNaN) {
  SimulationParams p;
  p.duration_s = 10;
  p.controller.camera.enforce_fov = true;
  p.initial.position_I = Vec3(1, 2, -3);  // the paper's start: the target is outside the image
  Trajectory tr;
  simulate(p, tr);
  EXPECT_EQ(tr.flags(Output::kTrackingMode).front(), static_cast<std::uint8_t>(TrackingMode::kSearch));
  ASSERT_FALSE(tr.events.empty());
  EXPECT_EQ(tr.events.front().kind, EventKind::kTargetAcquired);  // the climb brought it into view
  double max_height = 0;
  for (std::size_t i = 0; i < tr.samples; ++i) max_height = std::max(max_height, -tr[Output::kPosition][3 * i + 2]);
  EXPECT_GT(max_height, 3.0);  // it climbed to widen the view
  for (double x : tr[Output::kThrust]) ASSERT_TRUE(std::isfinite(x));
}

TEST(Simulation, ThrustBelowWeightEndsWithoutNaN) {
  SimulationParams p = exact_model(20);
  p.controller.position.max_thrust_N = 10;  // less than half the weight: the UAV falls
  Trajectory tr;
  simulate(p, tr);
  EXPECT_NE(tr.status, Status::kOk);
  for (double x : tr[Output::kPosition]) ASSERT_TRUE(std::isfinite(x));
  for (double x : tr[Output::kThrust]) ASSERT_TRUE(std::isfinite(x));
}

TEST(Simulation, SameSeedSameRunDifferentSeedDifferentRun) {
  SimulationParams p;
  p.duration_s = 3;
  p.noise.pixel_std_px = 0.7071;
  p.noise.flow_std_px_s = 0.7071;
  p.noise.gyro_std_rad_s = 0.01;
  p.noise.seed = 42;
  Trajectory a, b, c;
  simulate(p, a);
  simulate(p, b);
  p.noise.seed = 43;
  simulate(p, c);
  EXPECT_EQ(a[Output::kPosition], b[Output::kPosition]);
  EXPECT_EQ(a[Output::kRelVelocityEst], b[Output::kRelVelocityEst]);
  EXPECT_NE(a[Output::kPosition], c[Output::kPosition]);
}

TEST(Batch, ResultsDoNotDependOnTheThreadCount) {
  std::vector<SimulationParams> runs(6);
  for (std::size_t i = 0; i < runs.size(); ++i) {
    runs[i].duration_s = 2;
    runs[i].noise.gyro_std_rad_s = 0.01;
    runs[i].noise.pixel_std_px = 0.7;
    runs[i].noise.seed = 7;
    runs[i].stream = i;  // run i's noise comes from (seed, i)
  }
  std::vector<Trajectory> one, two, many;
  simulate_batch(runs, one, 1);
  simulate_batch(runs, two, 2);
  simulate_batch(runs, many, 0);
  ASSERT_EQ(one.size(), runs.size());
  for (std::size_t i = 0; i < runs.size(); ++i) {
    EXPECT_EQ(one[i].status, Status::kOk);
    EXPECT_EQ(one[i][Output::kPosition], two[i][Output::kPosition]) << i;
    EXPECT_EQ(one[i][Output::kPosition], many[i][Output::kPosition]) << i;
    Trajectory alone;
    simulate(runs[i], alone);
    EXPECT_EQ(alone[Output::kPosition], one[i][Output::kPosition]) << i;  // a run replays on its own
  }
  EXPECT_NE(one[0][Output::kPosition], one[1][Output::kPosition]);  // distinct streams, distinct noise
}

TEST(Batch, EmptyBatchAndMoreThreadsThanRuns) {
  std::vector<Trajectory> out(3);
  simulate_batch({}, out, 4);
  EXPECT_TRUE(out.empty());
  std::vector<SimulationParams> runs(1);
  runs[0].duration_s = 0.5;
  simulate_batch(runs, out, 8);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].status, Status::kOk);
}

}  // namespace
}  // namespace uavtrack
