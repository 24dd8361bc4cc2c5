// Virtual-camera reprojection (paper eq. (7), docs/model.md §4.1), its Jacobians and the exact
// virtual optic flow.

#include <cmath>
#include <limits>

#include "test_util.hpp"

namespace uavtrack {
namespace {

using test::kPi;
using test::matrices_close;
using test::matrices_near;

constexpr Scalar kNaN = std::numeric_limits<Scalar>::quiet_NaN();

// A scene of 11 points: both paper targets (on the ground) and one point 0.3 m above it.
Points3 scene() {
  const Points3 rect = test::rectangle_target(), irr = test::irregular_target();
  Points3 P(11, 3);
  P << rect, irr, Vec3(0.05, -0.1, -0.3).transpose();
  return P;
}

// Reference virtual features computed from the scene, not from pixels: the point in V is
// p_V = R_psi^T (P - xi), and vp = f (p_V.x, p_V.y) / p_V.z (centred).
Points2 reference_virtual(const Camera& camera, const Points3& P, const Vec3& xi, Scalar yaw) {
  Points2 v(P.rows(), 2);
  for (Eigen::Index k = 0; k < P.rows(); ++k) {
    const Vec3 p_V = yaw_rotation(yaw).transpose() * (P.row(k).transpose() - xi);
    v.row(k) = (camera.focal_px / p_V.z() * p_V.head<2>()).transpose();
  }
  return v;
}

Points2 virtual_from_pose(const Camera& camera, const CameraPose& pose, const Points3& P) {
  ImageMeasurement m;
  EXPECT_EQ(observe(camera, pose, P, Points3::Zero(P.rows(), 3), m), Status::kOk);
  EXPECT_EQ(m.visible_count, P.rows());
  Points2 v;
  EXPECT_EQ(reproject_features(camera, m.px, pose.rpy.x(), pose.rpy.y(), v), Status::kOk);
  return v;
}

TEST(VirtualCamera, FeaturesAreInvariantToRollAndPitch) {
  std::mt19937 rng(test::kSeed);
  const Camera camera;
  const Points3 P = scene();
  for (int i = 0; i < 20; ++i) {
    CameraPose pose = test::random_pose(rng);
    const Points2 reference = reference_virtual(camera, P, pose.position_I, pose.rpy.z());
    // The level camera rotated by yaw sees the virtual image directly (minus the centre).
    CameraPose level = pose;
    level.rpy.head<2>().setZero();
    ImageMeasurement m;
    ASSERT_EQ(observe(camera, level, P, Points3::Zero(P.rows(), 3), m), Status::kOk);
    const Points2 level_centred = m.px.rowwise() - Vec2(camera.u0_px, camera.n0_px).transpose();
    EXPECT_TRUE(matrices_close(level_centred, reference, 1e-12, 1e-11));
    for (int j = 0; j < 10; ++j) {
      pose.rpy.head<2>() = Vec2(test::uniform(rng, -0.35, 0.35), test::uniform(rng, -0.35, 0.35));
      // Virtual features of different roll/pitch agree to rounding (~1e-13 px).
      EXPECT_TRUE(matrices_close(virtual_from_pose(camera, pose, P), reference, 1e-12, 1e-11))
          << "rpy = " << pose.rpy.transpose();
    }
  }
}

TEST(VirtualCamera, LevelCameraIsTheIdentityMapMinusTheCentre) {
  const Camera camera;
  Vec2 v;
  ASSERT_EQ(reproject_to_virtual(camera, Vec2(100, 30), 0, 0, v), Status::kOk);
  EXPECT_TRUE(matrices_near(v, Vec2(20, -30), 1e-13));
}

TEST(VirtualCamera, BothOverloadsAndTheBatchAgree) {
  std::mt19937 rng(test::kSeed);
  const Camera camera;
  for (int i = 0; i < 50; ++i) {
    const Scalar roll = test::uniform(rng, -0.6, 0.6), pitch = test::uniform(rng, -0.6, 0.6);
    Points2 px(5, 2);
    for (int k = 0; k < 5; ++k) px.row(k) << test::uniform(rng, 0, 160), test::uniform(rng, 0, 120);
    Points2 batch;
    ASSERT_EQ(reproject_features(camera, px, roll, pitch, batch), Status::kOk);
    ASSERT_EQ(batch.rows(), 5);
    for (int k = 0; k < 5; ++k) {
      Vec2 v;
      VirtualProjection proj;
      ASSERT_EQ(reproject_to_virtual(camera, px.row(k).transpose(), roll, pitch, v), Status::kOk);
      ASSERT_EQ(reproject_to_virtual(camera, px.row(k).transpose(), roll, pitch, proj),
                Status::kOk);
      EXPECT_TRUE(matrices_close(proj.v_px, v, 1e-14, 1e-13));
      EXPECT_TRUE(matrices_close(batch.row(k).transpose(), v, 1e-14, 1e-13));
    }
  }
}

TEST(VirtualCamera, JacobiansMatchFiniteDifferences) {
  std::mt19937 rng(test::kSeed);
  Camera camera;
  camera.u0_px = 78.5;  // an off-centre principal point exercises p~ = px - centre
  const Scalar eps_px = 1e-3;    // px; the map is nearly affine: rounding 1e-16 * 1e2 / 1e-3
  const Scalar eps_rad = 1e-6;   // rad; truncation eps^2 |v'''| ~ 1e-12 * 1e3, rounding ~ 1e-8
  for (int i = 0; i < 100; ++i) {
    const Scalar roll = test::uniform(rng, -0.6, 0.6), pitch = test::uniform(rng, -0.6, 0.6);
    const Vec2 px(test::uniform(rng, -20, 180), test::uniform(rng, -20, 140));
    VirtualProjection proj;
    ASSERT_EQ(reproject_to_virtual(camera, px, roll, pitch, proj), Status::kOk);
    auto v_at = [&](const Vec2& p, Scalar r, Scalar q) {
      Vec2 v;
      EXPECT_EQ(reproject_to_virtual(camera, p, r, q, v), Status::kOk);
      return v;
    };
    Mat2 fd_px, fd_rp;
    for (int j = 0; j < 2; ++j) {
      fd_px.col(j) = (v_at(px + eps_px * Vec2::Unit(j), roll, pitch) -
                      v_at(px - eps_px * Vec2::Unit(j), roll, pitch)) / (2 * eps_px);
    }
    fd_rp.col(0) = (v_at(px, roll + eps_rad, pitch) - v_at(px, roll - eps_rad, pitch)) /
                   (2 * eps_rad);
    fd_rp.col(1) = (v_at(px, roll, pitch + eps_rad) - v_at(px, roll, pitch - eps_rad)) /
                   (2 * eps_rad);
    EXPECT_TRUE(matrices_close(proj.J_v_px, fd_px, 1e-7, 1e-8)) << "case " << i;
    EXPECT_TRUE(matrices_close(proj.J_v_rp, fd_rp, 1e-7, 1e-6)) << "case " << i;
  }
}

TEST(VirtualCamera, VirtualFeatureVelocitiesMatchFiniteDifferenceAlongTrueMotion) {
  // The UAV translates and turns (constant v and body rates) above a target that translates
  // on the ground; the virtual features along that motion are reprojected from the imaged
  // pixels with the attitude at each instant.
  std::mt19937 rng(test::kSeed);
  const Camera camera;
  const Points3 P = scene();
  const Scalar dt = 1e-5;  // s; see ObservedOpticFlowMatchesFiniteDifferenceAlongTrueMotion
  for (int i = 0; i < 50; ++i) {
    const CameraPose pose = test::random_pose(rng);
    const Vec3 target_velocity(test::uniform(rng, -1, 1), test::uniform(rng, -1, 1), 0);
    const Points3 Pdot = test::constant_rows(P.rows(), target_velocity);
    ImageMeasurement m;
    ASSERT_EQ(observe(camera, pose, P, Pdot, m), Status::kOk);
    Points2 v_px, v_px_rate;
    int bad = -7;
    ASSERT_EQ(virtual_feature_velocities(camera, m.px, m.px_rate, pose.rpy, pose.omega_B, v_px,
                                         v_px_rate, &bad),
              Status::kOk);
    EXPECT_EQ(bad, -7);  // untouched on success
    EXPECT_TRUE(matrices_close(v_px, reference_virtual(camera, P, pose.position_I, pose.rpy.z()),
                               1e-12, 1e-11));
    const Points2 fd = test::central_difference(
        [&](Scalar t) { return virtual_from_pose(camera, test::pose_at(pose, t),
                                                 test::points_at(P, Pdot, t)); },
        dt);
    EXPECT_TRUE(matrices_close(v_px_rate, fd, 1e-7, 1e-6)) << "case " << i;
  }
}

TEST(VirtualCamera, PureTiltingLeavesVirtualFeaturesStill) {
  // Roll and pitch rates with zero yaw rate and no translation: the virtual image is fixed,
  // although the real pixels move fast.
  const Camera camera;
  CameraPose pose;
  pose.position_I = Vec3(0.4, -0.3, -2.5);
  pose.rpy = Vec3(0.2, -0.15, 0.7);
  pose.omega_B = body_rates_from_euler_rates(pose.rpy, Vec3(0.8, -0.6, 0));
  const Points3 P = test::irregular_target();
  ImageMeasurement m;
  ASSERT_EQ(observe(camera, pose, P, Points3::Zero(P.rows(), 3), m), Status::kOk);
  EXPECT_GT(m.px_rate.cwiseAbs().maxCoeff(), 50.0);
  Points2 v_px, v_px_rate;
  ASSERT_EQ(virtual_feature_velocities(camera, m.px, m.px_rate, pose.rpy, pose.omega_B, v_px,
                                       v_px_rate),
            Status::kOk);
  EXPECT_TRUE(matrices_near(v_px_rate, Points2::Zero(P.rows(), 2), 1e-11));
}

TEST(VirtualCamera, RayAboveTheHorizonIsBehindTheVirtualCamera) {
  // Pitched up by 1.3 rad, the right edge of the image (u = 160) looks above the horizon:
  // q3 = -sin(1.3) 80 + cos(1.3) 213 < 0.
  const Camera camera;
  const Points2 px = test::points2({Vec2(80, 60), Vec2(60, 70), Vec2(160, 60), Vec2(70, 60)});
  const Scalar roll = 0, pitch = 1.3;
  Vec2 v(-7, -7);
  EXPECT_EQ(reproject_to_virtual(camera, Vec2(160, 60), roll, pitch, v), Status::kBehindCamera);
  VirtualProjection proj;
  EXPECT_EQ(reproject_to_virtual(camera, Vec2(160, 60), roll, pitch, proj), Status::kBehindCamera);
  Points2 v_px, v_px_rate;
  int bad = -1;
  EXPECT_EQ(reproject_features(camera, px, roll, pitch, v_px, &bad), Status::kBehindCamera);
  EXPECT_EQ(bad, 2);
  EXPECT_EQ(reproject_features(camera, px, roll, pitch, v_px), Status::kBehindCamera);  // no index
  bad = -1;
  EXPECT_EQ(virtual_feature_velocities(camera, px, Points2::Zero(4, 2), Vec3(roll, pitch, 0),
                                       Vec3::Zero(), v_px, v_px_rate, &bad),
            Status::kBehindCamera);
  EXPECT_EQ(bad, 2);
  // A ray exactly on the horizon (q3 = 0) is not in front either.
  const Scalar pitch_horizon = std::atan2(213.0, 80.0);
  EXPECT_EQ(reproject_to_virtual(camera, Vec2(160, 60), 0, pitch_horizon + 1e-12, v),
            Status::kBehindCamera);
  EXPECT_EQ(reproject_to_virtual(camera, Vec2(160, 60), 0, pitch_horizon - 1e-3, v), Status::kOk);
}

TEST(VirtualCamera, NonFiniteInputsNameTheRow) {
  const Camera camera;
  Points2 px = test::points2({Vec2(80, 60), Vec2(60, 70), Vec2(90, 50)});
  Points2 rate = Points2::Zero(3, 2);
  Points2 v_px, v_px_rate;
  int bad = -1;
  px(1, 0) = kNaN;
  EXPECT_EQ(reproject_features(camera, px, 0.1, 0.1, v_px, &bad), Status::kNonFinite);
  EXPECT_EQ(bad, 1);
  bad = -1;
  EXPECT_EQ(virtual_feature_velocities(camera, px, rate, Vec3(0.1, 0.1, 0), Vec3::Zero(), v_px,
                                       v_px_rate, &bad),
            Status::kNonFinite);
  EXPECT_EQ(bad, 1);
  px(1, 0) = 60;
  rate(2, 1) = kNaN;
  bad = -1;
  EXPECT_EQ(virtual_feature_velocities(camera, px, rate, Vec3(0.1, 0.1, 0), Vec3::Zero(), v_px,
                                       v_px_rate, &bad),
            Status::kNonFinite);
  EXPECT_EQ(bad, 2);
  EXPECT_EQ(reproject_features(camera, px, kNaN, 0.1, v_px, &bad), Status::kNonFinite);
  EXPECT_EQ(virtual_feature_velocities(camera, px, Points2::Zero(3, 2), Vec3(0.1, kNaN, 0),
                                       Vec3::Zero(), v_px, v_px_rate),
            Status::kNonFinite);
  EXPECT_EQ(virtual_feature_velocities(camera, px, Points2::Zero(3, 2), Vec3(0.1, 0.1, 0),
                                       Vec3(kNaN, 0, 0), v_px, v_px_rate),
            Status::kNonFinite);
}

TEST(VirtualCamera, SingleFeatureOverloadsReportNonFiniteInputs) {
  // Header: both overloads return "kNonFinite on NaN/inf input" -- for the angles too.
  const Camera camera;
  Vec2 v;
  VirtualProjection proj;
  EXPECT_EQ(reproject_to_virtual(camera, Vec2(kNaN, 60), 0.1, 0.1, v), Status::kNonFinite);
  EXPECT_EQ(reproject_to_virtual(camera, Vec2(kNaN, 60), 0.1, 0.1, proj), Status::kNonFinite);
  EXPECT_EQ(reproject_to_virtual(camera, Vec2(80, 60), kNaN, 0.1, proj), Status::kNonFinite);
  EXPECT_EQ(reproject_to_virtual(camera, Vec2(80, 60), 0.1, kNaN, proj), Status::kNonFinite);
  EXPECT_EQ(reproject_to_virtual(camera, Vec2(80, 60), kNaN, 0.1, v), Status::kNonFinite);
  EXPECT_EQ(reproject_to_virtual(camera, Vec2(80, 60), 0.1, kNaN, v), Status::kNonFinite);
}

TEST(VirtualCamera, VirtualFeatureVelocitiesStatuses) {
  const Camera camera;
  const Points2 px = test::points2({Vec2(80, 60), Vec2(60, 70), Vec2(90, 50)});
  Points2 v_px, v_px_rate;
  EXPECT_EQ(virtual_feature_velocities(camera, px, Points2::Zero(2, 2), Vec3(0.1, 0.1, 0),
                                       Vec3::Zero(), v_px, v_px_rate),
            Status::kInvalidArgument);
  EXPECT_EQ(virtual_feature_velocities(camera, px, Points2::Zero(3, 2), Vec3(0.1, kPi / 2, 0),
                                       Vec3(0.1, 0.2, 0.3), v_px, v_px_rate),
            Status::kSingularAttitude);
  EXPECT_EQ(virtual_feature_velocities(camera, px, Points2::Zero(3, 2), Vec3(0.1, -kPi / 2, 0),
                                       Vec3::Zero(), v_px, v_px_rate),
            Status::kSingularAttitude);
}

}  // namespace
}  // namespace uavtrack
