// The steppable Simulator: frame by frame it reproduces simulate() bit for bit, it takes frames
// from outside, and a run can be cancelled, limited in memory and restricted to some outputs.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>

#include "uavtrack/scenario_schema.hpp"
#include "uavtrack/simulator.hpp"

namespace uavtrack {
namespace {

SimulationParams noisy_hover(Scalar duration_s) {
  SimulationParams p;
  p.duration_s = duration_s;
  p.noise.pixel_std_px = Scalar(0.7071);
  p.noise.flow_std_px_s = Scalar(0.7071);
  p.noise.gyro_std_rad_s = Scalar(0.01);
  p.noise.seed = 3;
  p.faults.camera_latency_s = Scalar(0.023);
  return p;
}

// Bit for bit, NaN included.
bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() &&
         std::equal(a.begin(), a.end(), b.begin(), [](double x, double y) { return x == y || (x != x && y != y); });
}

void expect_same(const Trajectory& a, const Trajectory& b) {
  ASSERT_EQ(a.samples, b.samples);
  for (const OutputSpec& spec : output_specs()) {
    EXPECT_TRUE(same_bits(a[spec.id], b[spec.id])) << spec.name;
    EXPECT_EQ(a.flags(spec.id), b.flags(spec.id)) << spec.name;
  }
  EXPECT_EQ(a.status, b.status);
  ASSERT_EQ(a.events.size(), b.events.size());
}

TEST(Simulator, ExternalFramesEqualToTheSensorModelsReproduceSimulate) {
  const SimulationParams p = noisy_hover(5);
  Trajectory whole;
  simulate(p, whole);
  Simulator sim(p);
  int frames = 0;
  while (true) {
    sim.advance();
    if (sim.finished()) break;
    ASSERT_TRUE(sim.awaiting_frame());
    const VisionInput frame = sim.sensor_frame();  // a copy, handed in as if from outside
    ASSERT_EQ(sim.submit_frame(frame), Status::kOk);
    ++frames;
  }
  EXPECT_EQ(frames, 501);  // 100 Hz for 5 s, both ends included
  expect_same(sim.take_trajectory(), whole);
}

TEST(Simulator, SubmitOutsideACameraInstantIsRefused) {
  Simulator sim(noisy_hover(1));
  VisionInput frame;
  EXPECT_EQ(sim.submit_frame(frame), Status::kInvalidArgument);
  sim.advance();
  ASSERT_TRUE(sim.awaiting_frame());
  frame = sim.sensor_frame();
  frame.features_px.conservativeResize(3, 2);  // wrong row count
  EXPECT_EQ(sim.submit_frame(frame), Status::kInvalidArgument);
  EXPECT_EQ(sim.skip_frame(), Status::kOk);
  EXPECT_FALSE(sim.awaiting_frame());
}

TEST(Simulator, SkippedFramesHoldTheCommand) {
  Simulator sim(noisy_hover(1));
  sim.advance();
  ASSERT_EQ(sim.submit_sensor_frame(), Status::kOk);
  const PositionCommand first = sim.command();
  for (int i = 0; i < 5; ++i) {
    sim.advance();
    ASSERT_EQ(sim.skip_frame(), Status::kOk);
    EXPECT_EQ(sim.command().thrust_N, first.thrust_N);
  }
}

TEST(Simulator, CancelFlagStopsTheRun) {
  std::atomic<bool> cancel{true};
  Trajectory tr;
  simulate(noisy_hover(100), tr, all_outputs(), &cancel);
  EXPECT_EQ(tr.status, Status::kCancelled);
  EXPECT_LT(tr.samples, 2u);
}

TEST(Simulator, RecordsOnlyTheOutputsAskedFor) {
  OutputSet some;
  some.set(static_cast<std::size_t>(Output::kPosition));
  Trajectory tr, all;
  simulate(noisy_hover(2), tr, some);
  simulate(noisy_hover(2), all);
  EXPECT_EQ(tr[Output::kPosition], all[Output::kPosition]);
  EXPECT_EQ(tr[Output::kT].size(), tr.samples);  // time is always recorded
  EXPECT_TRUE(tr[Output::kThrust].empty());
  EXPECT_TRUE(tr.flags(Output::kTrackingMode).empty());
}

TEST(Simulator, EventLogIsReservedForOneEventPerFrame) {
  // Regression: a reserve of 64 events reallocated in a run with 73.
  SimulationParams p;
  p.duration_s = 3;
  Simulator sim(p);
  EXPECT_GE(sim.trajectory().events.capacity(), 301u);
}

TEST(SimulationParams, MemoryEstimateRefusesHugeRecordings) {
  SimulationParams p;
  p.duration_s = 5e5;  // about 25 GB recorded at 100 Hz
  const Check c = p.validate();
  EXPECT_FALSE(c.ok());
  EXPECT_STREQ(c.field, "duration_s");
  p.record_memory_limit_mb = 1e6;
  EXPECT_TRUE(p.validate().ok());
  EXPECT_GT(p.estimated_record_bytes(), 2e10);
}

TEST(SimulationParams, DurationBelowOneCameraPeriodIsRefused) {
  SimulationParams p;
  p.duration_s = 1e-9;
  EXPECT_FALSE(p.validate().ok());
}

TEST(ScenarioSchema, EveryFieldMapsBackFromItsCheck) {
  for (const ScenarioField* f = scenario_fields_begin(); f != scenario_fields_end(); ++f) {
    Check c;
    c.scope = f->scope;
    c.field = f->name;
    const ScenarioField* back = scenario_field_for_check(c);
    ASSERT_NE(back, nullptr) << f->key;
    // The switching key names the position loop's member; both loops share it.
    EXPECT_STREQ(back->key, f->key);
    EXPECT_EQ(find_scenario_field(f->key), f);
  }
}

}  // namespace
}  // namespace uavtrack
