// The visibility-aware outer loop (visibility.hpp, docs/model.md §10): its prediction of the
// real image at a tilt is exact, and with the target centred it is the paper's law.
#include <gtest/gtest.h>

#include <cmath>

#include "uavtrack/camera.hpp"
#include "uavtrack/controller.hpp"
#include "uavtrack/virtual_camera.hpp"
#include "uavtrack/visibility.hpp"

namespace uavtrack {
namespace {

Points3 rectangle() {
  Points3 P(4, 3);
  P << Scalar(0.2), Scalar(0.25), 0, Scalar(-0.2), Scalar(0.25), 0, Scalar(-0.2), Scalar(-0.25), 0, Scalar(0.2),
      Scalar(-0.25), 0;
  return P;
}

// The image of the rectangle at a pose: exact pixels and flow.
ImageMeasurement image_at(const Camera& camera, const Vec3& position, const Vec3& rpy) {
  CameraPose pose;
  pose.position_I = position;
  pose.rpy = rpy;
  ImageMeasurement m;
  EXPECT_EQ(observe(camera, pose, rectangle(), Points3::Zero(4, 3), m), Status::kOk);
  return m;
}

TEST(Visibility, PredictedImageAtATiltIsTheImageSeenAtThatTilt) {
  Camera camera;
  const Vec3 position(Scalar(0.3), Scalar(-0.2), Scalar(-2.5));
  const Scalar yaw = Scalar(0.4);
  // The virtual features seen at one attitude ...
  const Vec3 now(Scalar(0.05), Scalar(-0.08), yaw);
  const ImageMeasurement m = image_at(camera, position, now);
  Points2 v_px;
  ASSERT_EQ(reproject_features(camera, m.px, now.x(), now.y(), v_px), Status::kOk);
  // ... predict the real image at another roll and pitch (same position and yaw).
  for (const Vec3& tilt : {Vec3(Scalar(0.2), Scalar(-0.1), yaw), Vec3(Scalar(-0.3), Scalar(0.25), yaw)}) {
    const ImageMeasurement truth = image_at(camera, position, tilt);
    const Vec3 b(std::cos(tilt.x()) * std::sin(tilt.y()), -std::sin(tilt.x()), std::cos(tilt.x()) * std::cos(tilt.y()));
    // The violation against a margin equal to the image box tells how far the worst feature is
    // from the edges: compare with the truth's own extremes.
    Scalar worst_truth = -1e9;
    for (Eigen::Index k = 0; k < 4; ++k) {
      const Scalar u = truth.px(k, 0), n = truth.px(k, 1);
      worst_truth = std::max({worst_truth, -u, u - camera.width_px, -n, n - camera.height_px});
    }
    EXPECT_NEAR(view_violation_px(camera, v_px, b, 0), worst_truth, 1e-9);
  }
}

TEST(Visibility, CentredTargetGivesExactlyThePaperLaw) {
  ControllerParams paper;
  ControllerParams in_view = paper;
  in_view.view.keep_in_view = true;
  const ImageMeasurement m = image_at(paper.camera, Vec3(Scalar(0.02), Scalar(-0.01), Scalar(-1.7)), Vec3::Zero());
  VisionInput in;
  in.features_px = m.px;
  in.flow_px = m.px_rate;
  in.height_m = Scalar(1.7);
  OuterLoopResult a, b;
  ASSERT_EQ(outer_loop_step(paper, in, a), Status::kOk);
  ASSERT_EQ(outer_loop_step(in_view, in, b), Status::kOk);
  EXPECT_EQ(a.command.thrust_N, b.command.thrust_N);
  EXPECT_EQ(a.command.attitude_rad, b.command.attitude_rad);
  EXPECT_EQ(b.command.view_scale, 1);
}

TEST(Visibility, AnApproachThatWouldPushTheTargetOutIsScaledDown) {
  ControllerParams params;
  params.view.keep_in_view = true;
  params.view.margin_px = 10;
  // The target near the image's forward edge, 2 m ahead: the paper's law tilts toward it and
  // the camera away from it.
  const Vec3 position(Scalar(-0.55), 0, Scalar(-2.0));
  const ImageMeasurement m = image_at(params.camera, position, Vec3::Zero());
  VisionInput in;
  in.features_px = m.px;
  in.flow_px = m.px_rate;
  in.height_m = Scalar(2.0);
  OuterLoopResult out, paper;
  ASSERT_EQ(outer_loop_step(params, in, out), Status::kOk);
  ControllerParams plain = params;
  plain.view.keep_in_view = false;
  ASSERT_EQ(outer_loop_step(plain, in, paper), Status::kOk);
  EXPECT_LT(out.command.view_scale, 1);
  EXPECT_LT(std::abs(out.command.attitude_rad.y()), std::abs(paper.command.attitude_rad.y()));
  // The commanded tilt keeps every predicted feature inside the margin (or no further out than now).
  Points2 v_px;
  ASSERT_EQ(reproject_features(params.camera, m.px, 0, 0, v_px), Status::kOk);
  const Vec3 cmd = out.command.attitude_rad;
  const Vec3 b(std::cos(cmd.x()) * std::sin(cmd.y()), -std::sin(cmd.x()), std::cos(cmd.x()) * std::cos(cmd.y()));
  const Scalar now = view_violation_px(params.camera, v_px, Vec3::UnitZ(), params.view.margin_px);
  EXPECT_LE(view_violation_px(params.camera, v_px, b, params.view.margin_px), std::max(now, Scalar(0)) + 1e-6);
}

}  // namespace
}  // namespace uavtrack
