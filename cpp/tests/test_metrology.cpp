// Vision metrology (paper eqs. (8)-(13), docs/model.md §4.2-§4.4): the virtual centroid gives
// the horizontal error, the observation circle gives the desired height.

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "test_util.hpp"

namespace uavtrack {
namespace {

using test::kPi;
using test::matrices_near;

constexpr Scalar kNaN = std::numeric_limits<Scalar>::quiet_NaN();

// docs/model.md §4.4: z_d = f sqrt(0.2^2 + 0.25^2) / (sigma r_opt) for the rectangle.
const Scalar kRectangleRadius_m = std::sqrt(Scalar(0.2 * 0.2 + 0.25 * 0.25));
const Scalar kPaperDesiredHeight_m = 213 * kRectangleRadius_m / 40;

Vec3 centroid3(const Points3& P) { return P.colwise().mean().transpose(); }

Scalar max_distance_from_centroid(const Points3& P) {
  return (P.rowwise() - centroid3(P).transpose()).rowwise().norm().maxCoeff();
}

// Images a static target from `pose` and runs the metrology on the visible features with
// the true height above the ground plane.
Status measure_from_pose(const Camera& camera, const MetrologyParams& params,
                         const CameraPose& pose, const Points3& P, Metrology& out) {
  ImageMeasurement m;
  EXPECT_EQ(observe(camera, pose, P, Points3::Zero(P.rows(), 3), m), Status::kOk);
  Points2 px, px_rate;
  gather_visible(m, px, px_rate);
  return measure(camera, params, px, pose.rpy, -pose.position_I.z(), out);
}

TEST(Metrology, DefaultsAreThePaperScenario) {
  const MetrologyParams params;
  EXPECT_EQ(params.r_opt_px, 40);
  EXPECT_EQ(params.sigma, 1);
  EXPECT_EQ(params.height_mode, HeightMode::kObservationCircle);
  EXPECT_TRUE(params.validate().ok());
  EXPECT_NEAR(kPaperDesiredHeight_m, 1.7048, 5e-5);
}

TEST(Metrology, DesiredHeightOfThePaperRectangleIsIndependentOfThePose) {
  // z_d = f R_max / (sigma r_opt) for a flat target: the circle fixes the height by the
  // target's size, from any height, horizontal offset, tilt and yaw.
  std::mt19937 rng(test::kSeed);
  const Camera camera;
  const MetrologyParams params;
  for (int i = 0; i < 200; ++i) {
    const CameraPose pose = test::random_pose(rng);
    const Scalar h = -pose.position_I.z();
    Metrology out;
    ASSERT_EQ(measure_from_pose(camera, params, pose, test::rectangle_target(), out), Status::kOk);
    EXPECT_NEAR(out.desired_height_m, kPaperDesiredHeight_m, 1e-12);
    EXPECT_NEAR(out.desired_height_m, 1.7048, 1e-4);
    EXPECT_NEAR(out.radius_px, camera.focal_px * kRectangleRadius_m / h, 1e-10);
    EXPECT_NEAR(out.height_error_m, h - kPaperDesiredHeight_m, 1e-12);
    EXPECT_EQ(out.delta_xi_I.z(), -out.height_error_m);
    EXPECT_EQ(out.bad_index, -1);
  }
}

TEST(Metrology, HorizontalErrorIsUavMinusTargetCentroid) {
  // Both paper targets, shifted anywhere on the ground, seen from random poses: the metrology
  // must return the offset of the UAV from the targets' 3-D centroid, exactly (rounding only).
  std::mt19937 rng(test::kSeed);
  const Camera camera;
  const MetrologyParams params;
  for (const Points3& shape : {test::rectangle_target(), test::irregular_target()}) {
    for (int i = 0; i < 100; ++i) {
      const Vec3 shift(test::uniform(rng, -20, 20), test::uniform(rng, -20, 20), 0);
      const Points3 P = shape.rowwise() + shift.transpose();
      CameraPose pose = test::random_pose(rng);
      pose.position_I += shift;
      const Scalar h = -pose.position_I.z();
      const Vec3 P_g = centroid3(P);
      Metrology out;
      ASSERT_EQ(measure_from_pose(camera, params, pose, P, out), Status::kOk);
      EXPECT_TRUE(matrices_near(out.delta_xi_I.head<2>(), (pose.position_I - P_g).head<2>(),
                                1e-12))
          << "case " << i;
      // rho_V: the target centroid relative to the UAV, expressed in V (eq. (9)).
      const Vec3 rho_true = yaw_rotation(pose.rpy.z()).transpose() * (P_g - pose.position_I);
      EXPECT_TRUE(matrices_near(out.rho_V, rho_true, 1e-12));
      EXPECT_EQ(out.rho_V.z(), h);
      EXPECT_NEAR(out.desired_height_m,
                  camera.focal_px * max_distance_from_centroid(P) / params.r_opt_px, 1e-12);
      EXPECT_EQ(out.height_error_m, h - out.desired_height_m);
      EXPECT_EQ(out.delta_xi_I.z(), -out.height_error_m);
      EXPECT_EQ(out.virtual_px.rows(), P.rows());
    }
  }
}

TEST(Metrology, EstimateDoesNotDependOnRollAndPitch) {
  const Camera camera;
  const MetrologyParams params;
  CameraPose pose;
  pose.position_I = Vec3(0.7, -0.4, -3);
  pose.rpy = Vec3(0, 0, 0.2);
  Metrology level;
  ASSERT_EQ(measure_from_pose(camera, params, pose, test::irregular_target(), level), Status::kOk);
  for (const Vec2& tilt : {Vec2(0.3, 0), Vec2(0, -0.3), Vec2(-0.2, 0.25)}) {
    pose.rpy.head<2>() = tilt;
    Metrology tilted;
    ASSERT_EQ(measure_from_pose(camera, params, pose, test::irregular_target(), tilted),
              Status::kOk);
    EXPECT_TRUE(matrices_near(tilted.delta_xi_I, level.delta_xi_I, 1e-12));
    EXPECT_TRUE(matrices_near(tilted.centroid_px, level.centroid_px, 1e-11));
    EXPECT_NEAR(tilted.radius_px, level.radius_px, 1e-11);
  }
}

TEST(Metrology, SigmaScalesTheDesiredHeight) {
  // r_d = sigma r_opt: a smaller desired circle means flying higher, z_d / sigma.
  const Camera camera;
  MetrologyParams params;
  params.sigma = 0.8;
  CameraPose pose;
  pose.position_I = Vec3(1, 0.8, -4);
  pose.rpy = Vec3(0.05, -0.1, 0.2);
  Metrology out;
  ASSERT_EQ(measure_from_pose(camera, params, pose, test::rectangle_target(), out), Status::kOk);
  EXPECT_NEAR(out.desired_height_m, kPaperDesiredHeight_m / 0.8, 1e-12);
  EXPECT_NEAR(out.height_error_m, 4 - kPaperDesiredHeight_m / 0.8, 1e-12);
  // The same with a different r_opt: z_d is inversely proportional to it.
  params.sigma = 1;
  params.r_opt_px = 20;
  ASSERT_EQ(measure_from_pose(camera, params, pose, test::rectangle_target(), out), Status::kOk);
  EXPECT_NEAR(out.desired_height_m, 2 * kPaperDesiredHeight_m, 1e-12);
}

TEST(Metrology, ConstantHeightMode) {
  std::mt19937 rng(test::kSeed);
  const Camera camera;
  MetrologyParams params;
  params.height_mode = HeightMode::kConstantHeight;
  params.height_setpoint_m = 2.5;
  MetrologyParams circle_params;  // same features, observation-circle mode
  for (int i = 0; i < 20; ++i) {
    const CameraPose pose = test::random_pose(rng);
    const Scalar h = -pose.position_I.z();
    Metrology out, circle;
    ASSERT_EQ(measure_from_pose(camera, params, pose, test::irregular_target(), out), Status::kOk);
    ASSERT_EQ(measure_from_pose(camera, circle_params, pose, test::irregular_target(), circle),
              Status::kOk);
    EXPECT_EQ(out.desired_height_m, 2.5);
    EXPECT_EQ(out.height_error_m, h - 2.5);
    EXPECT_EQ(out.delta_xi_I.z(), 2.5 - h);
    // The horizontal part and the image quantities do not depend on the height mode.
    EXPECT_TRUE(matrices_near(out.delta_xi_I.head<2>(), circle.delta_xi_I.head<2>(), 1e-15));
    EXPECT_NEAR(out.radius_px, circle.radius_px, 1e-13);
  }
}

TEST(Metrology, MeasureIsReprojectionThenMeasureVirtual) {
  std::mt19937 rng(test::kSeed);
  const Camera camera;
  const MetrologyParams params;
  for (int i = 0; i < 20; ++i) {
    const CameraPose pose = test::random_pose(rng);
    ImageMeasurement m;
    const Points3 P = test::irregular_target();
    ASSERT_EQ(observe(camera, pose, P, Points3::Zero(P.rows(), 3), m), Status::kOk);
    const Scalar h = -pose.position_I.z();
    Metrology a, b;
    ASSERT_EQ(measure(camera, params, m.px, pose.rpy, h, a), Status::kOk);
    Points2 v_px;
    ASSERT_EQ(reproject_features(camera, m.px, pose.rpy.x(), pose.rpy.y(), v_px), Status::kOk);
    ASSERT_EQ(measure_virtual(camera, params, v_px, h, pose.rpy.z(), b), Status::kOk);
    EXPECT_TRUE(matrices_near(a.virtual_px, b.virtual_px, 1e-12));
    EXPECT_TRUE(matrices_near(a.delta_xi_I, b.delta_xi_I, 1e-12));
    EXPECT_NEAR(a.desired_height_m, b.desired_height_m, 1e-12);
  }
}

TEST(Metrology, BuildingBlocksMatchTheEquations) {
  const Camera camera;
  const Points2 v = test::points2({Vec2(10, -4), Vec2(-6, 8), Vec2(2, 2), Vec2(-2, -6)});
  const Vec2 g = feature_centroid(v);
  EXPECT_TRUE(matrices_near(g, Vec2(1, 0), 1e-15));  // eq. (8)
  // eq. (10): the largest distance from the centroid, here |(-6, 8) - (1, 0)| = sqrt(113).
  EXPECT_NEAR(observation_radius(v, g), std::sqrt(113.0), 1e-14);
  // eq. (9)
  EXPECT_TRUE(matrices_near(relative_position_virtual(camera, Vec2(21.3, -42.6), 2),
                            Vec3(0.2, -0.4, 2), 1e-15));
  // UAV minus target in I: minus the yaw rotation of rho_xy. At yaw = 90 deg the V x axis
  // points East, so a target 1 m ahead in V is 1 m East of the UAV: dxi = (0, -1).
  EXPECT_TRUE(matrices_near(horizontal_error_inertial(Vec3(1, 0, 3), kPi / 2), Vec2(0, -1), 1e-15));
  const Scalar yaw = 0.77;
  const Vec3 rho(0.3, -0.9, 2);
  EXPECT_TRUE(matrices_near(horizontal_error_inertial(rho, yaw),
                            Vec2(-(yaw_rotation(yaw) * rho).head<2>()), 1e-15));
  MetrologyParams params;
  params.sigma = 0.5;
  params.r_opt_px = 30;
  EXPECT_NEAR(desired_height(3, 45, params), 3 * 45 / (0.5 * 30), 1e-15);  // eq. (12)
}

TEST(Metrology, FieldOfViewUsesTheVisibleSubset) {
  // With the field of view enforced, features outside the image are dropped and the
  // metrology describes the visible subset (docs/model.md §4.4: a documented bias).
  Camera camera;
  camera.enforce_fov = true;
  CameraPose pose;
  pose.position_I = Vec3(0, 0, -2);
  Points3 P(5, 3);
  P << test::rectangle_target(), Vec3(5, 0, 0).transpose();  // the last one is far outside
  Metrology out;
  ASSERT_EQ(measure_from_pose(camera, MetrologyParams{}, pose, P, out), Status::kOk);
  EXPECT_EQ(out.virtual_px.rows(), 4);
  EXPECT_TRUE(matrices_near(out.delta_xi_I.head<2>(), Vec2::Zero(), 1e-14));
  camera.enforce_fov = false;
  ASSERT_EQ(measure_from_pose(camera, MetrologyParams{}, pose, P, out), Status::kOk);
  EXPECT_EQ(out.virtual_px.rows(), 5);
  EXPECT_TRUE(matrices_near(out.delta_xi_I.head<2>(), Vec2(-1, 0), 1e-14));
}

TEST(Metrology, ParamsValidateNamesTheField) {
  struct Case {
    MetrologyParams params;
    const char* field;
  };
  MetrologyParams p;
  std::vector<Case> cases;
  p = {}; p.r_opt_px = 0; cases.push_back({p, "r_opt_px"});
  p = {}; p.r_opt_px = kNaN; cases.push_back({p, "r_opt_px"});
  p = {}; p.sigma = 0; cases.push_back({p, "sigma"});
  p = {}; p.sigma = 1.2; cases.push_back({p, "sigma"});
  p = {}; p.sigma = -0.5; cases.push_back({p, "sigma"});
  p = {}; p.height_mode = static_cast<HeightMode>(7); cases.push_back({p, "height_mode"});
  p = {}; p.height_setpoint_m = 0; cases.push_back({p, "height_setpoint_m"});
  p = {}; p.collinearity_tol = -1e-3; cases.push_back({p, "collinearity_tol"});
  const Camera camera;
  const Points2 v = test::points2({Vec2(10, -4), Vec2(-6, 8), Vec2(2, 2)});
  for (const Case& c : cases) {
    const Check check = c.params.validate();
    EXPECT_EQ(check.status, Status::kInvalidArgument) << c.field;
    EXPECT_STREQ(check.field, c.field);
    EXPECT_GT(std::strlen(check.requirement), 0u) << c.field;
    Metrology out;
    EXPECT_EQ(measure_virtual(camera, c.params, v, 2, 0, out), Status::kInvalidArgument) << c.field;
    EXPECT_EQ(measure(camera, c.params, v.rowwise() + Vec2(80, 60).transpose(), Vec3::Zero(), 2,
                      out),
              Status::kInvalidArgument)
        << c.field;
  }
  p = {};
  p.sigma = 0.37;  // any sigma in (0, 1] is fine
  EXPECT_TRUE(p.validate().ok());
  EXPECT_STREQ(p.validate().field, "");
}

TEST(Metrology, Statuses) {
  const Camera camera;
  const MetrologyParams params;
  CameraPose pose;
  pose.position_I = Vec3(0.3, 0.2, -2);
  pose.rpy = Vec3(0.1, -0.1, 0.4);
  ImageMeasurement m;
  const Points3 P = test::rectangle_target();
  ASSERT_EQ(observe(camera, pose, P, Points3::Zero(4, 3), m), Status::kOk);
  const Points2 px = m.px;
  Metrology out;
  ASSERT_EQ(measure(camera, params, px, pose.rpy, 2, out), Status::kOk);

  // N < 3.
  EXPECT_EQ(measure(camera, params, px.topRows(2), pose.rpy, 2, out), Status::kTooFewFeatures);
  EXPECT_EQ(measure(camera, params, Points2(0, 2), pose.rpy, 2, out), Status::kTooFewFeatures);
  EXPECT_EQ(measure_virtual(camera, params, px.topRows(2), 2, 0, out), Status::kTooFewFeatures);

  // Non-finite pixels name the row; non-finite attitude or height.
  Points2 bad = px;
  bad(2, 1) = kNaN;
  EXPECT_EQ(measure(camera, params, bad, pose.rpy, 2, out), Status::kNonFinite);
  EXPECT_EQ(out.bad_index, 2);
  EXPECT_EQ(measure_virtual(camera, params, bad, 2, 0, out), Status::kNonFinite);
  EXPECT_EQ(out.bad_index, 2);
  EXPECT_EQ(measure(camera, params, px, Vec3(0.1, kNaN, 0), 2, out), Status::kNonFinite);
  EXPECT_EQ(measure(camera, params, px, Vec3(0.1, 0, kNaN), 2, out), Status::kNonFinite);
  EXPECT_EQ(measure(camera, params, px, pose.rpy, kNaN, out), Status::kNonFinite);

  // The height must be positive.
  EXPECT_EQ(measure(camera, params, px, pose.rpy, 0, out), Status::kInvalidArgument);
  EXPECT_EQ(measure(camera, params, px, pose.rpy, -2, out), Status::kInvalidArgument);
  EXPECT_EQ(out.bad_index, -1);  // reset by every call

  // A bad camera.
  Camera bad_camera;
  bad_camera.focal_px = -213;
  EXPECT_EQ(measure(bad_camera, params, px, pose.rpy, 2, out), Status::kInvalidArgument);

  // A ray above the horizon: pitched up 1.3 rad, the right image edge looks at the sky.
  Points2 sky = px;
  sky.row(1) << 160, 60;
  EXPECT_EQ(measure(camera, params, sky, Vec3(0, 1.3, 0), 2, out), Status::kBehindCamera);
  EXPECT_EQ(out.bad_index, 1);
}

TEST(Metrology, CollinearFeatures) {
  std::mt19937 rng(test::kSeed);
  const Camera camera;
  const MetrologyParams params;
  // Ground points on a line stay on a line in the virtual image (a homography of the plane).
  const Points3 line = test::points3({Vec3(-0.3, -0.1, 0), Vec3(0, 0.05, 0), Vec3(0.2, 0.15, 0),
                                      Vec3(0.4, 0.25, 0)});
  for (int i = 0; i < 20; ++i) {
    const CameraPose pose = test::random_pose(rng);
    Metrology out;
    EXPECT_EQ(measure_from_pose(camera, params, pose, line, out), Status::kCollinearFeatures);
    EXPECT_EQ(measure_from_pose(camera, params, pose, line.topRows(3), out),
              Status::kCollinearFeatures);
  }
  Metrology out;
  // Exactly collinear and coincident virtual features.
  EXPECT_EQ(measure_virtual(camera, params,
                            test::points2({Vec2(0, 0), Vec2(1, 2), Vec2(-3, -6)}), 2, 0, out),
            Status::kCollinearFeatures);
  EXPECT_EQ(measure_virtual(camera, params,
                            test::points2({Vec2(5, 5), Vec2(5, 5), Vec2(5, 5)}), 2, 0, out),
            Status::kCollinearFeatures);
  // A thin but proper triangle (spread ratio ~ 2e-3) is accepted, unless the tolerance says
  // otherwise.
  const Points2 thin = test::points2({Vec2(-10, 0), Vec2(10, 0), Vec2(0, 0.05)});
  EXPECT_EQ(measure_virtual(camera, params, thin, 2, 0, out), Status::kOk);
  MetrologyParams strict;
  strict.collinearity_tol = 0.01;
  EXPECT_EQ(measure_virtual(camera, strict, thin, 2, 0, out), Status::kCollinearFeatures);
}

}  // namespace
}  // namespace uavtrack
