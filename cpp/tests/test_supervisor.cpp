// The supervisor's state machine, one test per transition of the table in supervisor.hpp
// (docs/model.md §13), and its gates, in the style of PX4's per-case controller tests.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "uavtrack/camera.hpp"
#include "uavtrack/supervisor.hpp"

namespace uavtrack {
namespace {

constexpr Scalar kDt = Scalar(0.01);  // 100 Hz camera
constexpr Scalar kNaN = std::numeric_limits<Scalar>::quiet_NaN();

// ---- The transition function, row by row. ----

TEST(NextMode, SearchSeenNeverTrackedAcquiresAndLogsUnlessFirstFrame) {
  Transition t = next_mode(TrackingMode::kSearch, FrameEvent::kTargetSeen, false, false, false);
  EXPECT_EQ(t.to, TrackingMode::kTracking);
  EXPECT_TRUE(t.logs_event);
  EXPECT_EQ(t.event, EventKind::kTargetAcquired);
  t = next_mode(TrackingMode::kSearch, FrameEvent::kTargetSeen, false, true, false);
  EXPECT_EQ(t.to, TrackingMode::kTracking);
  EXPECT_FALSE(t.logs_event);  // seen on the very first frame: nothing was searched for
}

TEST(NextMode, SearchSeenAfterTrackingReacquires) {
  const Transition t = next_mode(TrackingMode::kSearch, FrameEvent::kTargetSeen, true, false, true);
  EXPECT_EQ(t.to, TrackingMode::kTracking);
  EXPECT_TRUE(t.logs_event);
  EXPECT_EQ(t.event, EventKind::kTargetReacquired);
}

TEST(NextMode, SearchMissingStaysInSearch) {
  for (bool ever : {false, true}) {
    const Transition t = next_mode(TrackingMode::kSearch, FrameEvent::kTargetMissing, ever, false, true);
    EXPECT_EQ(t.to, TrackingMode::kSearch);
    EXPECT_FALSE(t.logs_event);
  }
}

TEST(NextMode, TrackingSeenStaysTracking) {
  const Transition t = next_mode(TrackingMode::kTracking, FrameEvent::kTargetSeen, true, false, false);
  EXPECT_EQ(t.to, TrackingMode::kTracking);
  EXPECT_FALSE(t.logs_event);
}

TEST(NextMode, TrackingMissingLosesIntoHoldOrStraightToSearch) {
  Transition t = next_mode(TrackingMode::kTracking, FrameEvent::kTargetMissing, true, false, false);
  EXPECT_EQ(t.to, TrackingMode::kHold);
  EXPECT_TRUE(t.logs_event);
  EXPECT_EQ(t.event, EventKind::kTargetLost);
  t = next_mode(TrackingMode::kTracking, FrameEvent::kTargetMissing, true, false, true);  // hold_time_s = 0
  EXPECT_EQ(t.to, TrackingMode::kSearch);
  EXPECT_EQ(t.event, EventKind::kTargetLost);
}

TEST(NextMode, HoldSeenReacquires) {
  const Transition t = next_mode(TrackingMode::kHold, FrameEvent::kTargetSeen, true, false, false);
  EXPECT_EQ(t.to, TrackingMode::kTracking);
  EXPECT_TRUE(t.logs_event);
  EXPECT_EQ(t.event, EventKind::kTargetReacquired);
}

TEST(NextMode, HoldMissingStaysUntilTheHoldTimeThenSearches) {
  Transition t = next_mode(TrackingMode::kHold, FrameEvent::kTargetMissing, true, false, false);
  EXPECT_EQ(t.to, TrackingMode::kHold);
  EXPECT_FALSE(t.logs_event);
  t = next_mode(TrackingMode::kHold, FrameEvent::kTargetMissing, true, false, true);
  EXPECT_EQ(t.to, TrackingMode::kSearch);
  EXPECT_FALSE(t.logs_event);
}

// ---- supervised_outer_step through the transitions. ----

class SupervisorTest : public ::testing::Test {
 protected:
  SupervisorTest() {
    params.camera.enforce_fov = true;
    pose.position_I = Vec3(Scalar(0.05), Scalar(0.02), Scalar(-1.7));
  }

  // The paper's rectangle seen from `pose` (exact features and flow).
  VisionInput frame() const {
    Points3 P(4, 3), V = Points3::Zero(4, 3);
    P << Scalar(0.2), Scalar(0.25), 0, Scalar(-0.2), Scalar(0.25), 0, Scalar(-0.2), Scalar(-0.25), 0,
        Scalar(0.2), Scalar(-0.25), 0;
    ImageMeasurement m;
    EXPECT_EQ(observe(params.camera, pose, P, V, m), Status::kOk);
    VisionInput in;
    in.features_px = m.px;
    in.flow_px = m.px_rate;
    in.rpy = pose.rpy;
    in.omega_B = pose.omega_B;
    in.height_m = -pose.position_I.z();
    return in;
  }
  VisionInput empty_frame() const {
    VisionInput in = frame();
    in.features_px.setConstant(kNaN);
    in.flow_px.setConstant(kNaN);
    return in;
  }
  Status step(const VisionInput& in) { return supervised_outer_step(params, sp, in, kDt, state, out, report); }

  ControllerParams params;
  SupervisorParams sp;
  SupervisorState state;
  OuterLoopResult out;
  SupervisorReport report;
  CameraPose pose;
};

TEST_F(SupervisorTest, StartsInSearchAndTracksOnTheFirstFrameWithoutAnEvent) {
  EXPECT_EQ(state.mode, TrackingMode::kSearch);
  ASSERT_EQ(step(frame()), Status::kOk);
  EXPECT_EQ(state.mode, TrackingMode::kTracking);
  EXPECT_EQ(report.frame, FrameEvent::kTargetSeen);
  EXPECT_FALSE(report.logs_event);
  EXPECT_EQ(report.features_used, 4);
  // The command is the outer loop's.
  EXPECT_EQ(state.command.thrust_N, out.command.thrust_N);
}

TEST_F(SupervisorTest, AcquiresAfterSearchingFromTheStart) {
  ASSERT_EQ(step(empty_frame()), Status::kOk);
  EXPECT_EQ(state.mode, TrackingMode::kSearch);
  // Search flies level at the yaw set-point and climbs.
  EXPECT_EQ(state.command.attitude_rad.x(), 0);
  EXPECT_EQ(state.command.attitude_rad.y(), 0);
  EXPECT_EQ(state.command.attitude_rad.z(), params.position.yaw_setpoint_rad);
  EXPECT_GT(state.command.thrust_N, params.position.nominal_mass_kg * kGravity);
  ASSERT_EQ(step(frame()), Status::kOk);
  EXPECT_EQ(state.mode, TrackingMode::kTracking);
  EXPECT_TRUE(report.logs_event);
  EXPECT_EQ(report.event, EventKind::kTargetAcquired);
}

TEST_F(SupervisorTest, LosesIntoHoldFliesTheLastEstimateThenSearches) {
  ASSERT_EQ(step(frame()), Status::kOk);
  const Vec3 last_xi = out.metrology.delta_xi_I;
  ASSERT_EQ(step(empty_frame()), Status::kOk);
  EXPECT_EQ(state.mode, TrackingMode::kHold);
  EXPECT_TRUE(report.logs_event);
  EXPECT_EQ(report.event, EventKind::kTargetLost);
  EXPECT_EQ(report.position_status, Status::kOk);
  // Hold: the position loop on the last position error with zero velocity error.
  PositionCommand expected;
  ASSERT_EQ(position_loop(params.position, last_xi, Vec3::Zero(), expected), Status::kOk);
  EXPECT_EQ(state.command.thrust_N, expected.thrust_N);
  EXPECT_EQ(state.command.attitude_rad, expected.attitude_rad);
  // Frames without the target until hold_time_s has passed: hold, then search.
  const int hold_frames = static_cast<int>(std::lround(sp.hold_time_s / kDt));
  for (int i = 1; i < hold_frames; ++i) {
    ASSERT_EQ(step(empty_frame()), Status::kOk);
    EXPECT_EQ(state.mode, TrackingMode::kHold) << i;
  }
  ASSERT_EQ(step(empty_frame()), Status::kOk);
  EXPECT_EQ(state.mode, TrackingMode::kSearch);
  EXPECT_FALSE(report.logs_event);
}

TEST_F(SupervisorTest, ZeroHoldTimeGoesStraightToSearch) {
  sp.hold_time_s = 0;
  ASSERT_EQ(step(frame()), Status::kOk);
  ASSERT_EQ(step(empty_frame()), Status::kOk);
  EXPECT_EQ(state.mode, TrackingMode::kSearch);
  EXPECT_EQ(report.event, EventKind::kTargetLost);
}

TEST_F(SupervisorTest, ReacquiresFromHoldAndFromSearch) {
  ASSERT_EQ(step(frame()), Status::kOk);
  ASSERT_EQ(step(empty_frame()), Status::kOk);
  ASSERT_EQ(state.mode, TrackingMode::kHold);
  ASSERT_EQ(step(frame()), Status::kOk);
  EXPECT_EQ(state.mode, TrackingMode::kTracking);
  EXPECT_EQ(report.event, EventKind::kTargetReacquired);
  for (int i = 0; i < 60; ++i) ASSERT_EQ(step(empty_frame()), Status::kOk);
  ASSERT_EQ(state.mode, TrackingMode::kSearch);
  ASSERT_EQ(step(frame()), Status::kOk);
  EXPECT_EQ(state.mode, TrackingMode::kTracking);
  EXPECT_TRUE(report.logs_event);
  EXPECT_EQ(report.event, EventKind::kTargetReacquired);
}

TEST_F(SupervisorTest, TrackingGoesOnWithThreeFeaturesButReacquisitionNeedsAll) {
  ASSERT_EQ(step(frame()), Status::kOk);
  VisionInput three = frame();
  three.features_px.row(2).setConstant(kNaN);
  ASSERT_EQ(step(three), Status::kOk);
  EXPECT_EQ(state.mode, TrackingMode::kTracking);
  EXPECT_EQ(report.features_used, 3);
  EXPECT_EQ(report.features_rejected, 1);
  ASSERT_EQ(step(empty_frame()), Status::kOk);
  ASSERT_EQ(state.mode, TrackingMode::kHold);
  ASSERT_EQ(step(three), Status::kOk);
  EXPECT_EQ(state.mode, TrackingMode::kHold);  // a partial view does not take the target back
}

TEST_F(SupervisorTest, ReacquisitionNeedsTheMarginInsideTheImage) {
  ASSERT_EQ(step(empty_frame()), Status::kOk);
  pose.position_I.x() = Scalar(-0.36);  // the image shifts along u: the target near the edge
  const VisionInput near_edge = frame();
  ASSERT_GT(near_edge.features_px.col(0).maxCoeff(), params.camera.width_px - sp.reacquire_margin_px);
  ASSERT_LT(near_edge.features_px.col(0).maxCoeff(), params.camera.width_px);
  ASSERT_EQ(step(near_edge), Status::kOk);
  EXPECT_EQ(state.mode, TrackingMode::kSearch);
}

TEST_F(SupervisorTest, FeatureGatesRejectNanOutsideFastAndJumpingRows) {
  ASSERT_EQ(step(frame()), Status::kOk);
  VisionInput in = frame();
  in.features_px(0, 0) = kNaN;                                  // not finite
  ASSERT_EQ(step(in), Status::kOk);
  EXPECT_EQ(report.features_rejected, 1);
  in = frame();
  in.flow_px(1, 1) = sp.max_flow_px_s * 2;                      // absurd flow
  ASSERT_EQ(step(in), Status::kOk);
  EXPECT_EQ(report.features_rejected, 1);
  in = frame();
  in.features_px(2, 0) += sp.max_feature_jump_px * 2;            // far from its prediction
  ASSERT_EQ(step(in), Status::kOk);
  EXPECT_EQ(report.features_rejected, 1);
  in = frame();
  in.features_px(3, 0) = -sp.gate_margin_px - 1;                 // off the image
  ASSERT_EQ(step(in), Status::kOk);
  EXPECT_EQ(report.features_rejected, 1);
  EXPECT_EQ(state.mode, TrackingMode::kTracking);
}

TEST_F(SupervisorTest, AltimeterSpikeIsReplacedByThePrediction) {
  ASSERT_EQ(step(frame()), Status::kOk);
  VisionInput in = frame();
  in.height_m += 3;
  ASSERT_EQ(step(in), Status::kOk);
  EXPECT_TRUE(report.height_rejected);
  EXPECT_NEAR(state.height_m, -pose.position_I.z(), 1e-9);
  in.height_m = kNaN;
  ASSERT_EQ(step(in), Status::kOk);
  EXPECT_TRUE(report.height_rejected);
  EXPECT_EQ(state.mode, TrackingMode::kTracking);
}

TEST_F(SupervisorTest, NoAltimeterYetIsReportedAndNothingIsFlown) {
  VisionInput in = frame();
  in.height_m = kNaN;
  EXPECT_EQ(step(in), Status::kNoAltimeter);
  EXPECT_FALSE(state.has_height);
  EXPECT_FALSE(state.has_command);
  EXPECT_EQ(step(frame()), Status::kOk);  // the first plausible reading
  EXPECT_EQ(state.mode, TrackingMode::kTracking);
}

// Regression (issue: the gate locked out for good after a fast descent).
TEST(AltimeterGate, FastDescentIsFollowedAfterABoundedNumberOfRejections) {
  SupervisorParams sp;
  SupervisorState s;
  bool reset = false;
  const Scalar v = 6;  // m/s down, faster than max_height_rate_mps = 5
  Scalar h = 6;
  ASSERT_TRUE(gate_height(sp, h, kDt, s, reset));
  int accepted = 0, resets = 0;
  for (int i = 1; i <= 50; ++i) {
    h = Scalar(6) - v * kDt * static_cast<Scalar>(i);
    accepted += gate_height(sp, h, kDt, s, reset) ? 1 : 0;
    resets += reset ? 1 : 0;
  }
  EXPECT_EQ(resets, 1);
  EXPECT_GE(accepted, 50 - sp.height_reset_frames);
  EXPECT_NEAR(s.height_m, h, 1e-9);
  EXPECT_NEAR(s.climb_rate_mps, -v, 0.5);
}

TEST(AltimeterGate, NonPositivePredictionMeansNoHeightUntilAReadingIsAccepted) {
  SupervisorParams sp;
  SupervisorState s;
  bool reset = false;
  ASSERT_TRUE(gate_height(sp, Scalar(0.05), kDt, s, reset));
  s.climb_rate_mps = -20;  // a climb-rate estimate that extrapolates below the ground
  EXPECT_FALSE(gate_height(sp, kNaN, kDt, s, reset));
  EXPECT_FALSE(s.has_height);
  EXPECT_TRUE(gate_height(sp, Scalar(2.0), kDt, s, reset));  // the next sane reading is taken
  EXPECT_TRUE(s.has_height);
  EXPECT_TRUE(reset);
  EXPECT_EQ(s.height_m, Scalar(2.0));
}

}  // namespace
}  // namespace uavtrack
