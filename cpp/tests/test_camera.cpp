// The pinhole camera (paper eqs. (5)-(6), docs/model.md §3): projection, its Jacobian, the exact
// optic flow, and what observe() sees.

#include <cmath>
#include <cstring>
#include <limits>

#include "test_util.hpp"

namespace uavtrack {
namespace {

using test::matrices_close;
using test::matrices_near;

constexpr Scalar kNaN = std::numeric_limits<Scalar>::quiet_NaN();
constexpr Scalar kInf = std::numeric_limits<Scalar>::infinity();

TEST(Camera, DefaultsAreThePaperCameraAndValid) {
  const Camera camera;
  EXPECT_EQ(camera.focal_px, 213);
  EXPECT_EQ(camera.width_px, 160);
  EXPECT_EQ(camera.height_px, 120);
  EXPECT_EQ(camera.u0_px, 80);
  EXPECT_EQ(camera.n0_px, 60);
  EXPECT_FALSE(camera.enforce_fov);
  EXPECT_TRUE(camera.validate().ok());
}

TEST(Camera, ValidateNamesTheFirstBadField) {
  Camera camera;
  camera.focal_px = 0;
  Check check = camera.validate();
  EXPECT_EQ(check.status, Status::kInvalidArgument);
  EXPECT_STREQ(check.field, "focal_px");
  EXPECT_EQ(check.value, 0.0);
  camera = Camera{};
  camera.height_px = -1;
  check = camera.validate();
  EXPECT_STREQ(check.field, "height_px");
  EXPECT_EQ(check.value, -1.0);
  camera = Camera{};
  camera.n0_px = kNaN;
  EXPECT_STREQ(camera.validate().field, "n0_px");
}

TEST(Camera, ProjectMatchesEquation6) {
  std::mt19937 rng(test::kSeed);
  Camera camera;
  camera.focal_px = 250;
  camera.u0_px = 81.5;
  camera.n0_px = 59.25;
  for (int i = 0; i < 100; ++i) {
    const Vec3 p(test::uniform(rng, -3, 3), test::uniform(rng, -3, 3), test::uniform(rng, 0.1, 8));
    Vec2 px;
    ASSERT_EQ(project(camera, p, px), Status::kOk);
    EXPECT_NEAR(px.x(), 250 * p.x() / p.z() + 81.5, 1e-12);
    EXPECT_NEAR(px.y(), 250 * p.y() / p.z() + 59.25, 1e-12);
  }
  // A point on the optical axis lands on the principal point; image axis u is body x.
  Vec2 px;
  ASSERT_EQ(project(Camera{}, Vec3(0, 0, 2), px), Status::kOk);
  EXPECT_TRUE(matrices_near(px, Vec2(80, 60), 0.0));
  ASSERT_EQ(project(Camera{}, Vec3(1, 0, 213), px), Status::kOk);
  EXPECT_TRUE(matrices_near(px, Vec2(81, 60), 1e-13));
}

TEST(Camera, ProjectStatuses) {
  const Camera camera;
  const Vec2 untouched(-7, -7);
  Vec2 px = untouched;
  EXPECT_EQ(project(camera, Vec3(0.1, 0.2, 0), px), Status::kBehindCamera);
  EXPECT_EQ(project(camera, Vec3(0.1, 0.2, -1), px), Status::kBehindCamera);
  EXPECT_TRUE(matrices_near(px, untouched, 0.0));
  EXPECT_EQ(project(camera, Vec3(kNaN, 0.2, 1), px), Status::kNonFinite);
  EXPECT_EQ(project(camera, Vec3(0, 0, kNaN), px), Status::kNonFinite);
  EXPECT_EQ(project(camera, Vec3(0, kInf, 1), px), Status::kNonFinite);
  EXPECT_TRUE(matrices_near(px, untouched, 0.0));
}

TEST(Camera, CameraPointInvertsTheBodyToInertialTransform) {
  std::mt19937 rng(test::kSeed);
  for (int i = 0; i < 50; ++i) {
    const CameraPose pose = test::random_pose(rng);
    const Mat3 R = rotation_from_euler(pose.rpy);
    const Vec3 p_C = test::uniform_vec3(rng, -3, 3);
    EXPECT_TRUE(matrices_near(camera_point(pose.position_I + R * p_C, pose.position_I, R), p_C,
                              1e-14));
  }
  // Level camera 2 m above the origin: the origin is on the optical axis, 2 m ahead.
  EXPECT_TRUE(matrices_near(camera_point(Vec3::Zero(), Vec3(0, 0, -2), Mat3::Identity()),
                            Vec3(0, 0, 2), 0.0));
}

TEST(Camera, ProjectionJacobianMatchesFiniteDifferences) {
  std::mt19937 rng(test::kSeed);
  const Camera camera;
  const Scalar eps = 1e-6;  // m; truncation eps^2 f/z^3 ~ 1e-10 px/m, rounding ~ 1e-8
  for (int i = 0; i < 100; ++i) {
    const Vec3 p(test::uniform(rng, -2, 2), test::uniform(rng, -2, 2), test::uniform(rng, 0.5, 6));
    Mat23 fd;
    for (int j = 0; j < 3; ++j) {
      Vec2 plus, minus;
      ASSERT_EQ(project(camera, p + eps * Vec3::Unit(j), plus), Status::kOk);
      ASSERT_EQ(project(camera, p - eps * Vec3::Unit(j), minus), Status::kOk);
      fd.col(j) = (plus - minus) / (2 * eps);
    }
    EXPECT_TRUE(matrices_close(projection_jacobian(camera, p), fd, 1e-7, 1e-6));
  }
}

TEST(Camera, PixelVelocityMatchesFiniteDifferenceOfProjection) {
  std::mt19937 rng(test::kSeed);
  const Camera camera;
  const Scalar dt = 1e-5;
  for (int i = 0; i < 100; ++i) {
    const Vec3 p(test::uniform(rng, -2, 2), test::uniform(rng, -2, 2), test::uniform(rng, 0.5, 6));
    const Vec3 pdot = test::uniform_vec3(rng, -2, 2);
    const Vec2 fd = test::central_difference(
        [&](Scalar t) {
          Vec2 px;
          EXPECT_EQ(project(camera, p + t * pdot, px), Status::kOk);
          return px;
        },
        dt);
    EXPECT_TRUE(matrices_close(pixel_velocity(camera, p, pdot), fd, 1e-7, 1e-6));
  }
}

TEST(Camera, CameraPointVelocityMatchesFiniteDifferenceAlongTrueMotion) {
  // pdot_C = -omega x p_C + R^T (Pdot - v), with R(t) = R0 exp(skew(omega) t).
  std::mt19937 rng(test::kSeed);
  const Scalar dt = 1e-5;
  for (int i = 0; i < 50; ++i) {
    const CameraPose pose = test::random_pose(rng);
    const Vec3 P = test::uniform_vec3(rng, -2, 2), Pdot = test::uniform_vec3(rng, -1, 1);
    const Mat3 R0 = rotation_from_euler(pose.rpy);
    const Vec3 fd = test::central_difference(
        [&](Scalar t) {
          const Mat3 R = R0 * test::so3_exp(t * pose.omega_B);
          return camera_point(P + t * Pdot, pose.position_I + t * pose.velocity_I, R);
        },
        dt);
    const Vec3 p_C = camera_point(P, pose.position_I, R0);
    EXPECT_TRUE(matrices_close(camera_point_velocity(p_C, R0, pose.omega_B, pose.velocity_I, Pdot),
                               fd, 1e-8, 1e-9));
  }
}

// A random cloud of n points in front of the camera of `pose` (depth 1..5 m) with random
// velocities, so that every point stays in front along a short motion.
void random_scene(std::mt19937& rng, const CameraPose& pose, int n, Points3& P, Points3& Pdot) {
  const Mat3 R = rotation_from_euler(pose.rpy);
  P.resize(n, 3);
  Pdot.resize(n, 3);
  for (int k = 0; k < n; ++k) {
    const Vec3 p_C(test::uniform(rng, -1, 1), test::uniform(rng, -1, 1), test::uniform(rng, 1, 5));
    P.row(k) = (pose.position_I + R * p_C).transpose();
    Pdot.row(k) = test::uniform_vec3(rng, -1, 1).transpose();
  }
}

TEST(Camera, ObserveMatchesProjectionOfCameraPoints) {
  std::mt19937 rng(test::kSeed);
  const Camera camera;
  for (int i = 0; i < 20; ++i) {
    const CameraPose pose = test::random_pose(rng);
    Points3 P, Pdot;
    random_scene(rng, pose, 8, P, Pdot);
    ImageMeasurement m;
    ASSERT_EQ(observe(camera, pose, P, Pdot, m), Status::kOk);
    ASSERT_EQ(m.px.rows(), 8);
    ASSERT_EQ(m.visible_count, 8);
    const Mat3 R = rotation_from_euler(pose.rpy);
    for (int k = 0; k < 8; ++k) {
      EXPECT_TRUE(m.visible(k));
      Vec2 px;
      ASSERT_EQ(project(camera, camera_point(P.row(k).transpose(), pose.position_I, R), px),
                Status::kOk);
      EXPECT_TRUE(matrices_near(m.px.row(k).transpose(), px, 1e-12));
    }
  }
}

TEST(Camera, ObservedOpticFlowMatchesFiniteDifferenceAlongTrueMotion) {
  // The camera translates and turns (constant v, constant body rates omega) while every point
  // moves with its own velocity: px_rate must be the time derivative of the imaged pixels.
  std::mt19937 rng(test::kSeed);
  const Camera camera;
  const Scalar dt = 1e-5;  // s; truncation dt^2 |px'''| ~ 1e-10 * 1e3, rounding ~ 1e-9 px/s
  for (int i = 0; i < 50; ++i) {
    const CameraPose pose = test::random_pose(rng);
    Points3 P, Pdot;
    random_scene(rng, pose, 6, P, Pdot);
    ImageMeasurement m;
    ASSERT_EQ(observe(camera, pose, P, Pdot, m), Status::kOk);
    const Points2 fd = test::central_difference(
        [&](Scalar t) {
          ImageMeasurement mt;
          EXPECT_EQ(observe(camera, test::pose_at(pose, t), test::points_at(P, Pdot, t), Pdot, mt),
                    Status::kOk);
          EXPECT_EQ(mt.visible_count, 6);
          return Points2(mt.px);
        },
        dt);
    EXPECT_TRUE(matrices_close(m.px_rate, fd, 1e-7, 1e-6)) << "case " << i;
  }
}

TEST(Camera, ObserveFlowOfPureRotationIsDepthIndependent) {
  // A camera turning about its optical axis at rate w sees a point at pixel offset (du, dn)
  // from the principal point move with (w dn, -w du): the rotation part of eq. (14).
  const Camera camera;
  CameraPose pose;
  pose.position_I = Vec3(0, 0, -3);
  pose.omega_B = Vec3(0, 0, 0.7);
  const Points3 P = test::points3({Vec3(0.3, -0.2, 0), Vec3(-0.5, 0.1, -1.5)});
  ImageMeasurement m;
  ASSERT_EQ(observe(camera, pose, P, Points3::Zero(2, 3), m), Status::kOk);
  for (int k = 0; k < 2; ++k) {
    const Scalar du = m.px(k, 0) - 80, dn = m.px(k, 1) - 60;
    EXPECT_TRUE(matrices_near(m.px_rate.row(k).transpose(), Vec2(0.7 * dn, -0.7 * du), 1e-12));
  }
}

TEST(Camera, ObserveVisibilityWithAndWithoutFieldOfView) {
  Camera camera;
  CameraPose pose;
  pose.position_I = Vec3(0, 0, -2);  // level, 2 m above the ground
  const Points3 P = test::points3({
      Vec3(0.1, 0.1, 0),   // 0: near the image centre
      Vec3(10, 0, 0),      // 1: in front, far outside the 160 x 120 image
      Vec3(0, 0, -5),      // 2: above the camera: behind it
      Vec3(-0.2, 0.3, 0),  // 3: inside the image
  });
  const Points3 Pdot = Points3::Zero(4, 3);
  for (const bool fov : {false, true}) {
    camera.enforce_fov = fov;
    ImageMeasurement m;
    ASSERT_EQ(observe(camera, pose, P, Pdot, m), Status::kOk);
    ASSERT_EQ(m.visible.size(), 4);
    EXPECT_TRUE(m.visible(0));
    EXPECT_EQ(m.visible(1), !fov);
    EXPECT_FALSE(m.visible(2));
    EXPECT_TRUE(m.visible(3));
    EXPECT_EQ(m.visible_count, fov ? 2 : 3);
    EXPECT_EQ(m.visible_count, m.visible.count());
    for (int k = 0; k < 4; ++k) {
      EXPECT_EQ(m.px.row(k).allFinite(), bool(m.visible(k))) << k;
      EXPECT_EQ(m.px_rate.row(k).allFinite(), bool(m.visible(k))) << k;
      if (!m.visible(k)) {
        EXPECT_TRUE(std::isnan(m.px(k, 0)) && std::isnan(m.px(k, 1))) << k;
      }
    }
    EXPECT_TRUE(in_image(camera, Vec2(m.px.row(0).transpose())));
  }
}

TEST(Camera, InImageIncludesTheBorder) {
  const Camera camera;
  EXPECT_TRUE(in_image(camera, Vec2(0, 0)));
  EXPECT_TRUE(in_image(camera, Vec2(160, 120)));
  EXPECT_TRUE(in_image(camera, Vec2(80, 60)));
  EXPECT_FALSE(in_image(camera, Vec2(-1e-9, 60)));
  EXPECT_FALSE(in_image(camera, Vec2(160.001, 60)));
  EXPECT_FALSE(in_image(camera, Vec2(80, -0.5)));
  EXPECT_FALSE(in_image(camera, Vec2(80, 120.5)));
  EXPECT_FALSE(in_image(camera, Vec2(kNaN, 60)));
}

TEST(Camera, ObserveStatuses) {
  const Camera camera;
  CameraPose pose;
  pose.position_I = Vec3(0, 0, -2);
  const Points3 P = test::rectangle_target();
  ImageMeasurement m;
  EXPECT_EQ(observe(camera, pose, P, Points3::Zero(3, 3), m), Status::kInvalidArgument);
  Points3 bad = P;
  bad(2, 1) = kNaN;
  EXPECT_EQ(observe(camera, pose, bad, Points3::Zero(4, 3), m), Status::kNonFinite);
  EXPECT_EQ(observe(camera, pose, P, bad, m), Status::kNonFinite);
  CameraPose bad_pose = pose;
  bad_pose.omega_B.y() = kInf;
  EXPECT_EQ(observe(camera, bad_pose, P, Points3::Zero(4, 3), m), Status::kNonFinite);
  bad_pose = pose;
  bad_pose.rpy.x() = kNaN;
  EXPECT_EQ(observe(camera, bad_pose, P, Points3::Zero(4, 3), m), Status::kNonFinite);
  // No points: nothing visible, not an error.
  EXPECT_EQ(observe(camera, pose, Points3(0, 3), Points3(0, 3), m), Status::kOk);
  EXPECT_EQ(m.visible_count, 0);
}

TEST(Camera, GatherVisibleCompactsVisibleRowsInOrder) {
  Camera camera;
  camera.enforce_fov = true;
  CameraPose pose;
  pose.position_I = Vec3(0, 0, -2);
  pose.velocity_I = Vec3(0.3, -0.2, 0.1);
  pose.omega_B = Vec3(0.1, 0.2, 0.3);
  const Points3 P = test::points3({Vec3(10, 0, 0), Vec3(0.1, 0.1, 0), Vec3(0, 0, -5),
                                   Vec3(-0.2, 0.3, 0), Vec3(0, -10, 0), Vec3(0.25, -0.1, 0)});
  ImageMeasurement m;
  ASSERT_EQ(observe(camera, pose, P, Points3::Zero(6, 3), m), Status::kOk);
  ASSERT_EQ(m.visible_count, 3);
  Points2 px, px_rate;
  px.setConstant(5, 2, 99);  // stale contents must be replaced
  EXPECT_EQ(gather_visible(m, px, px_rate), 3);
  ASSERT_EQ(px.rows(), 3);
  ASSERT_EQ(px_rate.rows(), 3);
  const int visible_rows[] = {1, 3, 5};
  for (int j = 0; j < 3; ++j) {
    EXPECT_TRUE(matrices_near(px.row(j), m.px.row(visible_rows[j]), 0.0));
    EXPECT_TRUE(matrices_near(px_rate.row(j), m.px_rate.row(visible_rows[j]), 0.0));
  }
  EXPECT_TRUE(px.allFinite() && px_rate.allFinite());
  // Nothing visible: empty outputs.
  CameraPose up = pose;
  up.position_I = Vec3(0, 0, 1);  // below the ground: every target point is behind
  ASSERT_EQ(observe(camera, up, P.topRows(2), Points3::Zero(2, 3), m), Status::kOk);
  EXPECT_EQ(gather_visible(m, px, px_rate), 0);
  EXPECT_EQ(px.rows(), 0);
  EXPECT_EQ(px_rate.rows(), 0);
}

}  // namespace
}  // namespace uavtrack
